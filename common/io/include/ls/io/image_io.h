#pragma once
// Image files through OpenCV imgcodecs (.exr, .hdr, .pfm, .png, .tif, ...), and environment
// maps loaded straight into a PolarMap. OpenCV stays inside ls_io: callers see ls::Image.
#include <filesystem>

#include "ls/core/image.h"
#include "ls/core/polar_map.h"
#include "ls/core/result.h"

namespace ls {

/// Reads an image file as linear RGB float. Float files (EXR, HDR, PFM) keep their values;
/// 8- and 16-bit integer files are scaled to [0, 1] (no sRGB decoding); alpha is dropped.
/// Errors, one line each, start with the path: missing file, undecodable or corrupt data,
/// 1- or 2-channel images, zero-size images, unsupported sample types. Values are not
/// sanitised: call sanitize() (loadEnvironmentMap() does).
Result<Image> readImage(const std::filesystem::path& path);

/// Writes a float image. The extension picks the format: .exr (32-bit float, the default
/// for HDR data), .hdr or .pfm; anything else is refused, as it would clip the values.
Status writeImage(const std::filesystem::path& path, const Image& image);

/// Sanitises an environment image in place with the energy-conserving rule
/// (sanitizeConservingEnergy): an image of exactly polarWidth x polarHeight is weighted as a
/// PolarMap, any other as a full-sphere equirectangular map (row solid angle ~ the difference of
/// cos theta across the row).
SanitizeReport sanitizeEnvironmentImage(Image& image, int polarWidth, int polarHeight);

/// An environment map as the pipeline wants it.
struct LoadedMap {
  PolarMap map;               ///< upper-hemisphere radiance, sanitised
  SanitizeReport sanitized;   ///< what sanitize() replaced in the source image
  bool wasPolar = false;      ///< the file was already a polar map of the requested size
  int sourceWidth = 0;        ///< size of the image in the file, pixels
  int sourceHeight = 0;
};

/// Reads an environment map and turns it into a polarWidth x polarHeight PolarMap: the image
/// is sanitised (sanitizeEnvironmentImage: NaN, Inf -> 0, negative ringing -> 0 with its
/// energy taken from its positive neighbours); an image of exactly the polar size is taken as a
/// PolarMap (row 0 at the zenith), any other size as a full-sphere equirectangular map and
/// resampled with polarFromEquirect() (area-weighted, power-preserving). An 8-bit file (a PNG
/// or JPEG picture) is refused (kUnsupported, "PATH: 8-bit image, not radiance ..."): its
/// values are a tone-mapped picture, not radiance; float and 16-bit files are read.
Result<LoadedMap> loadEnvironmentMap(const std::filesystem::path& path,
                                     int polarWidth = kDefaultPolarWidth,
                                     int polarHeight = kDefaultPolarHeight);

}  // namespace ls
