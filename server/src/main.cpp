// lightstream-server: the capture server's command line. main only fills option structs and
// hands them to the libraries; every subcommand lives in its own file.
#include <csignal>
#include <cstdio>
#include <string_view>
#include <exception>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "cli_common.h"
#include "ls/cli/contract.h"
#include "cmd_calibrate_photometric.h"

namespace {

extern "C" void onStopSignal(int) { ls::cli::stopRequested().store(true); }

// Installed during static initialisation, before main(): serve, relay, listen, record and play
// end cleanly on SIGINT / SIGTERM at any moment of their start-up.
const bool kSignalsInstalled = [] {
  (void)ls::cli::stopRequested();
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  return true;
}();

// The commands that poll stopRequested(); every other one gets the default actions back.
bool handlesSignals(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "serve" || a == "relay" || a == "listen" || a == "record" || a == "play") return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  if (!kSignalsInstalled || !handlesSignals(argc, argv)) {
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    if (ls::cli::stopRequested().load()) std::raise(SIGTERM);
  }
  // Logs go to stderr so that stdout can carry a light list.
  spdlog::set_default_logger(spdlog::stderr_color_mt("lightstream"));
  spdlog::set_pattern("%v");

  ls::cli::CommandLine commandLine("lightstream-server");
  // Renamed in 0.2 (docs/usage.md, "One vocabulary"): the old names work, with a warning, for
  // one release.
  commandLine.addRenamed({"play", "--rate", {"--speed"}});
  commandLine.addRenamed({"inspect", "--json", {"--format", "json"}});
  commandLine.addRenamed({"listen", "--stats", {"--print-stats"}});
  commandLine.addRenamed({"relay", "--seconds", {"--duration"}});
  // One name per meaning: the client's --exposure is a display EV, its --cluster a switch.
  commandLine.addRenamed({"synth", "--exposure", {"--sensor-exposure"}});
  commandLine.addRenamed({"bench", "--cluster", {"--cluster-budget"}});
  for (const char* c : {"fisheye", "equidistant", "photometric", "merge"})
    commandLine.addRenamed({c, "--output", {"--out"}});

  CLI::App app{"lightstream-server: HDR environment maps and video to ordered directional lights "
               "(Havran et al., EGSR 2005)",
               "lightstream-server"};
  app.set_version_flag("--version", std::string("lightstream-server ") + LS_VERSION);
  ls::cli::CommandLine::prepare(app);  // before the subcommands: they inherit it
  app.require_subcommand(1);
  app.fallthrough();  // `serve --config FILE` as well as `--config FILE serve`
  // Options of any subcommand from a file, one [section] per subcommand, e.g. [serve].
  app.set_config("--config", "", "Read options from this TOML/INI file: [serve] source = \"...\"");
  ls::cli::addSampleCommand(app);
  ls::cli::addBenchCommand(app);
  ls::cli::addScoreCommand(app);
  ls::cli::addSynthCommand(app);
  ls::cli::addServeCommand(app);
  ls::cli::addListenCommand(app);
  ls::cli::addRelayCommand(app);
  ls::cli::addRecordCommands(app);
  CLI::App* calibrate =
      app.add_subcommand("calibrate", "Calibrate the camera: lens geometry or sensor response");
  calibrate->require_subcommand(1);
  ls::cli::addCalibrateFisheyeCommands(*calibrate);
  ls::cli::addCalibratePhotometricCommands(*calibrate);

  return commandLine.run(app, argc, argv);
}
