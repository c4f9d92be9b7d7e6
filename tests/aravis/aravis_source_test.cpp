// The Aravis source against Aravis's own fake cameras: the in-library one (our pixels through
// the fill-pattern hook) and arv-fake-gv-camera-0.8 on loopback GigE, with packet loss and
// killed mid-stream. GigE tests take a file lock so that parallel ctest runs do not fight over
// the GVCP port.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "../../server/capture/aravis/aravis_source.h"
#include "ls/capture/pipeline.h"
#include "ls/capture/synth_camera.h"
#include "ls/core/polar_map.h"
#include "../../server/capture/src/sources.h"

extern char** environ;

namespace ls::capture {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The fake cameras' default Mono8 pattern is a diagonal ramp, v(x, y) = (v(0, 0) + x + y) mod
/// 255, shifted by one every frame: a frame holding parts of two frames breaks it.
bool isOneRamp(const RawFrame& f) {
  if (f.format != PixelFormat::Mono8) return false;
  const int v0 = f.data[0];
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      const int expected = (v0 + x + y) % 255;
      if (f.data[static_cast<std::size_t>(y) * static_cast<std::size_t>(f.width) +
                 static_cast<std::size_t>(x)] != expected) {
        return false;
      }
    }
  }
  return true;
}

/// Pulls frames until want frames arrived or the time is up; errors are collected.
struct Pull {
  std::vector<RawFrame> frames;
  std::vector<std::string> errors;
  double seconds = 0.0;
};
Pull pull(FrameSource& source, std::size_t want, double maxSeconds, bool keepFrames = true) {
  Pull p;
  const auto t0 = Clock::now();
  std::size_t got = 0;
  while (got < want && secondsSince(t0) < maxSeconds && !source.fatal()) {
    auto r = source.next();
    if (!r) {
      p.errors.push_back(r.error());
      continue;
    }
    if (!r.value()) break;
    ++got;
    if (keepFrames || p.frames.empty()) p.frames.push_back(std::move(*r.value()));
  }
  p.seconds = secondsSince(t0);
  return p;
}

// ---- in-library fake camera -------------------------------------------------------------------

TEST(AravisFake, DefaultPatternFramesHaveTheCamerasSizeAndFormat) {
  auto source = makeAravisSource("Fake_1", SourceOptions{});
  ASSERT_TRUE(source) << source.error();
  const Pull p = pull(*source.value(), 8, 5.0);
  ASSERT_EQ(p.frames.size(), 8u) << (p.errors.empty() ? "" : p.errors.front());
  for (const RawFrame& f : p.frames) {
    EXPECT_EQ(f.width, 512);
    EXPECT_EQ(f.height, 512);
    EXPECT_EQ(f.format, PixelFormat::Mono8);
    EXPECT_EQ(f.bitDepth, 8);
    EXPECT_TRUE(f.validate()) << f.validate().error();
    EXPECT_TRUE(isOneRamp(f)) << "frame " << f.sequence;
  }
  for (std::size_t k = 1; k < p.frames.size(); ++k) {
    EXPECT_GT(p.frames[k].sequence, p.frames[k - 1].sequence);
    EXPECT_GE(p.frames[k].capture_time_ns, p.frames[k - 1].capture_time_ns);
  }
  const SourceStats s = source.value()->stats();
  EXPECT_EQ(s.delivered, 8u);
  EXPECT_EQ(s.completed, 8u);
  EXPECT_EQ(s.incomplete, 0u);
  EXPECT_NE(source.value()->describe().find("512x512 Mono8"), std::string::npos)
      << source.value()->describe();
  EXPECT_GT(source.value()->fps(), 0.0);
}

