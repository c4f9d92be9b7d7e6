#pragma once
// Factories of the source backends, one per file (files_source.cpp, video_source.cpp,
// aravis/aravis_source.cpp, libcamera/libcamera_source.cpp, synth_source.cpp). openSource()
// in source_registry.cpp splits "KIND:ARG" and calls one of these. Backends that were not
// built are reported by the registry, not here.
#include <memory>
#include <string>

#include "ls/capture/frame_source.h"

namespace ls::capture {

Result<std::unique_ptr<FrameSource>> makeFilesSource(const std::string& glob,
                                                     const SourceOptions& options);
Result<std::unique_ptr<FrameSource>> makeVideoSource(const std::string& pathOrDevice,
                                                     const SourceOptions& options);
Result<std::unique_ptr<FrameSource>> makeSynthSource(const std::string& map,
                                                     const SourceOptions& options);
#if defined(LS_HAVE_ARAVIS)
Result<std::unique_ptr<FrameSource>> makeAravisSource(const std::string& id,
                                                      const SourceOptions& options);
#endif
#if defined(LS_HAVE_LIBCAMERA)
Result<std::unique_ptr<FrameSource>> makeLibcameraSource(const std::string& id,
                                                         const SourceOptions& options);
#endif

}  // namespace ls::capture
