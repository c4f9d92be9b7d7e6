#pragma once
// Shared pieces of the server's subcommands: user errors, option parsing helpers, timing.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "ls/cli/contract.h"  // UserError: one line, exit 1
#include "ls/core/pattern.h"
#include "ls/core/polar_map.h"
#include "ls/core/temporal_filter.h"
#include "ls/core/warp.h"

namespace ls::cli {

/// Set by SIGINT / SIGTERM. main.cpp installs the handler before main() runs, so a signal during
/// start-up is not lost; serve, relay and listen poll it and end cleanly (exit 0). For every
/// other command main restores the default action before running it.
std::atomic<bool>& stopRequested();


/// Runs fn; a library's own error type (one line, e.g. ls::bench::BenchError) is rethrown as
/// a UserError, so the command prints it as its error and exits 1.
template <class LibraryError, class Fn>
void asUserError(Fn&& fn) {
  try {
    fn();
  } catch (const LibraryError& e) {
    throw UserError(e.what());
  }
}

/// "WxH" -> (W, H), both in [1, 16384] (ls::parsePolarSize; UserError otherwise).
using Size2 = PolarSize;
Size2 parseSize(const std::string& text);

/// Seconds since an arbitrary epoch, monotonic.
inline double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}


/// Subcommand registration: each adds itself to the app and sets its callback.
void addSampleCommand(CLI::App& app);
void addBenchCommand(CLI::App& app);
/// `score` (cmd_score.cpp): the Figure-6 errors of light lists against a map.
void addScoreCommand(CLI::App& app);
/// `synth` (cmd_synth.cpp): a synthetic HDR fisheye sequence on disk.
void addSynthCommand(CLI::App& app);
/// Streaming (cmd_serve.cpp, cmd_listen.cpp, cmd_relay.cpp): serve, listen, relay, keygen.
void addServeCommand(CLI::App& app);
void addListenCommand(CLI::App& app);
void addRelayCommand(CLI::App& app);
/// Recordings (cmd_record.cpp): record, play, inspect, export, recover.
void addRecordCommands(CLI::App& app);
/// `calibrate fisheye` and `calibrate equidistant` (cmd_calibrate_fisheye.cpp).
void addCalibrateFisheyeCommands(CLI::App& calibrate);

}  // namespace ls::cli