// A consumer slower than the camera gets the newest frame each time, never a queue of stale ones:
// the frames it takes are several camera frames apart and the skipped ones are counted.
TEST(AravisFake, ASlowConsumerGetsTheNewestFrameNotAQueue) {
  SourceOptions o;
  o.cameraFps = 100.0;
  auto source = makeAravisSource("Fake_1", o);
  ASSERT_TRUE(source) << source.error();
  const Pull warm = pull(*source.value(), 2, 5.0);
  ASSERT_EQ(warm.frames.size(), 2u) << (warm.errors.empty() ? "" : warm.errors.front());
  std::vector<std::uint64_t> sequences;
  for (int k = 0; k < 4; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));  // ~15 camera frames
    const Pull p = pull(*source.value(), 1, 5.0);
    ASSERT_EQ(p.frames.size(), 1u) << (p.errors.empty() ? "" : p.errors.front());
    sequences.push_back(p.frames.front().sequence);
  }
  for (std::size_t k = 1; k < sequences.size(); ++k)
    EXPECT_GE(sequences[k] - sequences[k - 1], 3u) << "frame " << k << ": a queued stale frame";
  EXPECT_GT(source.value()->stats().stale, 0u);
}

TEST(AravisFake, OurOwnPixelsArriveUnchangedInMono16) {
  SourceOptions options;
  options.pixelFormat = "Mono16";
  auto source = makeAravisSource("Fake_1", options);
  ASSERT_TRUE(source) << source.error();
  // 12-bit codes in the 16-bit container: code(x, y, k) = (7x + 13y + 101k) mod 4096, with the
  // frame index k in pixel 0 so that each frame can be checked on its own.
  auto code = [](int x, int y, std::uint64_t k) {
    return static_cast<std::uint16_t>((7 * x + 13 * y + 101 * static_cast<int>(k % 4096)) % 4096);
  };
  ASSERT_TRUE(setAravisFakeFill(*source.value(), [&](std::span<std::uint8_t> px, int w, int h,
                                              PixelFormat format, std::uint64_t k) {
    if (format != PixelFormat::Mono16) return;
    auto* v = reinterpret_cast<std::uint16_t*>(px.data());
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) v[y * w + x] = code(x, y, k);
    }
    v[0] = static_cast<std::uint16_t>(k);
  }));
  const Pull p = pull(*source.value(), 6, 5.0);
  ASSERT_EQ(p.frames.size(), 6u) << (p.errors.empty() ? "" : p.errors.front());
  std::uint64_t lastK = 0;
  for (std::size_t n = 0; n < p.frames.size(); ++n) {
    const RawFrame& f = p.frames[n];
    ASSERT_EQ(f.format, PixelFormat::Mono16);
    ASSERT_EQ(f.bitDepth, 16);
    ASSERT_TRUE(f.validate()) << f.validate().error();
    const auto* v = reinterpret_cast<const std::uint16_t*>(f.data.data());
    const std::uint64_t k = v[0];
    if (n > 0) {
      EXPECT_GT(k, lastK);
    }
    lastK = k;
    int wrong = 0;
    for (int y = 0; y < f.height; ++y) {
      for (int x = (y == 0 ? 1 : 0); x < f.width; ++x) wrong += v[y * f.width + x] != code(x, y, k);
    }
    EXPECT_EQ(wrong, 0) << "frame " << n << " (fill index " << k << ")";
  }
}

TEST(AravisFake, RgbAndBayerFormatsAreReportedAsTheyAre) {
  for (const auto& [name, format, bytes] :
       {std::tuple{"RGB8", PixelFormat::Rgb8, 3}, std::tuple{"BayerRG8", PixelFormat::BayerRG8, 1},
        std::tuple{"BayerGB8", PixelFormat::BayerGB8, 1}}) {
    SourceOptions options;
    options.pixelFormat = name;
    auto source = makeAravisSource("Fake_1", options);
    ASSERT_TRUE(source) << source.error();
    const Pull p = pull(*source.value(), 2, 5.0);
    ASSERT_EQ(p.frames.size(), 2u) << name << ": " << (p.errors.empty() ? "" : p.errors.front());
    EXPECT_EQ(p.frames[0].format, format) << name;
    EXPECT_EQ(p.frames[0].data.size(), static_cast<std::size_t>(512 * 512 * bytes)) << name;
    EXPECT_TRUE(p.frames[0].validate()) << name;
  }
}

