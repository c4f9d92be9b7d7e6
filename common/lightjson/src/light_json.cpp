#include "ls/lightjson/light_json.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>

#include <nlohmann/json.hpp>

namespace ls {
namespace {

// Numbers are parsed straight to float32 (the lexer then uses strtof, correctly rounded), so
// the shortest float text written below reads back to the same bits with no double rounding.
using FloatJson = nlohmann::basic_json<std::map, std::vector, std::string, bool, std::int64_t,
                                       std::uint64_t, float>;

// --- Writing ---------------------------------------------------------------------------------

/// Shortest decimal text that reads back as exactly x (std::to_chars); "-0" becomes "-0.0" so a
/// JSON reader does not take it for the integer 0 and lose the sign.
void appendFloat(std::string& out, float x) {
  char buf[32];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof(buf), x);
  std::string_view s(buf, static_cast<std::size_t>(r.ptr - buf));
  out += s == "-0" ? std::string_view("-0.0") : s;
}

void appendVec3(std::string& out, const glm::vec3& v) {
  out += '[';
  for (int k = 0; k < 3; ++k) {
    if (k > 0) out += ", ";
    appendFloat(out, v[k]);
  }
  out += ']';
}

bool allFinite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

/// The rules every light obeys on disk: finite, unit direction, finite non-negative rgb.
/// Returns an empty string when the light is fine, else what is wrong.
std::string checkLight(const glm::vec3& d, const glm::vec3& c) {
  if (!allFinite(d)) return "direction: not finite";
  const glm::dvec3 dd(d);
  const double len = std::sqrt(dd.x * dd.x + dd.y * dd.y + dd.z * dd.z);
  if (std::abs(len - 1.0) > kUnitDirectionTolerance) {
    return "direction: not a unit vector (length " + std::to_string(len) + ")";
  }
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(c[k])) return "rgb[" + std::to_string(k) + "]: not finite";
    if (c[k] < 0.0f) return "rgb[" + std::to_string(k) + "]: negative";
  }
  return {};
}

/// The rule for a light's optional extent: a finite angle in [0, pi] radians.
std::string checkExtent(float e) {
  if (!std::isfinite(e)) return "extent: not finite";
  if (e < 0.0f) return "extent: negative";
  if (e > kMaxLightExtent) return "extent: above pi";
  return {};
}

/// Appends the light array, indenting each light by `indent` spaces; with `extents` (one per
/// light) each light also gets its "extent".
Status appendLights(std::string& out, const LightSet& set, const std::string& where,
                    int indent, std::span<const float> extents = {}) {
  if (set.direction.size() != set.rgb.size()) {
    return Error{where + ": " + std::to_string(set.direction.size()) + " directions but " +
                 std::to_string(set.rgb.size()) + " rgb values"};
  }
  if (!extents.empty() && extents.size() != set.size()) {
    return Error{where + ": " + std::to_string(extents.size()) + " extents for " +
                 std::to_string(set.size()) + " lights"};
  }
  if (set.empty()) {
    out += "[]";
    return {};
  }
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  out += "[\n";
  for (std::size_t i = 0; i < set.size(); ++i) {
    const std::string problem = checkLight(set.direction[i], set.rgb[i]);
    if (!problem.empty()) return Error{where + "[" + std::to_string(i) + "]." + problem};
    out += pad;
    out += "{\"direction\": ";
    appendVec3(out, set.direction[i]);
    out += ", \"rgb\": ";
    appendVec3(out, set.rgb[i]);
    if (!extents.empty()) {
      const std::string bad = checkExtent(extents[i]);
      if (!bad.empty()) return Error{where + "[" + std::to_string(i) + "]." + bad};
      out += ", \"extent\": ";
      appendFloat(out, extents[i]);
    }
    out += i + 1 < set.size() ? "},\n" : "}\n";
  }
  out += pad.substr(2);
  out += ']';
  return {};
}

/// ", \"sh\": [[r, g, b], ...]" (nine float triples); error if one is not finite.
Status appendSh(std::string& out, const ShCoefficients& sh, const std::string& where) {
  out += "\"sh\": [";
  for (std::size_t k = 0; k < sh.size(); ++k) {
    const glm::vec3 v(sh[k]);
    if (!allFinite(v)) return Error{where + ".sh[" + std::to_string(k) + "]: not finite"};
    if (k > 0) out += ", ";
    appendVec3(out, v);
  }
  out += ']';
  return {};
}

