// hdr_convert: the EXR <-> PFM bridge of the data tools (tools/data/repair_park.py), so that
// the repair itself is plain numpy on a lossless float file.
//
//   hdr_convert IN OUT         IN: any image ls_io reads (.exr, .hdr, .pfm, ...); OUT: .pfm
//                              (32-bit float RGB, little-endian, written here, bottom row first
//                              as the format says) or .exr (32-bit float, ZIP: lossless)
//   hdr_convert --half IN OUT  OUT .exr as half float, ZIP (lossless for half values)
//
// Not part of the product: a build-time helper for the bundled data (data/README.md).
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ls/io/image_io.h"

namespace {

bool endsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

bool writePfm(const std::string& path, const ls::Image& img) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return false;
  out << "PF\n" << img.width << " " << img.height << "\n-1.0\n";
  const std::size_t rowValues = 3 * static_cast<std::size_t>(img.width);
  for (int y = img.height - 1; y >= 0; --y) {
    out.write(reinterpret_cast<const char*>(img.pixel(0, y)),
              static_cast<std::streamsize>(rowValues * sizeof(float)));
  }
  return static_cast<bool>(out.flush());
}

bool writeHalfExr(const std::string& path, const ls::Image& img) {
  const cv::Mat rgb(img.height, img.width, CV_32FC3, const_cast<float*>(img.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  const std::vector<int> params = {cv::IMWRITE_EXR_TYPE, cv::IMWRITE_EXR_TYPE_HALF,
                                   cv::IMWRITE_EXR_COMPRESSION, cv::IMWRITE_EXR_COMPRESSION_ZIP};
  return cv::imwrite(path, bgr, params);
}

}  // namespace

int main(int argc, char** argv) {
  bool half = false;
  std::vector<std::string> args;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--half") == 0) {
      half = true;
    } else {
      args.emplace_back(argv[i]);
    }
  }
  if (args.size() != 2) {
    std::fprintf(stderr, "usage: hdr_convert [--half] IN OUT (OUT: .pfm or .exr)\n");
    return 2;
  }
  ls::Result<ls::Image> img = ls::readImage(args[0]);
  if (!img) {
    std::fprintf(stderr, "%s\n", img.error().c_str());
    return 1;
  }
  bool ok = false;
  if (endsWith(args[1], ".pfm")) {
    ok = writePfm(args[1], img.value());
  } else if (endsWith(args[1], ".exr")) {
    ok = half ? writeHalfExr(args[1], img.value())
              : static_cast<bool>(ls::writeImage(args[1], img.value()));
  } else {
    std::fprintf(stderr, "%s: OUT must be .pfm or .exr\n", args[1].c_str());
    return 2;
  }
  if (!ok) {
    std::fprintf(stderr, "%s: cannot write\n", args[1].c_str());
    return 1;
  }
  return 0;
}
