#pragma once
// Moved to ls_lightjson (common/lightjson): include "ls/lightjson/light_json.h". This forward
// stays until the server's commands that still include it (cmd_record.cpp, cmd_sample.cpp) do.
#include "ls/lightjson/light_json.h"