/// "meta": {...} as one line; strings escaped by nlohmann, numbers in shortest form.
Status appendMeta(std::string& out, const JsonMeta& meta) {
  out += "  \"meta\": {";
  bool first = true;
  for (const JsonMeta::Field& f : meta.fields) {
    if (!first) out += ", ";
    first = false;
    try {
      out += nlohmann::json(f.key).dump();
      out += ": ";
      if (const auto* s = std::get_if<std::string>(&f.value)) {
        out += nlohmann::json(*s).dump();
      } else if (const auto* d = std::get_if<double>(&f.value)) {
        if (!std::isfinite(*d)) return Error{"meta." + f.key + ": not finite"};
        char buf[32];
        const std::to_chars_result r = std::to_chars(buf, buf + sizeof(buf), *d);
        out.append(buf, r.ptr);
      } else if (const auto* i = std::get_if<std::int64_t>(&f.value)) {
        out += std::to_string(*i);
      } else {
        out += std::get<bool>(f.value) ? "true" : "false";
      }
    } catch (const nlohmann::json::exception&) {
      return Error{"meta." + f.key + ": not valid UTF-8"};
    }
  }
  out += "},\n";
  return {};
}

Status writeText(const std::filesystem::path& path, const Result<std::string>& text) {
  if (!text) return Error{path.string() + ": " + text.error()};
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return Error{path.string() + ": cannot open for writing"};
  f << text.value();
  f.flush();
  if (!f) return Error{path.string() + ": write failed"};
  return {};
}

Result<std::string> readText(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Error{path.string() + ": cannot open file"};
  std::ostringstream s;
  s << f.rdbuf();
  if (f.bad()) return Error{path.string() + ": read failed"};
  return s.str();
}

// --- Reading ---------------------------------------------------------------------------------

/// Parses text into the float-valued DOM; a parse error becomes one line.
Result<FloatJson> parseDocument(std::string_view text) {
  try {
    return FloatJson::parse(text.begin(), text.end());
  } catch (const FloatJson::exception& e) {
    // "[json.exception.parse_error.101] parse error at line 1, column 2: ..." -> the part after
    // the bracket, on one line.
    std::string what(e.what());
    const std::size_t close = what.find("] ");
    if (close != std::string::npos) what.erase(0, close + 2);
    for (char& c : what) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    return Error{"invalid JSON: " + what};
  }
}

Result<glm::vec3> readVec3(const FloatJson& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) return Error{where + ": expected an array of 3 numbers"};
  glm::vec3 v(0.0f);
  for (int k = 0; k < 3; ++k) {
    const FloatJson& x = j[static_cast<std::size_t>(k)];
    if (!x.is_number()) return Error{where + "[" + std::to_string(k) + "]: not a number"};
    v[k] = x.get<float>();
    // Decimal text beyond float range reads as Inf.
    if (!std::isfinite(v[k])) {
      return Error{where + "[" + std::to_string(k) + "]: not a finite float32"};
    }
  }
  return v;
}

Result<LightSet> readLights(const FloatJson& j, const std::string& where,
                            std::vector<float>* extents = nullptr) {
  if (!j.is_array()) return Error{where + ": expected an array of lights"};
  LightSet set;
  set.reserve(j.size());
  if (extents) extents->clear();
  bool anyExtent = false;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string at = where + "[" + std::to_string(i) + "]";
    const FloatJson& light = j[i];
    if (!light.is_object()) return Error{at + ": expected an object"};
    const auto d = light.find("direction");
    const auto c = light.find("rgb");
    if (d == light.end()) return Error{at + ": missing \"direction\""};
    if (c == light.end()) return Error{at + ": missing \"rgb\""};
    Result<glm::vec3> dir = readVec3(*d, at + ".direction");
    if (!dir) return Error{dir.error()};
    Result<glm::vec3> rgb = readVec3(*c, at + ".rgb");
    if (!rgb) return Error{rgb.error()};
    const std::string problem = checkLight(dir.value(), rgb.value());
    if (!problem.empty()) return Error{at + "." + problem};
    set.push(dir.value(), rgb.value());
    // Optional "extent": checked whenever present; a light without one is a point (0)
    float extent = 0.0f;
    if (const auto e = light.find("extent"); e != light.end()) {
      if (!e->is_number()) return Error{at + ".extent: not a number"};
      extent = e->get<float>();
      const std::string bad = checkExtent(extent);
      if (!bad.empty()) return Error{at + "." + bad};
      anyExtent = true;
    }
    if (extents) extents->push_back(extent);
  }
  if (extents && !anyExtent) extents->clear();  // none given: unknown, not all points
  return set;
}

