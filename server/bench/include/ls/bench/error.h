#pragma once
// The bench suites' failures: a map that cannot be read, a folder that cannot be written, an
// option the suite cannot run with. One line, naming what failed; the command prints it as its
// own error (exit 1).
#include <stdexcept>

namespace ls::bench {

struct BenchError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace ls::bench
