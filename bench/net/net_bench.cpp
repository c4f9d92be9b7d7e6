// ls_net on loopback: publish -> receive latency of a 1.5 KB payload (median, p99), the
// publisher's time per publish() with 1 and with 8 tcp subscribers being drained, and with one
// of two subscribers stalled (its pipe at the high-water mark) against both reading; the time a
// late joiner waits for the cached stream info (target: two frame periods, 95 ms at 21 Hz).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "ls/net/context.h"
#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/wire/topic.h"

namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// The benchmarks' one context (inproc endpoints connect only within a context); never
// destroyed, so the order of static destruction does not matter.
ls::net::Context& benchContext() {
  static auto* context = new ls::net::Context();
  return *context;
}

std::unique_ptr<ls::net::Publisher> bindPublisher(const std::string& endpoint) {
  auto pub = ls::net::Publisher::bind(benchContext(), endpoint);
  if (!pub.ok()) return nullptr;
  return std::move(pub.value());
}

// Waits until `count` subscriptions reached the publisher.
bool waitSubscribed(ls::net::Publisher& pub, std::uint64_t count) {
  const auto deadline = Clock::now() + milliseconds(3000);
  while (pub.stats().subscriptions < count)
    if (Clock::now() > deadline) return false;
    else pub.pump(milliseconds(5));
  return true;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// One message at a time: publish, then block on receive; the time between is one-way latency.
void BM_Latency(benchmark::State& state, const char* endpoint) {
  // inproc names are released asynchronously: a fresh name per run.
  static int run = 0;
  std::string bindTo = endpoint;
  if (bindTo.starts_with("inproc://")) bindTo += std::to_string(run++);
  auto pub = bindPublisher(bindTo);
  if (!pub) return state.SkipWithError("bind failed");
  auto subResult = ls::net::Subscriber::connect(benchContext(), pub->endpoint());
  if (!subResult.ok()) return state.SkipWithError("connect failed");
  auto& sub = *subResult.value();
  (void)sub.subscribe("");
  if (!waitSubscribed(*pub, 1)) return state.SkipWithError("no subscription");
  const std::vector<std::uint8_t> payload(static_cast<std::size_t>(state.range(0)), 0x5A);
  const std::string topic = ls::wire::topicForLayer("bench", 0);
  std::vector<double> us;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    pub->publish(topic, payload);
    auto m = sub.receive(milliseconds(1000));
    const auto t1 = Clock::now();
    if (!m) return state.SkipWithError("message lost");
    const double seconds = std::chrono::duration<double>(t1 - t0).count();
    state.SetIterationTime(seconds);
    us.push_back(seconds * 1e6);
  }
  state.counters["p50_us"] = quantile(us, 0.5);
  state.counters["p99_us"] = quantile(us, 0.99);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * state.range(0));
}
BENCHMARK_CAPTURE(BM_Latency, tcp, "tcp://127.0.0.1:*")->Arg(1500)->UseManualTime()->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Latency, inproc, "inproc://ls-bench-latency")
    ->Arg(1500)->UseManualTime()->MinTime(1.0);

// publish() call time with N tcp subscribers drained by one background thread.
void BM_PublishTime(benchmark::State& state) {
  auto pub = bindPublisher("tcp://127.0.0.1:*");
  if (!pub) return state.SkipWithError("bind failed");
  const auto n = static_cast<std::size_t>(state.range(0));
  std::vector<std::unique_ptr<ls::net::Subscriber>> subs;
  for (std::size_t i = 0; i < n; ++i) {
    auto s = ls::net::Subscriber::connect(benchContext(), pub->endpoint());
    if (!s.ok()) return state.SkipWithError("connect failed");
    (void)s.value()->subscribe("");
    subs.push_back(std::move(s.value()));
  }
  if (!waitSubscribed(*pub, n)) return state.SkipWithError("no subscription");
  std::atomic<bool> stop{false};
  std::thread drain([&] {
    while (!stop)
      for (auto& s : subs)
        while (s->receive(milliseconds(1))) {
        }
  });
  const std::vector<std::uint8_t> payload(1500, 0x5A);
  const std::string topic = ls::wire::topicForLayer("bench", 0);
  std::vector<double> us;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    pub->publish(topic, payload);
    const auto t1 = Clock::now();
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    // ~2 kHz, so the drain thread keeps up and the queues stay short.
    while (Clock::now() - t0 < std::chrono::microseconds(500)) {
    }
  }
  stop = true;
  drain.join();
  state.counters["publish_p50_us"] = quantile(us, 0.5);
  state.counters["publish_p99_us"] = quantile(us, 0.99);
}
BENCHMARK(BM_PublishTime)->Arg(1)->Arg(8)->MinTime(1.0);

