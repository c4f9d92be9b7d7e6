#pragma once
// Fisheye radiance -> PolarMap through a table built once per lens and polar size.
//
// The table (the paper's polar conversion): every sensor pixel whose centre lies inside the
// image circle gets its solid angle: the spherical quadrilateral of its four corner directions
// (these tile the sphere, so they sum to the circle's solid angle), or for a rim pixel with a
// corner beyond the circle the density |dw/dx x dw/dy| at its centre x 1 px^2 (the midpoint
// rule). A pixel whose corners all fall in one PolarMap cell is one entry (pixel, cell,
// weight = solid angle); a pixel spanning several cells (or the rim, or the horizon of a tilted
// camera) is split into s x s sub-pixel samples, each going to its own cell with an equal share
// of the pixel's solid angle, so a source a few pixels wide is integrated, never aliased.
// Samples of one pixel in one cell are merged. Each cell's value is the solid-angle-weighted
// mean sum(w L) / sum(w). Pixels whose centre is beyond the circle (dark, mixed) are not used.
//
// Storage: entries sorted by destination (cell, then Bayer phase, then pixel), so every cell is
// one run whose sums build up in registers, and the cell's luminance-weighted mean direction
// is summed in the same loop as its radiance. SoA: a uint32 source pixel and a float weight per
// entry (8 bytes), with mean directions also the entry's direction in its cell's tangent frame
// as 2 int16 (4 bytes; a step of 1/32767 of the cell's extent, 2.7e-7 rad at 1 degree); per cell and
// phase the run's start, per cell the inverse weight sum (and per Bayer phase).
//
// Cells: a cell is covered when its centre direction lies inside the image circle and on the
// sensor; every other cell is masked (cellMask 0, value 0, its samples dropped). A covered cell
// that received no sample (cells near the zenith are smaller than a pixel) takes the bilinear
// sample of the frame at its centre's projection (taps beyond the circle left out), so no
// covered cell is black. Directions below the horizon (a tilted camera) are dropped.
//
// Bayer mosaics: a pixel feeds only its own colour; each cell keeps one weight sum per mosaic
// phase, so R = sum(w L | R sites) / sum(w | R sites), and likewise G (both G sites) and B. A
// covered cell that received no sample of a colour takes the value of the nearest pixel(s) of
// that colour to its centre's projection (the nearest of each of the two G sites, averaged).
//
// Radiance that is NaN, infinite or negative counts as 0 (the core's sanitize rule), so the
// output never holds NaN. Unwarping is const and thread-safe (the sums live in registers; the
// response's code table is cached per thread).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ls/capture/frame_source.h"
#include "ls/capture/lens.h"
#include "ls/capture/response.h"
#include "ls/core/image.h"
#include "ls/core/polar_map.h"

namespace ls::capture {

struct UnwarpOptions {
  int polarWidth = 360;  ///< cells along phi, >= 1 (at most 2^20 cells in all)
  int polarHeight = 90;  ///< cells along theta, >= 1
  /// Pixels whose footprint spans several cells are split into s x s sub-pixel samples (>= 1).
  int subsamples = 4;
  /// Also carry each cell's luminance-weighted mean direction (PolarMap::meanDirection) from
  /// the pixels: a source smaller than a cell keeps its position for the cell lights. Summed in
  /// the radiance pass (4 more bytes of table per entry).
  bool meanDirections = true;
};

class Unwarper {
 public:
  Unwarper(const FisheyeLens& lens, const UnwarpOptions& options = {});

  /// A float RGB radiance image of the lens's sensor size -> PolarMap: every cell is the
  /// solid-angle-weighted mean radiance of the (sub-)pixels whose directions fall in it. An
  /// image of another size gives a black map.
  PolarMap unwarp(const Image& radiance) const;
  /// The fused fast path: sensor codes -> response LUT -> PolarMap in one pass (Mono, RGB and
  /// Bayer formats; a Bayer pixel feeds only its own colour). Error if the frame's size or
  /// format does not fit. RgbFloat frames are radiance already: the response is not applied.
  /// The frame's bitDepth must be the response's bits (unless the response is the identity);
  /// codes above the table (stray high bits) clamp to its top entry.
  Result<PolarMap> unwarp(const RawFrame& frame, const Response& response) const;
  /// The same into a caller's map (resized when needed), so a stream reuses its storage.
  Status unwarpInto(const RawFrame& frame, const Response& response, PolarMap& out) const;

