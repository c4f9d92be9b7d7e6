#pragma once
// Reading a take (the lightstream layer of ls_record): what `inspect` reports and what `export`
// takes out of it. One StreamTracker counts the frames for the recorder, inspect and export, so
// their counts are the same by construction on a whole take; export says how many of them it
// could not assemble (TakeExport::incomplete).
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ls/core/light_set.h"
#include "ls/core/result.h"
#include "ls/record/mcap.h"

namespace ls::record {

struct TakeTopic {
  std::uint64_t messages = 0, bytes = 0;
};

/// One StreamInfo that started a segment (at most 1000 are kept).
struct TakeStream {
  std::string stream, source, levelWeighting, method;
  std::uint64_t lightCount = 0, layers = 0, levels = 0;
  double fps = 0.0;
};

/// What `inspect` reports.
struct TakeSummary {
  std::string path;
  std::uint64_t fileBytes = 0;
  std::string library;
  bool hasSummary = false;
  bool scanned = false;       ///< every chunk was read and CRC-checked (not --quick)
  bool complete = false;      ///< DataEnd, summary and footer intact (or --quick: assumed)
  double durationS = 0.0;
  std::uint64_t messages = 0;
  /// Distinct frames (StreamTracker, as the recorder counts them); --quick: the recorder's
  /// count from its closing record, else the layer-0 (or lowest level) messages.
  std::uint64_t frames = 0;
  double rateHz = 0.0;
  std::size_t layers = 0, levels = 0;
  std::uint64_t sequenceGaps = 0, framesMissing = 0;  ///< scanned only
  std::uint64_t staleResends = 0;  ///< late-joiner re-sends of an older frame, not counted
  std::vector<TakeStream> streams;                      ///< scanned only
  std::vector<std::map<std::string, std::string>> segments;  ///< lightstream.segment records
  std::map<std::string, TakeTopic> topics;
  /// The recorder's closing record (absent when it was killed before closing).
  std::optional<std::map<std::string, std::string>> recorder;
  std::uint64_t chunks = 0, badChunks = 0;
  std::vector<std::string> issues;  ///< open and read problems, one line each
};

struct InspectOptions {
  bool quick = false;  ///< the summary only (no CRC check, no gap count) when there is one
};

/// "512 B", "12.3 kB", "45.6 MB": sizes in reports.
std::string formatBytes(std::uint64_t bytes);

/// Reads (or, quick, looks up) a take. Errors: the file cannot be opened (kNotFound,
/// kIoError), is not MCAP (kCorrupt), or holds no message at all (kEmpty: a header only, a file
/// cut before its first chunk, a recording that got nothing). Damaged chunks are not an error
/// here: they are counted (badChunks) and named (issues).
Result<TakeSummary> inspectTake(const std::filesystem::path& path, InspectOptions options = {});
/// The report as the text `inspect` prints, and as JSON (`inspect --format json`).
std::string formatSummaryText(const TakeSummary& s);
std::string formatSummaryJson(const TakeSummary& s);

struct ExportOptions {
  std::string stream;  ///< empty: the take's first stream
  int layers = -1;     ///< >= 0: layers 0..K (equal weights)
  int level = -1;      ///< >= 0: light level K (a take with levels); default: the cells
};

struct ExportedFrame {
  std::uint64_t sequence = 0;
  LightSet lights;
  std::vector<float> extents;
};

struct TakeExport {
  std::string stream;
  std::vector<ExportedFrame> frames;
  std::uint64_t takeFrames = 0;   ///< the take's frames of this stream (StreamTracker)
  /// takeFrames - frames: frames the receiver could not assemble at the chosen layers / level:
  /// before the take's first StreamInfo, or missing some of their messages (the take starts or
  /// ends inside a frame, a damaged chunk, a layer not recorded), or refused (rejections).
  std::uint64_t incomplete = 0;
  std::uint64_t segments = 0, missed = 0;
  std::string rejections;              ///< "" or the receiver's description
  std::vector<std::string> events;     ///< the receiver's events (segments, choices)
  std::vector<std::string> issues;     ///< read problems
};

/// The frames of one stream of a take, assembled as a live receiver would. Errors: as
/// inspectTake; kInvalidArgument for layers and level together; kEmpty when the take has no
/// lightstream message or no frame could be assembled.
Result<TakeExport> exportTake(const std::filesystem::path& path, const ExportOptions& options);

}  // namespace ls::record
