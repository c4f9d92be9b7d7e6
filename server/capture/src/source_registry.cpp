// openSource(): "KIND:ARG" -> the backend factory of that kind (sources.h). Kinds that were
// not built say so in one line; an unknown kind lists the valid ones.
#include <string>

#include "ls/capture/frame_source.h"
#include "sources.h"

namespace ls::capture {

namespace {

constexpr const char* kKinds = "files, video, aravis, libcamera, synth";

}  // namespace

Result<std::unique_ptr<FrameSource>> openSource(const std::string& spec,
                                                const SourceOptions& options) {
  // Split at the first ':' only: the argument may hold more (a URL, a Windows-style path).
  const std::size_t colon = spec.find(':');
  if (colon == std::string::npos) {
    return Error{"source '" + spec + "': expected KIND:ARG with KIND one of " + kKinds};
  }
  const std::string kind = spec.substr(0, colon);
  const std::string arg = spec.substr(colon + 1);
  if (kind == "files") {
    if (arg.empty()) return Error{"files: give a folder or a pattern (files:DIR/*.exr)"};
    return makeFilesSource(arg, options);
  }
  if (kind == "video") {
    if (arg.empty()) return Error{"video: give a file or a device (video:/dev/video0)"};
    return makeVideoSource(arg, options);
  }
  if (kind == "synth") {
    if (arg.empty()) return Error{"synth: give an environment map (synth:sky.exr)"};
    return makeSynthSource(arg, options);
  }
  if (kind == "aravis") {
#if defined(LS_HAVE_ARAVIS)
    return makeAravisSource(arg, options);
#else
    return Error{"aravis: this build has no Aravis support (install libaravis-dev and rebuild)"};
#endif
  }
  if (kind == "libcamera") {
#if defined(LS_HAVE_LIBCAMERA)
    return makeLibcameraSource(arg, options);
#else
    return Error{"libcamera: this build has no libcamera support (install libcamera-dev and "
                 "rebuild)"};
#endif
  }
  return Error{"source '" + spec + "': unknown kind '" + kind + "'; valid kinds: " + kKinds};
}

}  // namespace ls::capture
