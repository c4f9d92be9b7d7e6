#pragma once
// Light lists as JSON (DESIGN.md "Contracts"):
//   one frame:  {"lights": [{"direction": [x, y, z], "rgb": [r, g, b]}, ...]}
//   a sequence: {"frames": [{"index": k, "lights": [...]}, ...]}
// with an optional "sh": [[r, g, b] x 9] beside "lights" (the SH L2 of the frame's radiance,
// sh.h: real basis, DESIGN.md order, irradiance E(n) = Sum A_l L_lm Y_lm(n) with A = pi, 2pi/3,
// pi/4; written as float32, finite, any sign; readers that do not want it ignore it, and a
// document without it is read as before) and an optional "meta" object of named strings, numbers and booleans beside them. Readers
// ignore members they do not know. A light may carry an optional "extent": its angular radius
// in radians (the patch of sky a cell light stands for, the size of its shadow's penumbra;
// finite, in [0, pi]); writers give every light one when the list has extents (cell levels),
// none otherwise, and a reader takes a light without one as a point (0) when others have it.
//
// Numbers are the shortest decimal that reads back as the same float32 (std::to_chars), so a
// write-read round trip is bit-exact and files stay small. Writers refuse NaN and Inf; both
// writer and reader hold lights to the same rules: finite unit directions (|d| within 1e-3 of
// 1), finite non-negative rgb.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "ls/core/light_set.h"
#include "ls/core/result.h"
#include "ls/core/sh.h"

namespace ls {

/// Tolerance on |direction| - 1 for a light to count as a unit vector.
inline constexpr double kUnitDirectionTolerance = 1e-3;
/// Largest "extent" a light may carry (radians).
inline constexpr float kMaxLightExtent = 3.14159265f;

/// Extra top-level information written as "meta": {"key": value, ...}, in insertion order.
struct JsonMeta {
  using Value = std::variant<std::string, double, std::int64_t, bool>;
  struct Field {
    std::string key;
    Value value;
  };
  std::vector<Field> fields;

  JsonMeta& set(std::string key, Value value) {
    fields.push_back({std::move(key), std::move(value)});
    return *this;
  }
  bool empty() const { return fields.empty(); }
};

/// One frame of a sequence.
struct LightFrame {
  std::uint64_t index = 0;  ///< frame number
  LightSet lights;
  std::vector<float> extent;  ///< each light's "extent" (radians), or empty: none written / read

  LightFrame() = default;
  /// {index, lights} as before extents, or {index, lights, extent}.
  LightFrame(std::uint64_t i, LightSet l, std::vector<float> e = {})
      : index(i), lights(std::move(l)), extent(std::move(e)) {}
};

/// A one-frame document: its lights and, if it has one, its "sh".
struct LightDocument {
  LightSet lights;
  std::optional<ShCoefficients> sh;
  std::vector<float> extent;  ///< each light's "extent" (radians); empty when no light has one
};

/// {"lights": [...]} for one frame (plus "meta" when given and non-empty, and each light's
/// "extent" when `extents` is not empty). Error if a value is NaN or Inf, a direction is not
/// unit, an rgb is negative, an extent is outside [0, pi], or the arrays differ in length.
Result<std::string> lightsToJson(const LightSet& lights, const JsonMeta* meta = nullptr,
                                 const ShCoefficients* sh = nullptr,
                                 std::span<const float> extents = {});
/// {"frames": [{"index": k, "lights": [...]}, ...]} (plus "meta"), same rules (each frame's
/// lights with their "extent" when LightFrame::extent is not empty).
/// With `sh` non-empty (one per frame, else an error), each frame also gets its "sh".
Result<std::string> sequenceToJson(std::span<const LightFrame> frames,
                                   const JsonMeta* meta = nullptr,
                                   std::span<const ShCoefficients> sh = {});

/// Parses and validates a one-frame document; errors name the offending element
/// ("lights[3].rgb[1]: negative").
Result<LightSet> parseLightsJson(std::string_view json);
/// The same with the optional "sh" (nine arrays of three finite numbers when present).
Result<LightDocument> parseLightDocument(std::string_view json);
/// Parses and validates a sequence document.
Result<std::vector<LightFrame>> parseSequenceJson(std::string_view json);

/// The same through files; errors start with the path.
Status writeLightsJson(const std::filesystem::path& path, const LightSet& lights,
                       const JsonMeta* meta = nullptr);
Result<LightSet> readLightsJson(const std::filesystem::path& path);
Status writeSequenceJson(const std::filesystem::path& path, std::span<const LightFrame> frames,
                         const JsonMeta* meta = nullptr);
Result<std::vector<LightFrame>> readSequenceJson(const std::filesystem::path& path);

/// Writes a sequence document as it goes, so memory stays flat and a stopped writer loses
/// nothing it was given: open() writes the head, append() one frame (checked by the rules
/// above, written and flushed at once; a refused frame writes nothing), close() the end and an
/// optional "meta" (after the frames). Only a killed process leaves the document unclosed.
class SequenceJsonWriter {
 public:
  static Result<std::unique_ptr<SequenceJsonWriter>> open(const std::filesystem::path& path);
  ~SequenceJsonWriter();  ///< closes (without meta) if close() was not called
  SequenceJsonWriter(const SequenceJsonWriter&) = delete;
  SequenceJsonWriter& operator=(const SequenceJsonWriter&) = delete;

  /// With `sh`, the frame also gets its "sh" (as sequenceToJson writes it).
  Status append(const LightFrame& frame, const ShCoefficients* sh = nullptr);
  Status close(const JsonMeta* meta = nullptr);
  std::uint64_t frames() const { return frames_; }

 private:
  SequenceJsonWriter() = default;
  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
  std::uint64_t frames_ = 0;
};

}  // namespace ls
