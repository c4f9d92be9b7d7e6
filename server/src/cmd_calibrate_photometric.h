#pragma once
// lightstream-server calibrate photometric | merge: the photometric calibration commands.
#include <CLI/CLI.hpp>

namespace ls::cli {

/// Adds `photometric` (logarithmic fit from gray patches) and `merge` (Debevec-Malik curve from
/// an exposure series) to an existing `calibrate` subcommand.
void addCalibratePhotometricCommands(CLI::App& calibrate);

}  // namespace ls::cli