// publish() call time of 32 KB frames every 2 ms to a reader and a second subscriber that reads
// (arg 0) or has stopped reading (arg 1: its pipe fills to the high-water mark and PUB skips
// it). A stalled subscriber should slow nobody: compare publish_p50_us of /1 with /0 (the
// timing half of the property; tests/net/pubsub_test.cpp checks that the reader loses nothing).
void BM_PublishWithStalledSubscriber(benchmark::State& state) {
  const bool stalled = state.range(0) != 0;
  ls::net::PublisherOptions po;
  po.sendHighWaterMark = 200;
  auto bound = ls::net::Publisher::bind(benchContext(), "tcp://127.0.0.1:*", po);
  if (!bound.ok()) return state.SkipWithError("bind failed");
  auto& pub = *bound.value();
  ls::net::SubscriberOptions so;
  so.receiveHighWaterMark = 5000;
  auto reader = ls::net::Subscriber::connect(benchContext(), pub.endpoint(), so);
  so.receiveHighWaterMark = 100;
  auto other = ls::net::Subscriber::connect(benchContext(), pub.endpoint(), so);
  if (!reader.ok() || !other.ok()) return state.SkipWithError("connect failed");
  (void)reader.value()->subscribe("");
  (void)other.value()->subscribe("");
  if (!waitSubscribed(pub, 2)) return state.SkipWithError("no subscription");
  std::atomic<bool> stop{false};
  std::thread drain([&] {
    while (!stop) {
      while (reader.value()->receive(milliseconds(1))) {
      }
      if (!stalled)
        while (other.value()->receive(milliseconds(0))) {
        }
    }
  });
  const std::vector<std::uint8_t> payload(32 * 1024, 0x5A);
  const std::string topic = ls::wire::topicForLayer("bench", 0);
  // Warm-up: long enough for a stalled pipe to reach its high-water mark (300 messages plus
  // what the kernel buffers), so the timed part measures the skipping publisher.
  auto next = Clock::now();
  for (int i = 0; i < 1000; ++i) {
    pub.publish(topic, payload);
    next += milliseconds(2);
    std::this_thread::sleep_until(next);
  }
  std::vector<double> us;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    pub.publish(topic, payload);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    next += milliseconds(2);
    std::this_thread::sleep_until(next);
  }
  stop = true;
  drain.join();
  state.counters["publish_p50_us"] = quantile(us, 0.5);
  state.counters["publish_p99_us"] = quantile(us, 0.99);
}
BENCHMARK(BM_PublishWithStalledSubscriber)->ArgName("stalled")->Arg(0)->Arg(1)->Iterations(1000);

// Connect + subscribe to a stream whose info was published once, long ago, until that info
// (from the publisher's last-value cache) arrives; the publisher serves subscriptions meanwhile.
void BM_LateJoin(benchmark::State& state) {
  auto pub = bindPublisher("tcp://127.0.0.1:*");
  if (!pub) return state.SkipWithError("bind failed");
  const std::string info = ls::wire::topicForInfo("bench");
  pub->publish(info, std::vector<std::uint8_t>(300, 0x11));
  const std::string endpoint = pub->endpoint();  // the thread below owns pub from here on
  std::atomic<bool> stop{false};
  std::thread server([&] {
    while (!stop) pub->pump(milliseconds(1));
  });
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto sub = ls::net::Subscriber::connect(benchContext(), endpoint);
    if (!sub.ok()) {
      state.SkipWithError("connect failed");
      break;
    }
    (void)sub.value()->subscribe(ls::wire::topicForStream("bench"));
    bool got = false;
    while (!got && Clock::now() - t0 < milliseconds(2000))
      if (auto m = sub.value()->receive(milliseconds(5))) got = m->topic == info;
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!got) {
      state.SkipWithError("no cached info within 2 s");
      break;
    }
    state.SetIterationTime(seconds);
    ms.push_back(seconds * 1e3);
  }
  stop = true;
  server.join();
  state.counters["p50_ms"] = quantile(ms, 0.5);
  state.counters["max_ms"] = ms.empty() ? 0.0 : *std::max_element(ms.begin(), ms.end());
}
BENCHMARK(BM_LateJoin)->UseManualTime()->Iterations(20)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