TEST(AravisFake, ExposureAndGainAreSetAndReported) {
  SourceOptions options;
  options.exposure_us = 5000.0;
  options.gain_db = 2.0;
  auto source = makeAravisSource("Fake_1", options);
  ASSERT_TRUE(source) << source.error();
  const Pull p = pull(*source.value(), 1, 5.0);
  ASSERT_EQ(p.frames.size(), 1u);
  EXPECT_NEAR(p.frames[0].exposure_us, 5000.0, 1.0);
  EXPECT_NEAR(p.frames[0].gain_db, 2.0, 0.5);
}

// A linear sensor on the fake camera: code = round(exposure / 1000 us * 2000 * L(x, y) + n), a
// static scene L in [0.5, 1.5] and noise n of +-1 code. The exposure goes from 1000 us to
// 4000 us mid-stream (codes x4); through the pipeline the light power stays constant: within
// 0.2% (the rounding and noise, averaged over the image circle), where the step alone is +300%.
TEST(AravisFake, ExposureChangedMidStreamGivesConstantPower) {
  SourceOptions options;
  options.pixelFormat = "Mono16";
  options.exposure_us = 1000.0;
  auto source = makeAravisSource("Fake_1", options);
  ASSERT_TRUE(source) << source.error();
  FrameSource* camera = source.value().get();
  ASSERT_TRUE(setAravisFakeExposedFill(*camera, FakeExposedFill([](std::span<std::uint8_t> px, int w, int h,
                                                              PixelFormat format, std::uint64_t k,
                                                              double exposureUs) {
    if (format != PixelFormat::Mono16) return;
    auto* v = reinterpret_cast<std::uint16_t*>(px.data());
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const double L = 1.0 + 0.5 * std::sin(0.05 * x) * std::cos(0.03 * y);
        const std::uint64_t hash = (static_cast<std::uint64_t>(x) * 73856093u) ^
                                   (static_cast<std::uint64_t>(y) * 19349663u) ^ (k * 83492791u);
        const double noise = static_cast<double>(hash % 3) - 1.0;
        v[y * w + x] = static_cast<std::uint16_t>(
            std::clamp(std::lround(exposureUs / 1000.0 * 2000.0 * L + noise), 0L, 65535L));
      }
    }
  })));
  const FisheyeLens lens = defaultSynthLens(512, 512);
  Result<CapturePipeline> p = CapturePipeline::open(
      std::move(source.value()), lens, Response::linear(2000.0, 16).withReference(1000.0));
  ASSERT_TRUE(p.ok()) << p.error();
  CapturedFrame f;
  std::vector<double> power;
  std::vector<double> exposure;
  const auto t0 = Clock::now();
  bool changed = false;
  std::size_t atNew = 0;
  while (atNew < 4 && secondsSince(t0) < 20.0) {
    ASSERT_TRUE(p->next(f)) << p->finalError();
    const glm::dvec3 total = totalPower(f.map);
    power.push_back(luminance(total.x, total.y, total.z));
    exposure.push_back(f.exposure_us);
    if (!changed && power.size() == 4) {
      ASSERT_TRUE(setAravisExposure(*camera, 4000.0));
      changed = true;
    }
    if (f.exposure_us > 3999.0) ++atNew;
  }
  ASSERT_EQ(atNew, 4u) << "the new exposure never arrived";
  EXPECT_NEAR(exposure.front(), 1000.0, 1.0);
  for (std::size_t k = 0; k < power.size(); ++k) {
    EXPECT_NEAR(power[k] / power[0], 1.0, 0.002)
        << "frame " << k << " at " << exposure[k] << " us";
  }
  EXPECT_NEAR(f.radianceScale, 0.25, 1e-6);
}

TEST(AravisFake, BadRequestsAreClearErrors) {
  SourceOptions options;
  options.pixelFormat = "Mono12Packed";
  auto bad = makeAravisSource("Fake_1", options);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("Mono12Packed"), std::string::npos) << bad.error();
  EXPECT_NE(bad.error().find("Mono16"), std::string::npos) << "lists what it offers";

  const auto t0 = Clock::now();
  auto missing = makeAravisSource("NoSuchCamera-42", SourceOptions{});
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("NoSuchCamera-42"), std::string::npos) << missing.error();
  EXPECT_LT(secondsSince(t0), 10.0);

  auto notAravis = makeAravisSource("Fake_1", SourceOptions{});
  ASSERT_TRUE(notAravis);
  EXPECT_TRUE(setAravisFakeFill(*notAravis.value(), {}));
}

