// files:GLOB — a sequence of image files as camera frames, in name order (ls::expandInputs).
// Float files (EXR, HDR, PFM, float TIFF) become RgbFloat frames (linear already, the response
// is the identity); integer files keep their codes: 8-bit -> Mono8/Rgb8, 16-bit -> Mono16/Rgb16.
// The bit depth of 16-bit codes is options.codeBits when set (the synth camera stores 12-bit
// codes in 16-bit PNGs), else the PNG's sBIT chunk, else 16; a frame with a code above
// 2^bits - 1 is an error for that frame.
// Pacing: with options.pace frame k is handed out at t0 + k / fps (steady clock, t0 = the first
// next()); a frame that loads late is not waited for. Without pace frames come as fast as they
// load (offline runs: sample --source sets pace = false).
// Frames are not checked against each other's size: a wrong-size frame is delivered as it is
// and the pipeline (which knows the lens) rejects it and counts it.
// Exposure: a frames.csv beside the images (what `synth --out` writes) gives each frame's
// exposure_us and gain_db: a header line naming the columns (frame, and any of exposure_us,
// gain_db; other columns are ignored), then one line per frame. A file's frame number is the
// last run of digits in its name (frame_00042.png -> 42). Files without a row, or without a
// frames.csv, have exposure 0 (unknown: the pipeline does not rescale them).
#include <algorithm>
#include <cmath>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ls/io/image_io.h"
#include "ls/io/sequence.h"
#include "ls/io/text_util.h"
#include "image_frame.h"
#include "sources.h"

namespace ls::capture {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool isFloatFile(const fs::path& path) {
  const std::string ext = lower(path.extension().string());
  return ext == ".exr" || ext == ".hdr" || ext == ".pfm" || ext == ".pic";
}

std::uint64_t nowNs() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
          .count());
}

using text::firstLine;
using text::num;

/// One frame's row of frames.csv.
struct FrameMeta {
  double exposure_us = 0.0;
  double gain_db = 0.0;
};
using FrameTable = std::map<std::uint64_t, FrameMeta>;

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    cells.push_back(cell);
  }
  return cells;
}

bool parseNumber(const std::string& text, double& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && std::isfinite(out);
}

/// frames.csv (see the header comment); errors name the file and line.
Result<FrameTable> readFramesCsv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return Error{path.string() + ": cannot read"};
  std::string line;
  if (!std::getline(in, line)) return Error{path.string() + ": empty (need a header line)"};
  const std::vector<std::string> head = splitCsv(line);
  int frameCol = -1, exposureCol = -1, gainCol = -1;
  for (std::size_t c = 0; c < head.size(); ++c) {
    if (head[c] == "frame") frameCol = static_cast<int>(c);
    if (head[c] == "exposure_us") exposureCol = static_cast<int>(c);
    if (head[c] == "gain_db") gainCol = static_cast<int>(c);
  }
  if (frameCol < 0) return Error{path.string() + ": header has no 'frame' column"};
  FrameTable table;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> cells = splitCsv(line);
    const auto where = path.string() + ":" + std::to_string(number) + ": ";
    auto cell = [&](int col, double& v, double lo) -> Status {
      if (col < 0) return {};
      if (static_cast<std::size_t>(col) >= cells.size() || !parseNumber(cells[static_cast<std::size_t>(col)], v) ||
          v < lo) {
        return Error{where + "column '" + head[static_cast<std::size_t>(col)] + "' is not a number" +
                     (lo == 0.0 ? " >= 0" : "")};
      }
      return {};
    };
    double frame = 0.0;
    FrameMeta meta;
    if (Status st = cell(frameCol, frame, 0.0); !st) return Error{st.error()};
    if (frame != std::floor(frame)) return Error{where + "frame " + cells[static_cast<std::size_t>(frameCol)] + " is not a whole number"};
    if (Status st = cell(exposureCol, meta.exposure_us, 0.0); !st) return Error{st.error()};
    if (Status st = cell(gainCol, meta.gain_db, -1e300); !st) return Error{st.error()};
    table[static_cast<std::uint64_t>(frame)] = meta;
  }
  return table;
}

