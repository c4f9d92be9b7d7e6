// "synth:MAP": the synthetic HDR fisheye camera (synth_camera.h) as a FrameSource.
#include <memory>
#include <string>

#include "ls/capture/synth_camera.h"
#include "sources.h"

namespace ls::capture {

Result<std::unique_ptr<FrameSource>> makeSynthSource(const std::string& map,
                                                     const SourceOptions& options) {
  if (map.empty()) return Error{"synth: give a map file, e.g. synth:data/hdri/park.exr"};
  Result<SynthCameraOptions> o = synthOptionsFrom(options);
  if (!o) return Error{"synth:" + map + ": " + o.error()};
  Result<SynthCamera> camera = SynthCamera::open(map, o.value());
  if (!camera) return Error{"synth:" + map + ": " + camera.error()};
  return std::unique_ptr<FrameSource>(
      std::make_unique<SynthSource>(std::move(camera.value()), map, options.hostClock));
}

}  // namespace ls::capture