// ---- arv-fake-gv-camera-0.8 on loopback ----------------------------------------------------------

std::string findFakeGvCamera() {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/bin";
  dirs += ":/usr/bin:/usr/local/bin";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const std::string candidate = dirs.substr(start, end - start) + "/arv-fake-gv-camera-0.8";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
    start = end + 1;
  }
  return {};
}

/// One fake GigE camera process on 127.0.0.1; killed on destruction.
class FakeGvCamera {
 public:
  explicit FakeGvCamera(std::string binary) : binary_(std::move(binary)) {}
  ~FakeGvCamera() { kill(); }

  bool start(int lostPerThousand = 0) {
    std::vector<std::string> args{binary_, "-i", "127.0.0.1"};
    if (lostPerThousand > 0) {
      args.push_back("--gvsp-lost-ratio");
      args.push_back(std::to_string(lostPerThousand));
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    const int rc = posix_spawn(&pid_, binary_.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) pid_ = -1;
    return pid_ > 0;
  }

  void kill() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    // Bounded wait: SIGKILL cannot be caught, the process is gone within milliseconds.
    for (int k = 0; k < 200; ++k) {
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) break;
      std::this_thread::sleep_for(10ms);
    }
    pid_ = -1;
  }

 private:
  std::string binary_;
  pid_t pid_ = -1;
};

/// Serialises the GigE tests across processes (one GVCP port on loopback).
class GvLock {
 public:
  GvLock() {
    fd_ = ::open("/tmp/ls_aravis_fake_gv.lock", O_CREAT | O_RDWR, 0666);
    if (fd_ >= 0) {
      for (int k = 0; k < 600 && ::flock(fd_, LOCK_EX | LOCK_NB) != 0; ++k) {
        std::this_thread::sleep_for(100ms);
      }
    }
  }
  ~GvLock() {
    if (fd_ >= 0) ::close(fd_);
  }

 private:
  int fd_ = -1;
};

/// Opens aravis:127.0.0.1, retrying while the fake camera process starts up (bounded).
Result<std::unique_ptr<FrameSource>> openLoopback(double maxSeconds) {
  const auto t0 = Clock::now();
  for (;;) {
    auto source = makeAravisSource("127.0.0.1", SourceOptions{});
    if (source || secondsSince(t0) > maxSeconds) return source;
    std::this_thread::sleep_for(100ms);
  }
}

#define REQUIRE_FAKE_GV(binary)                                                             \
  const std::string binary = findFakeGvCamera();                                           \
  if (binary.empty()) GTEST_SKIP() << "arv-fake-gv-camera-0.8 is not installed (aravis-tools)"

