// Bytes on the wire per layer, measured on the messages StreamWriter really writes.
#include "ls/bench/wire.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>

#include <spdlog/spdlog.h>

#include "ls/bench/error.h"
#include "ls/capture/synth_camera.h"
#include "ls/core/animation.h"
#include "ls/core/frame_processor.h"
#include "ls/io/image_io.h"
#include "ls/wire/frame.h"
#include "ls/wire/sink.h"
#include "ls/wire/stream_writer.h"
#include "ls/wire/topic.h"

namespace ls::bench {
namespace {

namespace fs = std::filesystem;

constexpr double kWriterFps = kPaperFps;  // the capture rate the frames are written at

}  // namespace

std::vector<WireRow> runWireBench(const WireBenchOptions& o) {
  if (o.lights == 0) throw BenchError("wire bench: --lights must be at least 1");
  if (o.frames == 0) throw BenchError("wire bench: frames must be at least 1");
  const PolarSize polar = o.polar;
  std::vector<std::string> maps = o.maps;
  if (maps.empty()) maps.push_back((fs::path(LS_DATA_DIR) / "hdri" / "park.exr").string());
  const std::vector<std::size_t> bounds = wire::layerBoundaries(o.lights);

  std::vector<WireRow> rows;
  for (const std::string& path : maps) {
    Result<LoadedMap> loaded = loadEnvironmentMap(path, polar.width, polar.height);
    if (!loaded) throw BenchError(loaded.error());
    const std::string name = fs::path(path).stem().string();
    spdlog::info("wire bench: {} ({} frames of {} lights)", name, o.frames, o.lights);

    AnimationOptions ao;
    ao.kind = AnimationKind::Rotate;
    ao.fps = kWriterFps;
    const Animator animator(loaded->map, ao);
    ProcessingOptions choice;  // the defaults (fir at the paper's rate, cells), N lights
    choice.lights = o.lights;
    choice.fps = kWriterFps;
    FrameProcessor processor(frameProcessorOptions(choice));

    wire::MemorySink sink;
    wire::StreamWriterOptions wo;
    wo.info.streamId = "bench";
    wo.info.polarWidth = polar.width;
    wo.info.polarHeight = polar.height;
    wo.info.fps = static_cast<float>(kWriterFps);
    std::uint64_t clockNs = 0;
    wo.clock = [&clockNs] { return clockNs; };
    const double infoPerSecond = wo.infoIntervalNs > 0 ? 1e9 / static_cast<double>(wo.infoIntervalNs) : 0.0;
    wire::StreamWriter writer(sink, wo);
    for (std::size_t t = 0; t < o.frames; ++t) {
      clockNs = static_cast<std::uint64_t>(std::llround(static_cast<double>(t) * 1e9 / kWriterFps));
      const FrameLights& frame = processor.process(animator.frame(t), clockNs);
      if (Status s = writer.writeFrame(frame); !s) throw BenchError("wire bench: " + s.error());
    }

    // Bytes per topic kind (topic + payload, as the writer counts them).
    std::map<int, double> layerBytes;
    double heartbeatBytes = 0, infoBytes = 0;
    std::size_t heartbeats = 0, infos = 0;
    for (const wire::MemorySink::Message& m : sink.messages) {
      const double bytes = static_cast<double>(m.topic.size() + m.payload.size());
      const wire::TopicParts parts = wire::parseTopic(m.topic);
      switch (parts.kind) {
        case wire::TopicKind::kLayer: layerBytes[*parts.layer] += bytes; break;
        case wire::TopicKind::kHeartbeat: heartbeatBytes += bytes; ++heartbeats; break;
        case wire::TopicKind::kInfo: infoBytes += bytes; ++infos; break;
        default: break;
      }
    }
    const double frames = static_cast<double>(o.frames);
    const double hbPerFrame = heartbeats ? heartbeatBytes / frames : 0.0;
    const double infoPerMessage = infos ? infoBytes / static_cast<double>(infos) : 0.0;

    // The map itself and the camera frame it came from.
    const double cells = static_cast<double>(polar.width) * polar.height;
    const capture::SynthCameraOptions camera;
    const double cameraBytes = static_cast<double>(camera.lens.width) * camera.lens.height *
                               (camera.color ? 3.0 : 1.0) * 2.0;  // 16-bit codes

    for (double hz : o.rates) {
      double cumulative = hbPerFrame;
      for (const auto& [k, bytes] : layerBytes) {
        WireRow r;
        r.map = name;
        r.item = "layer";
        r.index = k;
        r.lights = static_cast<std::size_t>(k) < bounds.size() ? bounds[static_cast<std::size_t>(k)] : 0;
        r.bytesPerFrame = bytes / frames;
        cumulative += r.bytesPerFrame;
        r.cumulativeBytesPerFrame = cumulative;
        r.hz = hz;
        r.bytesPerSecond = cumulative * hz + infoPerMessage * infoPerSecond;
        rows.push_back(r);
      }
      auto fixed = [&](const std::string& item, double perFrame, double perSecond) {
        WireRow r;
        r.map = name;
        r.item = item;
        r.bytesPerFrame = perFrame;
        r.cumulativeBytesPerFrame = perFrame;
        r.hz = hz;
        r.bytesPerSecond = perSecond;
        rows.push_back(r);
      };
      fixed("heartbeat", hbPerFrame, hbPerFrame * hz);
      fixed("info", infoPerMessage, infoPerMessage * infoPerSecond);
      fixed("map-float32", cells * 3 * 4, cells * 3 * 4 * hz);
      fixed("map-half", cells * 3 * 2, cells * 3 * 2 * hz);
      fixed("camera-raw", cameraBytes, cameraBytes * hz);
    }
  }
  return rows;
}

void writeWireCsv(const std::vector<WireRow>& rows, const fs::path& path) {
  std::ofstream csv(path);
  if (!csv) throw BenchError(path.string() + ": cannot open for writing");
  csv.precision(10);
  csv << "map,item,index,lights,bytes_per_frame,cumulative_bytes_per_frame,hz,bytes_per_second,"
         "bytes_per_light\n";
  for (const WireRow& r : rows) {
    const double perLight =
        r.lights > 0 ? r.cumulativeBytesPerFrame / static_cast<double>(r.lights) : 0.0;
    csv << r.map << ',' << r.item << ',' << r.index << ',' << r.lights << ',' << r.bytesPerFrame
        << ',' << r.cumulativeBytesPerFrame << ',' << r.hz << ',' << r.bytesPerSecond << ','
        << perLight << '\n';
  }
}

}  // namespace ls::bench
