#pragma once
// The recording commands, one file each (addRecordCommands in cli_common.h registers them all):
// cmd_record.cpp (record), cmd_play.cpp (play), cmd_take.cpp (inspect, export, recover). The
// work is ls_record's (Recorder, Player, inspectTake, exportTake, recover).
#include <string>

#include <CLI/CLI.hpp>

#include "ls/core/result.h"

namespace ls::cli {

void addPlayCommand(CLI::App& app);
void addTakeCommands(CLI::App& app);
/// A library error as the one-line user error (exit 1).
[[noreturn]] void failWith(const Error& error);

}  // namespace ls::cli