Result<std::optional<ShCoefficients>> readSh(const FloatJson& parent, const std::string& where) {
  const auto j = parent.find("sh");
  if (j == parent.end()) return std::optional<ShCoefficients>{};
  if (!j->is_array() || j->size() != 9) return Error{where + "sh: expected 9 arrays of 3 numbers"};
  ShCoefficients sh{};
  for (std::size_t k = 0; k < 9; ++k) {
    Result<glm::vec3> v = readVec3((*j)[k], where + "sh[" + std::to_string(k) + "]");
    if (!v) return Error{v.error()};
    sh[k] = glm::dvec3(v.value());
  }
  return std::optional<ShCoefficients>(sh);
}

}  // namespace

Result<std::string> lightsToJson(const LightSet& lights, const JsonMeta* meta,
                                 const ShCoefficients* sh, std::span<const float> extents) {
  std::string out = "{\n";
  if (meta != nullptr && !meta->empty()) {
    if (Status s = appendMeta(out, *meta); !s) return Error{s.error()};
  }
  if (sh != nullptr) {
    out += "  ";
    if (Status s = appendSh(out, *sh, "frame"); !s) return Error{s.error()};
    out += ",\n";
  }
  out += "  \"lights\": ";
  if (Status s = appendLights(out, lights, "lights", 4, extents); !s) return Error{s.error()};
  out += "\n}\n";
  return out;
}

Result<std::string> sequenceToJson(std::span<const LightFrame> frames, const JsonMeta* meta,
                                   std::span<const ShCoefficients> sh) {
  if (!sh.empty() && sh.size() != frames.size()) {
    return Error{"sh: " + std::to_string(sh.size()) + " entries for " +
                 std::to_string(frames.size()) + " frames"};
  }
  std::string out = "{\n";
  if (meta != nullptr && !meta->empty()) {
    if (Status s = appendMeta(out, *meta); !s) return Error{s.error()};
  }
  out += "  \"frames\": [";
  for (std::size_t f = 0; f < frames.size(); ++f) {
    out += f == 0 ? "\n" : ",\n";
    out += "    {\"index\": " + std::to_string(frames[f].index) + ", ";
    if (!sh.empty()) {
      if (Status s = appendSh(out, sh[f], "frames[" + std::to_string(f) + "]"); !s)
        return Error{s.error()};
      out += ", ";
    }
    out += "\"lights\": ";
    const std::string where = "frames[" + std::to_string(f) + "].lights";
    if (Status s = appendLights(out, frames[f].lights, where, 6, frames[f].extent); !s)
      return Error{s.error()};
    out += '}';
  }
  out += frames.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return out;
}

Result<LightSet> parseLightsJson(std::string_view json) {
  Result<FloatJson> doc = parseDocument(json);
  if (!doc) return Error{doc.error()};
  if (!doc->is_object()) return Error{"expected a JSON object with \"lights\""};
  const auto lights = doc->find("lights");
  if (lights == doc->end()) return Error{"missing \"lights\""};
  return readLights(*lights, "lights");
}

Result<LightDocument> parseLightDocument(std::string_view json) {
  Result<FloatJson> doc = parseDocument(json);
  if (!doc) return Error{doc.error()};
  if (!doc->is_object()) return Error{"expected a JSON object with \"lights\""};
  const auto lights = doc->find("lights");
  if (lights == doc->end()) return Error{"missing \"lights\""};
  std::vector<float> extent;
  Result<LightSet> set = readLights(*lights, "lights", &extent);
  if (!set) return Error{set.error()};
  Result<std::optional<ShCoefficients>> sh = readSh(doc.value(), "");
  if (!sh) return Error{sh.error()};
  return LightDocument{std::move(set.value()), sh.value(), std::move(extent)};
}

