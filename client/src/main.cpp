// lightstream-client: the GL render node. main only fills ClientOptions from the command line
// and runs one ls::client::ClientApp.
#include <csignal>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "ls/cli/budget_options.h"
#include "ls/cli/contract.h"
#include "ls/cli/options.h"
#include "ls/client/client_app.h"

namespace {

extern "C" void onStopSignal(int) { ls::client::stopRequested().store(true); }

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  spdlog::set_default_logger(spdlog::stderr_color_mt("lightstream-client"));
  spdlog::set_pattern("%v");

  ls::client::ClientOptions o;
  CLI::App app{"lightstream-client: relights a scene with the directional lights of a light "
               "stream (or a light list), with shadows, glossy materials and tone mapping",
               "lightstream-client"};
  app.set_version_flag("--version", std::string("lightstream-client ") + LS_VERSION);
  ls::cli::CommandLine commandLine("lightstream-client");
  ls::cli::CommandLine::prepare(app);

  // Input.
  auto* connect = app.add_option("--connect", o.connect,
                                 "ZeroMQ endpoint of a lightstream server or relay "
                                 "(tcp://HOST:PORT)");
  app.add_option("--stream", o.stream, "Stream id")->capture_default_str();
  app.add_option("--client-key", o.clientKey, "CURVE: this client's key file (keygen .key)");
  app.add_option("--server-key", o.serverKey, "CURVE: the server's public key file (.pub)");
  auto* lightsJson = app.add_option(
      "--lights-json", o.lightsJson,
      "Render a light list instead of a stream: {\"lights\": [...]} or {\"frames\": [...]} "
      "(the sample command's JSON), read at start-up");
  connect->excludes(lightsJson);
  // Budget: the options of listen and record (ls::cli::addBudgetOptions); a light list takes
  // --lights only.
  ls::cli::addBudgetOptions(app, o.budget);
  app.add_option("--frame-ms", o.frameMs,
                 "Frame-time target T (ms), 0: off. On a stream with levels it moves the "
                 "subscription between the levels (lights) and the shadow maps on their own "
                 "ladder: over T the light level goes down first, shadow maps only at the "
                 "smallest level (or when fewer lights would not help); under 0.8 T shadow maps "
                 "come back first. On equal layers: a prefix of the lights, as before")
      ->capture_default_str();
  // Scene and look.
  app.add_option("--scene", o.scene,
                 "glTF 2.0 / OBJ / PLY file replacing the built-in bunny and sphere");
  app.add_flag("--no-ground", [&o](std::int64_t) { o.ground = false; },
               "No ground plane under the objects");
  app.add_option("--data-dir", o.dataDir,
                 "Folder holding models/bunny.glb for the built-in scene (default: the build's "
                 "data/)");
  app.add_option("--roughness", o.roughness, "Roughness of every material, (0, 1]")
      ->check(ls::cli::inRange(1e-6, 1.0));
  app.add_option("--exposure", o.exposureEv,
                 "Fixed exposure EV (scale 2^EV) instead of the adapted log-average; with "
                 "--format exr the linear values are multiplied by 2^EV");
  app.add_option("--tonemap", o.toneMap,
                 "reinhard | none (linear); default reinhard, none with --format exr (which "
                 "refuses reinhard: EXR is linear radiance)")
      ->check(ls::cli::nameCheck([](const std::string& n) { return n == "reinhard" || n == "none"; }, "reinhard | none"));
  app.add_option("--view", o.view, "normal | lights (only the light backdrop)")
      ->capture_default_str()
      ->check(ls::cli::nameCheck([](const std::string& n) { return n == "normal" || n == "lights"; }, "normal | lights"));
  app.add_flag("--lights-inset", o.lightsInset,
               "Show the lights as dots on a fisheye inset of the upper hemisphere");
  app.add_option("--shadows", o.shadows, "Shadow maps for the first S lights")
      ->capture_default_str()
      ->check(ls::cli::integerIn(0, 1 << 16));
  app.add_flag("--backdrop,!--no-backdrop", o.backdrop,
               "Draw the stream's environment image behind the scene, through the same camera "
               "and tone map (default, when the stream offers it; --no-backdrop: black, and the "
               "node does not take the image's topic, at most 16 KB at 2 Hz)");
  app.add_flag("--cluster,!--no-cluster", o.cluster,
               "Lights beyond S share the shadow maps of their clusters (paper 4.3) instead of "
               "being lit without shadow (default; --no-cluster: lit without shadow)");
  app.add_option("--shadow-updates", o.shadowUpdates,
                 "Stream: at most N shadow maps whose light moved are redrawn per frame, most "
                 "moved first; the rest keep their last map (0: no limit; a --lights-json list "
                 "always redraws every moved map)")
      ->capture_default_str()
      ->check(CLI::Range(0, 4096));
  app.add_flag("--hard-shadows", o.hardShadows,
               "Every light casts a hard shadow (its angular extent, where the stream carries "
               "it, no longer sizes its penumbra)");
  app.add_flag("--no-culling", [&o](std::int64_t) { o.culling = false; },
               "Turn off angular-region culling (paper 4.1)");
  app.add_flag("--no-glossy-sets", [&o](std::int64_t) { o.glossySets = false; },
               "Use every light for the glossy lobe (paper 4.2 off)");
  // Output.
  app.add_option("--width", o.width, "Window or image width, pixels")
      ->capture_default_str()
      ->check(ls::cli::integerIn(1, 16384));
  app.add_option("--height", o.height, "Window or image height, pixels")
      ->capture_default_str()
      ->check(ls::cli::integerIn(1, 16384));
  app.add_flag("--vsync", o.vsync, "Window: wait for the display's refresh");
  app.add_flag("--headless", o.headless, "No window: EGL without a display");
  app.add_option("--frames", o.frames,
                 "Stop after N frames (0: until Esc, the end of the light list, or --timeout "
                 "headless)")
      ->capture_default_str()
      ->check(ls::cli::integerIn(0, std::int64_t{1} << 40));
  app.add_option("--out", o.out,
                 "Folder: headless frames DIR/frame-000000.png|exr, and S-key screenshots");
  app.add_option("--format", o.format,
                 "png (tone-mapped sRGB) | exr (linear float RGB radiance, times 2^EV with "
                 "--exposure; no tone map)")
      ->capture_default_str()
      ->check(ls::cli::nameCheck([](const std::string& n) { return n == "png" || n == "exr"; }, "png | exr"));
  app.add_option("--stats", o.stats, "Write a JSON summary of the run at exit");
  app.add_option("--timeout", o.timeoutSeconds,
                 "Give up after this many seconds without a first frame (headless: without any "
                 "frame)")
      ->capture_default_str()
      ->check(ls::cli::inRange(0.001, 1e9));
  app.add_flag("--print-stats", o.printStats,
               "Print the server's Stats message once a second (fps, stage medians/p99, drops)");
  app.add_flag("-q,--quiet", o.quiet, "Print only warnings and errors");

  // Runs after a successful parse; every failure is one line (ls_cli's contract: a user error
  // exit 1, an unexpected one exit 2).
  app.callback([&o] {
    ls::Result<std::unique_ptr<ls::client::ClientApp>> client = ls::client::ClientApp::create(o);
    if (!client) throw ls::cli::UserError(client.error());
    if (ls::Status st = client.value()->run(); !st) throw ls::cli::UserError(st.error());
  });
  return commandLine.run(app, argc, argv);
}
