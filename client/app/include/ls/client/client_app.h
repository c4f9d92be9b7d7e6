#pragma once
// ClientApp: the render node. It takes its lights from a stream (net::StreamClient, subscribing
// only to the layers its budget uses) or from a light list file read at start-up, renders the
// newest complete frame with ls_render (a frame that arrives while one is drawn replaces the
// pending one: the receiver's mailbox keeps only the newest), adapts the light and shadow counts
// to a frame-time target and a byte rate (on a stream with levels LevelBudget, which moves the
// subscription between the levels; otherwise BudgetController, a prefix of what arrives), and
// shows the result in a window or writes it
// (headless: PNG, tone-mapped sRGB, or linear float EXR) with a JSON summary of what it measured.
//
// Window keys: Esc quits, + and - raise and lower the light budget one ladder step (2^(1/4), or
// one level of the stream),
// S writes a screenshot (PNG) into --out or the working folder.
//
// Latency: capture -> displayed on the capture host's clock. The stream's StreamInfo carries
// wall_clock_offset_ns (the server's wall clock minus its monotonic clock), so the display time
// on the capture host's monotonic clock is (this host's wall clock - offset), and the latency
// is that minus the frame's capture_time_ns. Across hosts this needs their wall clocks in sync
// (NTP/PTP); on one host it is exact.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "ls/core/result.h"
#include "ls/render/renderer.h"
#include "ls/wire/budget_request.h"

namespace ls::client {

/// Everything the command line sets; defaults as documented by --help.
struct ClientOptions {
  // Input: exactly one of connect / lightsJson.
  std::string connect;              ///< ZeroMQ endpoint of a server or relay
  std::string stream = "default";   ///< stream id
  std::string clientKey, serverKey; ///< CURVE key files (both or none)
  std::filesystem::path lightsJson; ///< {"lights": ...} or {"frames": ...}, read at start-up
  /// Stream budget, as listen's (--lights, --layers, --level, --rate, --target-error,
  /// --weights; wire::budgetFromRequest maps and checks it). A light list takes --lights only.
  wire::BudgetRequest budget;
  // Scene and look.
  std::filesystem::path scene;      ///< empty: the built-in scene
  bool ground = true;
  std::optional<float> roughness;   ///< overrides every material, (0, 1]
  /// Fixed exposure instead of the adapted one; --format exr: the linear values times 2^EV.
  std::optional<double> exposureEv;
  /// reinhard | none; empty: reinhard for png, none for exr (which writes linear radiance and
  /// refuses reinhard).
  std::string toneMap;
  std::string view = "normal";      ///< normal | lights
  bool lightsInset = false;
  /// Draw the stream's environment image behind the scene (subscribes to its topic; costs the
  /// node that topic's bandwidth, at most 16 KB at 2 Hz); false: --no-backdrop.
  bool backdrop = true;
  std::size_t shadows = 16;         ///< shadow maps for the first S lights
  bool cluster = true;              ///< lights beyond S take their cluster's shadow map (4.3; ls_render's measured default)
  bool culling = true;              ///< angular-region culling (4.1)
  bool glossySets = true;           ///< glossy L/H light sets (4.2)
  /// Stream: at most this many moved shadow maps redrawn per frame, most moved first (0: no
  /// limit). A light list (--lights-json) always redraws every moved map.
  std::size_t shadowUpdates = render::RenderSettings{}.shadowUpdateBudget;
  bool hardShadows = false;         ///< every light hard, its extent ignored
  double frameMs = 0.0;             ///< frame-time target (0: off)
  // Output.
  int width = 640, height = 480;
  bool vsync = false;
  bool headless = false;
  std::uint64_t frames = 0;         ///< stop after N frames (0: until Esc / end of input)
  std::filesystem::path out;        ///< folder for frame-NNNNNN.png|exr (headless) and screenshots
  std::string format = "png";       ///< png | exr
  std::filesystem::path stats;      ///< JSON summary at exit
  double timeoutSeconds = 10.0;     ///< give up after this long without a stream frame
  bool printStats = false;          ///< print the server's Stats once a second
  bool quiet = false;
  std::filesystem::path dataDir;    ///< folder with models/bunny.glb (empty: the build's data/)
};

/// Checks the options alone (no file or network access): one line naming the option.
Status validateOptions(const ClientOptions& options);

/// Set from a signal handler: the loop ends after the current frame and the app exits cleanly.
std::atomic<bool>& stopRequested();

class ClientApp {
 public:
  /// Validates the options, reads the light list and the scene, creates the GL context and the
  /// renderer, and connects to the stream. Every failure is one line.
  static Result<std::unique_ptr<ClientApp>> create(const ClientOptions& options);
  ~ClientApp();
  ClientApp(const ClientApp&) = delete;
  ClientApp& operator=(const ClientApp&) = delete;

  /// Runs until Esc / window closed / --frames / the end of the light list / a signal / the
  /// timeout; writes the stats. An error (no frame within the timeout, a file that cannot be
  /// written) is one line.
  Status run();

 private:
  struct Impl;
  explicit ClientApp(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::client
