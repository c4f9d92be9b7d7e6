// ls_net on loopback: publish -> receive latency of a 1.5 KB payload (median, p99), and the
// publisher's time per publish() with 1 and with 8 tcp subscribers being drained.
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

}  // namespace

BENCHMARK_MAIN();