TEST(AravisGigE, FramesArriveOverLoopback) {
  REQUIRE_FAKE_GV(binary);
  GvLock lock;
  FakeGvCamera camera(binary);
  ASSERT_TRUE(camera.start());
  auto source = openLoopback(5.0);
  ASSERT_TRUE(source) << source.error();
  EXPECT_NE(source.value()->describe().find("127.0.0.1"), std::string::npos);
  // Warm up, then time 25 frames (the fake camera runs at 25 Hz).
  (void)pull(*source.value(), 2, 3.0, false);
  Pull p = pull(*source.value(), 25, 4.0);
  ASSERT_EQ(p.frames.size(), 25u) << (p.errors.empty() ? "" : p.errors.front());
  for (const RawFrame& f : p.frames) {
    EXPECT_EQ(f.width, 512);
    EXPECT_EQ(f.height, 512);
    ASSERT_TRUE(f.validate());
    EXPECT_TRUE(isOneRamp(f)) << "frame " << f.sequence;
  }
  const SourceStats s = source.value()->stats();
  std::printf("[ fake GigE, no loss ] %.1f frames/s received (%zu in %.2f s), incomplete %llu, "
              "missing packets %llu, underruns %llu\n",
              static_cast<double>(p.frames.size()) / p.seconds, p.frames.size(), p.seconds,
              static_cast<unsigned long long>(s.incomplete),
              static_cast<unsigned long long>(s.missingPackets),
              static_cast<unsigned long long>(s.underruns));
  EXPECT_GT(static_cast<double>(p.frames.size()) / p.seconds, 15.0);
  EXPECT_EQ(s.delivered, s.completed);
  source.value().reset();

  // As fast as the fake camera is asked to go: 200 Hz of 512x512 Mono8 (52 MB/s).
  SourceOptions fast;
  fast.cameraFps = 200.0;
  auto quick = makeAravisSource("127.0.0.1", fast);
  ASSERT_TRUE(quick) << quick.error();
  (void)pull(*quick.value(), 5, 3.0, false);
  const Pull q = pull(*quick.value(), 200, 4.0, false);
  const SourceStats qs = quick.value()->stats();
  std::printf("[ fake GigE, no loss, asked for 200 Hz ] %.1f frames/s received (%llu in %.2f s), "
              "incomplete %llu, missing packets %llu\n",
              static_cast<double>(qs.delivered - 5) / q.seconds,
              static_cast<unsigned long long>(qs.delivered - 5), q.seconds,
              static_cast<unsigned long long>(qs.incomplete),
              static_cast<unsigned long long>(qs.missingPackets));
  EXPECT_GT(static_cast<double>(qs.delivered - 5) / q.seconds, 25.0) << "faster than the default";
}