  /// 1 for cells the image circle covers, 0 for masked cells (they come out black).
  const std::vector<std::uint8_t>& cellMask() const;
  std::size_t maskedCells() const;

  // --- What the table holds (tests, statistics) ------------------------------------------
  /// Sum of the sample weights (sr) of every cell (0 for masked cells).
  const std::vector<float>& cellWeights() const { return cellWeight_; }
  /// Solid angle (sr) of every pixel's samples that fell in covered cells, sensor-sized.
  std::vector<float> pixelSolidAngles() const;
  /// Sum of the solid angles of all samples inside the image circle (sr), before masking and
  /// the horizon cut: 2pi (1 - cos maxTheta) for a circle that lies on the sensor.
  double sampledSolidAngle() const { return sampledSolidAngle_; }
  /// Entries of the table (samples merged per pixel and cell), not counting the padding.
  std::size_t entryCount() const { return realEntries_; }
  std::size_t splitPixels() const { return splitPixels_; }
  /// Covered cells that received no sample and take the bilinear sample at their centre.
  std::size_t filledCells() const { return bilinear_.size(); }
  /// Ok, or why the lens cannot be used (then every cell is masked and frames are refused).
  const Status& lensStatus() const { return lensStatus_; }
  int sensorWidth() const { return sensorWidth_; }
  int sensorHeight() const { return sensorHeight_; }
  int polarWidth() const { return polarWidth_; }
  int polarHeight() const { return polarHeight_; }

 private:
  /// A covered cell without samples: value = sum of 4 bilinear taps of the frame.
  struct BilinearFill {
    std::uint32_t cell = 0;
    std::uint32_t pixel[4] = {0, 0, 0, 0};
    float weight[4] = {0.0f, 0.0f, 0.0f, 0.0f};
  };
  /// A covered cell where some Bayer phase got no sample: the nearest pixel of each phase.
  struct PhaseFill {
    std::uint32_t cell = 0;
    std::uint32_t pixel[4] = {0, 0, 0, 0};  ///< phase = (x & 1) + 2 (y & 1)
  };

  Status lensStatus_;
  int sensorWidth_ = 0;
  int sensorHeight_ = 0;
  int polarWidth_ = 0;
  int polarHeight_ = 0;
  // Entries in slot order (slot = 4 cell + phase, phase = (x & 1) + 2 (y & 1)), pixel order
  // within a slot, SoA; slot k's entries are [slotStart_[k], slotStart_[k + 1]).
  std::vector<std::uint32_t> src_;
  std::vector<float> weight_;
  // With meanDirections, per entry its (sub-)pixels' mean direction d in its cell's tangent
  // frame: (d . t1, d . t2) / dirScale_[cell] as int16 (d . c0 follows: d is a unit vector).
  std::vector<std::int16_t> qa_;
  std::vector<std::int16_t> qb_;
  std::vector<float> frame_;     ///< per cell t1, t2, c0 (9 floats)
  std::vector<float> dirScale_;  ///< per cell: radians per int16 step
  std::vector<std::uint32_t> slotStart_;  ///< runs padded to multiples of 4 (weight 0)
  std::size_t realEntries_ = 0;
  std::vector<float> geometricDir_;  ///< per cell: its geometric mean direction (x, y, z)
  bool meanDirections_ = true;
  std::vector<float> cellWeight_;  ///< sum of weights per cell
  std::vector<float> invWeight_;   ///< 1 / cellWeight_ (0 without samples or masked)
  std::vector<float> invPhase_;    ///< per cell 6: 1/sum w of phases 0..3, of {1,2}, of {0,3}
  std::vector<BilinearFill> bilinear_;
  std::vector<PhaseFill> phaseFill_;
  std::vector<std::uint8_t> cellMask_;
  std::size_t maskedCells_ = 0;
  std::size_t splitPixels_ = 0;
  double sampledSolidAngle_ = 0.0;

  /// Sizes (or clears) out.meanDirection; true when the pass is to fill it.
  bool withMeanDirections(PolarMap& out) const;
  template <class Load>
  void runMonoFor(const Load& load, bool bayer, PixelFormat format, PolarMap& out) const;
  template <class Load>
  void runRgbFor(const Load& load, PolarMap& out) const;
  template <bool kDirs, class Load>
  void runMono(const Load& load, bool bayer, PixelFormat format, PolarMap& out) const;
  template <bool kDirs, class Load>
  void runRgb(const Load& load, PolarMap& out) const;
};

}  // namespace ls::capture