Result<std::vector<LightFrame>> parseSequenceJson(std::string_view json) {
  Result<FloatJson> doc = parseDocument(json);
  if (!doc) return Error{doc.error()};
  if (!doc->is_object()) return Error{"expected a JSON object with \"frames\""};
  const auto frames = doc->find("frames");
  if (frames == doc->end()) return Error{"missing \"frames\""};
  if (!frames->is_array()) return Error{"frames: expected an array"};
  std::vector<LightFrame> out;
  out.reserve(frames->size());
  for (std::size_t f = 0; f < frames->size(); ++f) {
    const std::string at = "frames[" + std::to_string(f) + "]";
    const FloatJson& frame = (*frames)[f];
    if (!frame.is_object()) return Error{at + ": expected an object"};
    const auto index = frame.find("index");
    if (index == frame.end()) return Error{at + ": missing \"index\""};
    const bool nonNegative = index->is_number_unsigned() ||
                             (index->is_number_integer() && index->get<std::int64_t>() >= 0);
    if (!nonNegative) {
      return Error{at + ".index: expected a non-negative integer"};
    }
    const auto lights = frame.find("lights");
    if (lights == frame.end()) return Error{at + ": missing \"lights\""};
    std::vector<float> extent;
    Result<LightSet> set = readLights(*lights, at + ".lights", &extent);
    if (!set) return Error{set.error()};
    out.push_back({index->get<std::uint64_t>(), std::move(set.value()), std::move(extent)});
  }
  return out;
}

Status writeLightsJson(const std::filesystem::path& path, const LightSet& lights,
                       const JsonMeta* meta) {
  return writeText(path, lightsToJson(lights, meta));
}

Result<LightSet> readLightsJson(const std::filesystem::path& path) {
  Result<std::string> text = readText(path);
  if (!text) return Error{text.error()};
  Result<LightSet> set = parseLightsJson(text.value());
  if (!set) return Error{path.string() + ": " + set.error()};
  return set;
}

Status writeSequenceJson(const std::filesystem::path& path, std::span<const LightFrame> frames,
                         const JsonMeta* meta) {
  return writeText(path, sequenceToJson(frames, meta));
}

Result<std::unique_ptr<SequenceJsonWriter>> SequenceJsonWriter::open(
    const std::filesystem::path& path) {
  std::unique_ptr<SequenceJsonWriter> w(new SequenceJsonWriter());
  w->path_ = path;
  w->file_ = std::fopen(path.c_str(), "wb");
  if (w->file_ == nullptr) return Error{path.string() + ": cannot open for writing"};
  if (std::fputs("{\n  \"frames\": [", w->file_) < 0 || std::fflush(w->file_) != 0)
    return Error{path.string() + ": write failed"};
  return w;
}

SequenceJsonWriter::~SequenceJsonWriter() { (void)close(); }

Status SequenceJsonWriter::append(const LightFrame& frame, const ShCoefficients* sh) {
  if (file_ == nullptr) return Error{path_.string() + ": closed"};
  std::string out = frames_ == 0 ? "\n" : ",\n";
  out += "    {\"index\": " + std::to_string(frame.index) + ", ";
  if (sh != nullptr) {
    if (Status s = appendSh(out, *sh, "frames[" + std::to_string(frames_) + "]"); !s) return s;
    out += ", ";
  }
  out += "\"lights\": ";
  const std::string where = "frames[" + std::to_string(frames_) + "].lights";
  if (Status s = appendLights(out, frame.lights, where, 6, frame.extent); !s) return s;
  out += '}';
  if (std::fwrite(out.data(), 1, out.size(), file_) != out.size() || std::fflush(file_) != 0)
    return Error{path_.string() + ": write failed"};
  ++frames_;
  return {};
}

Status SequenceJsonWriter::close(const JsonMeta* meta) {
  if (file_ == nullptr) return {};
  std::string out = frames_ == 0 ? "]" : "\n  ]";
  Status metaStatus;
  if (meta != nullptr && !meta->empty()) {
    std::string m;
    metaStatus = appendMeta(m, *meta);
    if (metaStatus) {
      // appendMeta writes `  "meta": {...},\n` for a place before "frames".
      while (!m.empty() && (m.back() == '\n' || m.back() == ',')) m.pop_back();
      out += ",\n" + m;
    }
  }
  out += "\n}\n";
  const bool ok = std::fwrite(out.data(), 1, out.size(), file_) == out.size();
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) return Error{path_.string() + ": write failed"};
  if (!metaStatus) return Error{path_.string() + ": " + metaStatus.error()};
  return {};
}

Result<std::vector<LightFrame>> readSequenceJson(const std::filesystem::path& path) {
  Result<std::string> text = readText(path);
  if (!text) return Error{text.error()};
  Result<std::vector<LightFrame>> frames = parseSequenceJson(text.value());
  if (!frames) return Error{path.string() + ": " + frames.error()};
  return frames;
}

}  // namespace ls
