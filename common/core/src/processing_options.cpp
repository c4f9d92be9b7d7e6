#include "ls/core/processing_options.h"

namespace ls {

FrameProcessorOptions frameProcessorOptions(const ProcessingOptions& o) {
  FrameProcessorOptions po;
  po.sample = {o.lights, o.method, o.pattern};
  po.weighting = o.weighting;
  po.cells.direction = o.cellDirection;
  po.filter.fps = o.fps;
  po.filter.kind = filterKindFor(o.filter, o.fps);
  return po;
}

}  // namespace ls