/// The frame number in a file name: its last run of digits; nullopt without digits.
std::optional<std::uint64_t> frameNumber(const fs::path& path) {
  const std::string stem = path.stem().string();
  const auto last = stem.find_last_of("0123456789");
  if (last == std::string::npos) return std::nullopt;
  auto first = last;
  while (first > 0 && std::isdigit(static_cast<unsigned char>(stem[first - 1])) != 0) --first;
  if (last - first >= 18) return std::nullopt;
  return std::stoull(stem.substr(first, last - first + 1));
}

/// Significant bits a PNG declares in its sBIT chunk (the largest over its colour channels), 0
/// when it has none or is not a PNG. Chunks: 4-byte big-endian length, 4-byte type, data, CRC.
int pngSignificantBits(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char sig[8];
  if (!in.read(reinterpret_cast<char*>(sig), 8) || sig[0] != 0x89 || sig[1] != 'P' || sig[2] != 'N' ||
      sig[3] != 'G') {
    return 0;
  }
  for (int chunk = 0; chunk < 64; ++chunk) {
    unsigned char head[8];
    if (!in.read(reinterpret_cast<char*>(head), 8)) return 0;
    const std::uint32_t length = (std::uint32_t{head[0]} << 24) | (std::uint32_t{head[1]} << 16) |
                                 (std::uint32_t{head[2]} << 8) | std::uint32_t{head[3]};
    const std::string type(reinterpret_cast<const char*>(head + 4), 4);
    if (type == "IDAT" || type == "IEND" || length > (1u << 24)) return 0;
    if (type == "sBIT" && length >= 1 && length <= 4) {
      unsigned char bits[4] = {0, 0, 0, 0};
      if (!in.read(reinterpret_cast<char*>(bits), length)) return 0;
      // Grey+alpha (2 bytes) and RGBA (4) carry alpha's bits last: leave them out.
      const std::uint32_t colour = length == 2 ? 1 : (length == 4 ? 3 : length);
      int most = 0;
      for (std::uint32_t k = 0; k < colour; ++k) most = std::max(most, static_cast<int>(bits[k]));
      return most;
    }
    in.seekg(static_cast<std::streamoff>(length) + 4, std::ios::cur);
  }
  return 0;
}

class FilesSource final : public FrameSource {
 public:
  FilesSource(std::string glob, std::vector<fs::path> files, std::vector<FrameMeta> meta,
              std::size_t withExposure, const SourceOptions& options)
      : glob_(std::move(glob)), files_(std::move(files)), meta_(std::move(meta)),
        withExposure_(withExposure), options_(options) {}

  Result<std::optional<RawFrame>> next() override {
    if (index_ >= files_.size()) {
      if (!options_.loop) return std::optional<RawFrame>{};
      index_ = 0;
    }
    waitForFrameTime();
    const FrameMeta meta = meta_[index_];
    const fs::path& path = files_[index_++];
    const std::uint64_t sequence = sequence_++;
    auto frame = isFloatFile(path) ? readFloatImageFrame(path) : readImageFrame(path);
    if (!frame) {
      ++stats_.failures;
      return Error{"files: frame " + std::to_string(sequence) + ": " + frame.error()};
    }
    frame->sequence = sequence;
    if (auto st = applyCodeBits(path, frame.value()); !st) {
      ++stats_.failures;
      return Error{"files: frame " + std::to_string(sequence) + ": " + st.error()};
    }
    frame->capture_time_ns = nowNs();
    frame->exposure_us = meta.exposure_us;
    frame->gain_db = meta.gain_db;
    ++stats_.completed;
    ++stats_.delivered;
    return std::optional<RawFrame>{std::move(frame).value()};
  }

