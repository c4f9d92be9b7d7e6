#include "ls/client/light_input.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ls/core/sanitize.h"
#include "ls/lightjson/light_json.h"

namespace ls::client {

Result<std::vector<OfflineFrame>> loadLightsJson(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{path.string() + ": cannot read file"};
  std::stringstream text;
  text << in.rdbuf();
  // Which of the two documents it is; ls_lightjson then parses and validates it.
  bool sequence = false;
  try {
    const nlohmann::json doc = nlohmann::json::parse(text.str());
    if (!doc.is_object()) return Error{path.string() + ": not a JSON object"};
    sequence = doc.contains("frames");
    if (!sequence && !doc.contains("lights")) {
      return Error{path.string() + ": neither \"lights\" nor \"frames\" at the top level"};
    }
  } catch (const nlohmann::json::exception& e) {
    std::string what = e.what();
    if (const std::size_t nl = what.find('\n'); nl != std::string::npos) what.resize(nl);
    return Error{path.string() + ": not valid JSON: " + what};
  }
  std::vector<OfflineFrame> frames;
  if (sequence) {
    Result<std::vector<LightFrame>> seq = parseSequenceJson(text.str());
    if (!seq) return Error{path.string() + ": " + seq.error()};
    if (seq->empty()) return Error{path.string() + ": \"frames\" is empty"};
    frames.reserve(seq->size());
    for (LightFrame& f : seq.value())
      frames.push_back({f.index, std::move(f.lights), std::move(f.extent)});
  } else {
    Result<LightDocument> one = parseLightDocument(text.str());
    if (!one) return Error{path.string() + ": " + one.error()};
    frames.push_back({0, std::move(one->lights), std::move(one->extent)});
  }
  return frames;
}

bool renderable(const LightSet& lights) {
  if (!lights.consistent()) return false;
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const glm::vec3& d = lights.direction[i];
    const glm::vec3& c = lights.rgb[i];
    if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z)) return false;
    if (!isValidRadiance(c.x) || !isValidRadiance(c.y) || !isValidRadiance(c.z)) return false;
  }
  return true;
}

LightSet prefixOf(const LightSet& lights, std::size_t n) {
  if (n >= lights.size()) return lights;
  return lights.prefix(n);
}

}  // namespace ls::client
