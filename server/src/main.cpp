// lightstream-server: the capture server's command line. main only fills option structs and
// hands them to the libraries; every subcommand lives in its own file.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "cli_common.h"
#include "cmd_calibrate_photometric.h"

int main(int argc, char** argv) {
  // Logs go to stderr so that stdout can carry a light list.
  spdlog::set_default_logger(spdlog::stderr_color_mt("lightstream"));
  spdlog::set_pattern("%v");

  CLI::App app{"lightstream-server: HDR environment maps and video to ordered directional lights "
               "(Havran et al., EGSR 2005)",
               "lightstream-server"};
  app.set_version_flag("--version", std::string("lightstream-server ") + LS_VERSION);
  app.require_subcommand(1);
  app.fallthrough();  // `serve --config FILE` as well as `--config FILE serve`
  // Options of any subcommand from a file, one [section] per subcommand, e.g. [serve].
  app.set_config("--config", "", "Read options from this TOML/INI file: [serve] source = \"...\"");
  ls::cli::addSampleCommand(app);
  ls::cli::addBenchCommand(app);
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

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const ls::cli::UserError& e) {
    std::fprintf(stderr, "lightstream-server: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lightstream-server: unexpected error: %s\n", e.what());
    return 2;
  }
  return 0;
}