  std::string describe() const override {
    return "files:" + glob_ + " (" + std::to_string(files_.size()) + " files" +
           (options_.loop ? ", looped" : "") +
           (options_.pace ? ", paced at " + num(options_.fps) + " Hz" : ", unpaced") +
           (withExposure_ > 0 ? ", exposure of " + std::to_string(withExposure_) + " from frames.csv"
                              : "") +
           ")";
  }
  SourceStats stats() const override { return stats_; }
  double fps() const override { return options_.fps; }

 private:
  // 16-bit codes: their significant bits, and a check that no code lies above that range.
  Status applyCodeBits(const fs::path& path, RawFrame& frame) const {
    if (frame.format != PixelFormat::Mono16 && frame.format != PixelFormat::Rgb16) return {};
    int bits = options_.codeBits;
    if (bits == 0) bits = pngSignificantBits(path);
    if (bits <= 0 || bits >= 16) return {};
    frame.bitDepth = bits;
    const std::uint32_t top = (1u << bits) - 1u;
    std::uint32_t most = 0;
    for (std::size_t k = 0; k + 1 < frame.data.size(); k += 2) {
      std::uint16_t v = 0;
      std::memcpy(&v, frame.data.data() + k, 2);
      most = std::max<std::uint32_t>(most, v);
    }
    if (most > top) {
      return Error{path.string() + ": code " + std::to_string(most) + " exceeds the " +
                   std::to_string(bits) + "-bit range (0.." + std::to_string(top) + ")"};
    }
    return {};
  }

  // Frame k is due at t0 + k / fps; the first call sets t0. A late frame is not waited for.
  void waitForFrameTime() {
    if (!options_.pace || !(options_.fps > 0.0)) return;
    const auto now = Clock::now();
    if (sequence_ == 0) start_ = now;
    const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(
                                      static_cast<double>(sequence_) / options_.fps));
    if (due > now) std::this_thread::sleep_until(due);
  }

  std::string glob_;
  std::vector<fs::path> files_;
  std::vector<FrameMeta> meta_;  // per file: its frames.csv row (exposure 0: none)
  std::size_t withExposure_ = 0;
  SourceOptions options_;
  std::size_t index_ = 0;
  std::uint64_t sequence_ = 0;
  Clock::time_point start_{};
  SourceStats stats_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> makeFilesSource(const std::string& glob,
                                                     const SourceOptions& options) {
  if (options.codeBits < 0 || options.codeBits > 16) {
    return Error{"files:" + glob + ": code bits " + std::to_string(options.codeBits) +
                 " not in 1..16"};
  }
  if (options.pace && !(options.fps > 0.0 && options.fps < 1e6)) {
    return Error{"files:" + glob + ": frame rate " + num(options.fps) +
                 " Hz is not positive"};
  }
  auto files = expandInputs({glob});
  if (!files) return Error{"files:" + glob + ": " + files.error()};
  // Each folder's frames.csv, read once; a malformed one is an error now, not per frame.
  std::map<fs::path, FrameTable> tables;
  std::vector<FrameMeta> meta(files->size());
  std::size_t withExposure = 0;
  for (std::size_t k = 0; k < files->size(); ++k) {
    const fs::path dir = files.value()[k].parent_path();
    auto it = tables.find(dir);
    if (it == tables.end()) {
      FrameTable table;
      const fs::path csv = dir / "frames.csv";
      std::error_code ec;
      if (fs::is_regular_file(csv, ec)) {
        Result<FrameTable> read = readFramesCsv(csv);
        if (!read) return Error{"files:" + glob + ": " + read.error()};
        table = std::move(read).value();
      }
      it = tables.emplace(dir, std::move(table)).first;
    }
    const std::optional<std::uint64_t> number = frameNumber(files.value()[k]);
    if (!number) continue;
    const auto row = it->second.find(*number);
    if (row == it->second.end()) continue;
    meta[k] = row->second;
    withExposure += meta[k].exposure_us > 0.0;
  }
  return std::unique_ptr<FrameSource>(std::make_unique<FilesSource>(
      glob, std::move(files).value(), std::move(meta), withExposure, options));
}

}  // namespace ls::capture
