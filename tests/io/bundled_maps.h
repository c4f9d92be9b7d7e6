// The six bundled maps (data/hdri), each loaded once per test process at the default 360 x 90
// and sanitised, for the tests that check methods and weightings on real data.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ls/core/polar_map.h"
#include "ls/io/image_io.h"

namespace ls::test {

inline const std::vector<std::string> kBundledMaps = {"apartment", "forest", "night",
                                                      "park",      "studio", "sunset"};

/// A bundled map by name ("park"); an empty map and a test failure when it cannot be read.
inline const PolarMap& bundledMap(const std::string& name) {
  static std::map<std::string, PolarMap> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    const Result<LoadedMap> m =
        loadEnvironmentMap(std::filesystem::path(LS_DATA_DIR) / "hdri" / (name + ".exr"));
    EXPECT_TRUE(m.ok()) << (m.ok() ? "" : m.error());
    it = cache.emplace(name, m.ok() ? m.value().map : PolarMap()).first;
  }
  return it->second;
}

}  // namespace ls::test