/// One lossy session: frames pulled for `seconds`; every delivered frame must be whole.
void lossySession(const std::string& binary, int packetSize, double seconds, std::size_t* delivered,
                  std::size_t* rejected) {
  FakeGvCamera camera(binary);
  ASSERT_TRUE(camera.start(50));  // 50 per thousand = 5 % of the GVSP packets dropped
  SourceOptions options;
  options.packetSize = packetSize;
  const auto t0 = Clock::now();
  Result<std::unique_ptr<FrameSource>> source = Error{"not opened"};
  while (!(source = makeAravisSource("127.0.0.1", options)) && secondsSince(t0) < 5.0) {
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_TRUE(source) << source.error();
  Pull p = pull(*source.value(), 1000, seconds);
  std::size_t incompleteErrors = 0;
  for (const std::string& e : p.errors) incompleteErrors += e.find("incomplete") != std::string::npos;
  const SourceStats s = source.value()->stats();
  std::printf("[ fake GigE, 5%% packet loss, %s ] %.1f complete frames/s received (%zu in %.2f s), "
              "%llu partial rejected, missing packets %llu, failures %llu\n",
              source.value()->describe().c_str(), static_cast<double>(p.frames.size()) / p.seconds,
              p.frames.size(), p.seconds, static_cast<unsigned long long>(s.incomplete),
              static_cast<unsigned long long>(s.missingPackets),
              static_cast<unsigned long long>(s.failures));
  // Losses were seen, every rejected frame was counted and said so, what was delivered is whole.
  EXPECT_GT(s.missingPackets, 0u);
  EXPECT_GT(s.incomplete, 0u);
  EXPECT_EQ(s.incomplete, incompleteErrors);
  EXPECT_EQ(s.delivered, p.frames.size());
  for (const RawFrame& f : p.frames) {
    ASSERT_TRUE(f.validate());
    EXPECT_TRUE(isOneRamp(f)) << "frame " << f.sequence << " was delivered partial";
  }
  *delivered = p.frames.size();
  *rejected = s.incomplete;
}

TEST(AravisGigE, PartialFramesUnderPacketLossAreRejectedAndCounted) {
  REQUIRE_FAKE_GV(binary);
  GvLock lock;
  // The fake camera does not resend packets: at its largest negotiated packet (1400 B on
  // loopback, ~190 packets a frame) almost no frame survives 5 % loss; with 16 kB packets
  // (17 a frame) some do. Both runs must reject every partial frame.
  std::size_t deliveredSmall = 0;
  std::size_t rejectedSmall = 0;
  lossySession(binary, 0, 1.5, &deliveredSmall, &rejectedSmall);
  std::size_t deliveredLarge = 0;
  std::size_t rejectedLarge = 0;
  lossySession(binary, 16000, 1.5, &deliveredLarge, &rejectedLarge);
  EXPECT_GT(deliveredLarge, 0u) << "some 17-packet frames survive 5 % loss";
  EXPECT_GT(rejectedLarge, 0u);
}

TEST(AravisGigE, CameraKilledMidStreamGivesErrorsThenReconnects) {
  REQUIRE_FAKE_GV(binary);
  GvLock lock;
  FakeGvCamera camera(binary);
  ASSERT_TRUE(camera.start());
  auto source = openLoopback(5.0);
  ASSERT_TRUE(source) << source.error();
  ASSERT_EQ(pull(*source.value(), 3, 3.0).frames.size(), 3u);

  camera.kill();
  // Every call returns within its timeout: errors, never a hang.
  std::vector<std::string> errors;
  const auto t0 = Clock::now();
  while (errors.size() < 3 && secondsSince(t0) < 10.0) {
    const auto c0 = Clock::now();
    auto r = source.value()->next();
    EXPECT_LT(secondsSince(c0), 5.0) << "one next() took too long";
    if (!r) errors.push_back(r.error());
  }
  ASSERT_GE(errors.size(), 3u);
  EXPECT_FALSE(source.value()->fatal());
  bool saidReconnecting = false;
  for (const auto& e : errors) saidReconnecting |= e.find("reconnect") != std::string::npos;
  EXPECT_TRUE(saidReconnecting) << errors.back();
  std::printf("[ fake GigE killed ] first errors: %s | %s | %s\n", errors[0].c_str(),
              errors[1].c_str(), errors[2].c_str());

  ASSERT_TRUE(camera.start());
  const auto t1 = Clock::now();
  Pull p = pull(*source.value(), 2, 15.0);
  ASSERT_EQ(p.frames.size(), 2u) << (p.errors.empty() ? "no error" : p.errors.back());
  std::printf("[ fake GigE restarted ] streaming again after %.2f s\n", secondsSince(t1));
  EXPECT_GE(source.value()->stats().reconnects, 1u);
  EXPECT_GT(source.value()->stats().failures, 0u);
  EXPECT_TRUE(isOneRamp(p.frames.back()));
}

TEST(AravisGigE, ACameraThatStaysAwayMakesTheSourceFatalInBoundedTime) {
  REQUIRE_FAKE_GV(binary);
  GvLock lock;
  FakeGvCamera camera(binary);
  ASSERT_TRUE(camera.start());
  SourceOptions options;
  options.reconnectTimeout_s = 2.0;
  const auto t00 = Clock::now();
  Result<std::unique_ptr<FrameSource>> source = Error{"not opened"};
  while (!(source = makeAravisSource("127.0.0.1", options)) && secondsSince(t00) < 5.0) {
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_TRUE(source) << source.error();
  ASSERT_EQ(pull(*source.value(), 2, 3.0).frames.size(), 2u);
  camera.kill();
  const auto t0 = Clock::now();
  std::string last;
  while (!source.value()->fatal() && secondsSince(t0) < 15.0) {
    auto r = source.value()->next();
    if (!r) last = r.error();
  }
  const double seconds = secondsSince(t0);
  ASSERT_TRUE(source.value()->fatal()) << last;
  std::printf("[ fake GigE gone for good ] fatal after %.2f s: %s\n", seconds, last.c_str());
  EXPECT_NE(last.find("giving up"), std::string::npos) << last;
  EXPECT_LT(seconds, 2.0 + 1.0 + 2 * 3.0) << "the timeout plus one attempt and the drop";
  auto after = source.value()->next();
  ASSERT_FALSE(after);
  EXPECT_NE(after.error().find("source closed"), std::string::npos) << after.error();
}

TEST(AravisDiscovery, FirstCameraFoundOrAClearMessage) {
  // "aravis:" on a machine without cameras (the fake interface is not searched by default).
  auto source = makeAravisSource("", SourceOptions{});
  if (!source) {
    EXPECT_NE(source.error().find("no camera found"), std::string::npos) << source.error();
  } else {
    EXPECT_FALSE(source.value()->describe().empty());
  }
}

}  // namespace
}  // namespace ls::capture
