// files: and video: sources on sequences written here: order, formats, codes kept bit for bit,
// a corrupt frame in the middle, --loop, pacing, a wrong-size frame, an MJPG video; and the
// registry's answers for every kind.
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "../../server/capture/src/sources.h"
#include "ls/io/image_io.h"

namespace ls::capture {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

class FilesSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ls_files_source_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  /// A 16-bit grey PNG whose code at (x, y) is base + 3x + 5y.
  void writeMono16(const std::string& name, int base, int w = 8, int h = 6) const {
    cv::Mat m(h, w, CV_16UC1);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) m.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(base + 3 * x + 5 * y);
    }
    ASSERT_TRUE(cv::imwrite(path(name), m));
  }
  /// A 16-bit RGB PNG of one colour (r, g, b); OpenCV stores BGR.
  void writeRgb16(const std::string& name, std::uint16_t r, std::uint16_t g, std::uint16_t b) const {
    cv::Mat m(6, 8, CV_16UC3, cv::Scalar(b, g, r));
    ASSERT_TRUE(cv::imwrite(path(name), m));
  }
  /// An EXR of one HDR colour.
  void writeExr(const std::string& name, float r, float g, float b) const {
    Image img;
    img.width = 8;
    img.height = 6;
    img.rgb.resize(3 * 8 * 6);
    for (std::size_t k = 0; k < img.rgb.size(); k += 3) {
      img.rgb[k] = r;
      img.rgb[k + 1] = g;
      img.rgb[k + 2] = b;
    }
    ASSERT_TRUE(writeImage(dir_ / name, img));
  }

  static SourceOptions offline() {
    SourceOptions o;
    o.pace = false;
    return o;
  }

  fs::path dir_;
};

std::uint16_t code16(const RawFrame& f, std::size_t index) {
  std::uint16_t v = 0;
  std::memcpy(&v, f.data.data() + 2 * index, 2);
  return v;
}
float float32(const RawFrame& f, std::size_t index) {
  float v = 0;
  std::memcpy(&v, f.data.data() + 4 * index, 4);
  return v;
}

TEST_F(FilesSourceTest, FramesComeInNameOrderWithTheirFormatsAndExactValues) {
  // Written out of order: the source sorts by name.
  writeRgb16("f_002.png", 1000, 20000, 65535);
  writeMono16("f_000.png", 4000);
  writeExr("f_001.exr", 1e-6f, 3.5f, 1e6f);
  writeMono16("f_003.png", 17);
  auto source = makeFilesSource(dir_.string(), offline());
  ASSERT_TRUE(source) << source.error();
  EXPECT_NE(source.value()->describe().find("4 files"), std::string::npos)
      << source.value()->describe();

  std::vector<RawFrame> frames;
  for (;;) {
    auto r = source.value()->next();
    ASSERT_TRUE(r) << r.error();
    if (!r.value()) break;
    ASSERT_TRUE(r.value()->validate()) << r.value()->validate().error();
    frames.push_back(std::move(*r.value()));
  }
  ASSERT_EQ(frames.size(), 4u);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].sequence, k);
    EXPECT_EQ(frames[k].width, 8);
    EXPECT_EQ(frames[k].height, 6);
  }
  // Mono16 codes kept bit for bit: base + 3x + 5y.
  EXPECT_EQ(frames[0].format, PixelFormat::Mono16);
  EXPECT_EQ(frames[0].bitDepth, 16);
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 8; ++x) {
      ASSERT_EQ(code16(frames[0], static_cast<std::size_t>(y * 8 + x)), 4000 + 3 * x + 5 * y);
    }
  }
  // EXR values kept over twelve decades, RGB order.
  EXPECT_EQ(frames[1].format, PixelFormat::RgbFloat);
  EXPECT_FLOAT_EQ(float32(frames[1], 0), 1e-6f);
  EXPECT_FLOAT_EQ(float32(frames[1], 1), 3.5f);
  EXPECT_FLOAT_EQ(float32(frames[1], 2), 1e6f);
  // RGB16 in RGB order, not OpenCV's BGR.
  EXPECT_EQ(frames[2].format, PixelFormat::Rgb16);
  EXPECT_EQ(code16(frames[2], 0), 1000);
  EXPECT_EQ(code16(frames[2], 1), 20000);
  EXPECT_EQ(code16(frames[2], 2), 65535);
  EXPECT_EQ(code16(frames[3], 0), 17);
  // Monotonic capture times.
  for (std::size_t k = 1; k < frames.size(); ++k) {
    EXPECT_GE(frames[k].capture_time_ns, frames[k - 1].capture_time_ns);
  }
  const SourceStats s = source.value()->stats();
  EXPECT_EQ(s.delivered, 4u);
  EXPECT_EQ(s.failures, 0u);
  // After the end it stays ended.
  auto again = source.value()->next();
  ASSERT_TRUE(again);
  EXPECT_FALSE(again.value().has_value());
}

TEST_F(FilesSourceTest, ACorruptFileIsAnErrorForThatFrameAndTheStreamGoesOn) {
  writeMono16("c_000.png", 100);
  {
    std::ofstream bad(path("c_001.png"), std::ios::binary);
    bad << "\x89PNG\r\n\x1a\n this is not a PNG body";
  }
  writeMono16("c_002.png", 300);
  auto source = makeFilesSource(dir_.string(), offline());
  ASSERT_TRUE(source) << source.error();
  auto f0 = source.value()->next();
  ASSERT_TRUE(f0 && f0.value());
  EXPECT_EQ(code16(*f0.value(), 0), 100);
  auto f1 = source.value()->next();
  ASSERT_FALSE(f1);
  EXPECT_NE(f1.error().find("c_001.png"), std::string::npos) << f1.error();
  EXPECT_NE(f1.error().find("frame 1"), std::string::npos) << f1.error();
  EXPECT_FALSE(source.value()->fatal());
  auto f2 = source.value()->next();
  ASSERT_TRUE(f2) << f2.error();
  ASSERT_TRUE(f2.value());
  EXPECT_EQ(code16(*f2.value(), 0), 300);
  EXPECT_EQ(f2.value()->sequence, 2u);
  const SourceStats s = source.value()->stats();
  EXPECT_EQ(s.delivered, 2u);
  EXPECT_EQ(s.failures, 1u);
}

TEST_F(FilesSourceTest, LoopRepeatsTheSequence) {
  writeMono16("l_0.png", 10);
  writeMono16("l_1.png", 20);
  SourceOptions o = offline();
  o.loop = true;
  auto source = makeFilesSource(path("l_*.png"), o);
  ASSERT_TRUE(source) << source.error();
  for (std::uint64_t k = 0; k < 7; ++k) {
    auto r = source.value()->next();
    ASSERT_TRUE(r && r.value()) << "frame " << k;
    EXPECT_EQ(r.value()->sequence, k);
    EXPECT_EQ(code16(*r.value(), 0), k % 2 == 0 ? 10 : 20);
  }
}

TEST_F(FilesSourceTest, PacingHoldsFramesToTheFrameRate) {
  for (int k = 0; k < 5; ++k) writeMono16("p_" + std::to_string(k) + ".png", k);
  SourceOptions o;
  o.fps = 50.0;
  o.pace = true;
  auto source = makeFilesSource(dir_.string(), o);
  ASSERT_TRUE(source) << source.error();
  EXPECT_DOUBLE_EQ(source.value()->fps(), 50.0);
  const auto t0 = Clock::now();
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(source.value()->next());
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  // Frames 0..4 are due at 0, 20, ..., 80 ms.
  EXPECT_GE(elapsed, 0.079);
  EXPECT_LT(elapsed, 2.0);

  o.fps = 0.0;
  auto bad = makeFilesSource(dir_.string(), o);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("frame rate"), std::string::npos) << bad.error();
}

TEST_F(FilesSourceTest, AWrongSizeFrameIsDeliveredAsItIsForThePipelineToReject) {
  writeMono16("w_0.png", 1);
  writeMono16("w_1.png", 2, 5, 3);
  writeMono16("w_2.png", 3);
  auto source = makeFilesSource(dir_.string(), offline());
  ASSERT_TRUE(source) << source.error();
  std::vector<std::pair<int, int>> sizes;
  for (int k = 0; k < 3; ++k) {
    auto r = source.value()->next();
    ASSERT_TRUE(r && r.value());
    EXPECT_TRUE(r.value()->validate());
    sizes.emplace_back(r.value()->width, r.value()->height);
  }
  EXPECT_EQ(sizes[0], std::make_pair(8, 6));
  EXPECT_EQ(sizes[1], std::make_pair(5, 3));
  EXPECT_EQ(sizes[2], std::make_pair(8, 6));
}

/// PNG chunk CRC (ISO 3309 CRC-32 over type and data).
std::uint32_t crc32(const std::string& bytes) {
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xedb88320u ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xffffffffu;
}

/// Inserts an sBIT chunk declaring `bits` after the IHDR chunk of a grey PNG.
void addSbit(const std::string& file, int bits) {
  std::string png(static_cast<std::size_t>(fs::file_size(file)), '\0');
  std::ifstream(file, std::ios::binary).read(png.data(), static_cast<std::streamsize>(png.size()));
  const std::size_t afterIhdr = 8 + 4 + 4 + 13 + 4;
  const std::string body = std::string("sBIT") + static_cast<char>(bits);
  const std::uint32_t crc = crc32(body);
  std::string chunk{'\0', '\0', '\0', '\1'};
  chunk += body;
  for (int s = 24; s >= 0; s -= 8) chunk += static_cast<char>((crc >> s) & 0xffu);
  png.insert(afterIhdr, chunk);
  std::ofstream(file, std::ios::binary | std::ios::trunc) << png;
}

TEST_F(FilesSourceTest, TheBitsOfSixteenBitCodesComeFromTheOptionOrTheFile) {
  writeMono16("b_0.png", 4000);   // codes up to 4000 + 3*7 + 5*5 = 4046: fits 12 bits
  writeMono16("b_1.png", 5000);   // beyond 12 bits
  writeMono16("b_2.png", 100);
  SourceOptions o = offline();
  o.codeBits = 12;
  auto source = makeFilesSource(dir_.string(), o);
  ASSERT_TRUE(source) << source.error();
  auto f0 = source.value()->next();
  ASSERT_TRUE(f0 && f0.value());
  EXPECT_EQ(f0.value()->bitDepth, 12);
  EXPECT_TRUE(f0.value()->validate());
  auto f1 = source.value()->next();
  ASSERT_FALSE(f1);
  EXPECT_NE(f1.error().find("12-bit range"), std::string::npos) << f1.error();
  auto f2 = source.value()->next();
  ASSERT_TRUE(f2 && f2.value());
  EXPECT_EQ(f2.value()->bitDepth, 12);

  // No option: a PNG's sBIT chunk says 10; one without says 16.
  addSbit(path("b_2.png"), 10);
  auto sbit = makeFilesSource(path("b_2.png"), offline());
  ASSERT_TRUE(sbit);
  auto g = sbit.value()->next();
  ASSERT_TRUE(g && g.value()) << (g ? "" : g.error());
  EXPECT_EQ(g.value()->bitDepth, 10);
  EXPECT_EQ(code16(*g.value(), 0), 100) << "the PNG still decodes";
  auto plain = makeFilesSource(path("b_0.png"), offline());
  ASSERT_TRUE(plain);
  auto h = plain.value()->next();
  ASSERT_TRUE(h && h.value());
  EXPECT_EQ(h.value()->bitDepth, 16);

  o.codeBits = 17;
  EXPECT_FALSE(makeFilesSource(dir_.string(), o));
}

TEST_F(FilesSourceTest, NothingToReadIsAnError) {
  auto none = makeFilesSource(path("*.exr"), offline());
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().find("files:"), std::string::npos) << none.error();
  auto missing = makeFilesSource(path("nope.png"), offline());
  ASSERT_FALSE(missing);
}

TEST_F(FilesSourceTest, VideoFramesAreRgb8CodesInOrderAndTheFileEnds) {
  const std::string avi = path("clip.avi");
  {
    cv::VideoWriter writer(avi, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(64, 48));
    ASSERT_TRUE(writer.isOpened()) << "OpenCV cannot write MJPG .avi";
    for (int k = 0; k < 5; ++k) {
      // Frame k: red 200, green 40k + 10, blue 30 (BGR in OpenCV).
      writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(30, 40 * k + 10, 200)));
    }
  }
  auto source = makeVideoSource(avi, offline());
  ASSERT_TRUE(source) << source.error();
  EXPECT_NEAR(source.value()->fps(), 10.0, 1e-6);
  int n = 0;
  for (;;) {
    auto r = source.value()->next();
    ASSERT_TRUE(r) << r.error();
    if (!r.value()) break;
    const RawFrame& f = *r.value();
    ASSERT_TRUE(f.validate());
    EXPECT_EQ(f.format, PixelFormat::Rgb8);
    EXPECT_EQ(f.width, 64);
    EXPECT_EQ(f.height, 48);
    const std::size_t mid = 3 * (24 * 64 + 32);
    EXPECT_NEAR(f.data[mid], 200, 8) << "red first";
    EXPECT_NEAR(f.data[mid + 1], 40 * n + 10, 8);
    EXPECT_NEAR(f.data[mid + 2], 30, 8);
    ++n;
  }
  EXPECT_EQ(n, 5);

  SourceOptions o = offline();
  o.loop = true;
  auto looped = makeVideoSource(avi, o);
  ASSERT_TRUE(looped);
  for (int k = 0; k < 12; ++k) {
    auto r = looped.value()->next();
    ASSERT_TRUE(r && r.value()) << "looped frame " << k;
    EXPECT_NEAR(r.value()->data[3 * (24 * 64 + 32) + 1], 40 * (k % 5) + 10, 8) << k;
  }

  auto missing = makeVideoSource(path("none.avi"), offline());
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("none.avi"), std::string::npos);
  auto noDevice = makeVideoSource("/dev/video-none", offline());
  ASSERT_FALSE(noDevice);
  EXPECT_NE(noDevice.error().find("/dev/video-none"), std::string::npos) << noDevice.error();
}

TEST_F(FilesSourceTest, RegistrySplitsKindAndArgumentAndNamesEveryFailure) {
  writeMono16("r_0.png", 5);
  auto files = openSource("files:" + dir_.string(), offline());
  ASSERT_TRUE(files) << files.error();
  EXPECT_EQ(files.value()->describe().rfind("files:", 0), 0u);

  auto unknown = openSource("webcam:0", offline());
  ASSERT_FALSE(unknown);
  for (const char* kind : {"files", "video", "aravis", "libcamera", "synth", "webcam"}) {
    EXPECT_NE(unknown.error().find(kind), std::string::npos) << unknown.error();
  }
  auto noColon = openSource("park.exr", offline());
  ASSERT_FALSE(noColon);
  EXPECT_NE(noColon.error().find("KIND:ARG"), std::string::npos) << noColon.error();
  EXPECT_FALSE(openSource("files:", offline()));
  EXPECT_FALSE(openSource("video:", offline()));
  EXPECT_FALSE(openSource("synth:", offline()));

  auto aravis = openSource("aravis:NoSuchCamera-7", offline());
  ASSERT_FALSE(aravis);
#if defined(LS_HAVE_ARAVIS)
  EXPECT_NE(aravis.error().find("NoSuchCamera-7"), std::string::npos) << aravis.error();
#else
  EXPECT_NE(aravis.error().find("no Aravis support"), std::string::npos) << aravis.error();
#endif
  auto libcamera = openSource("libcamera:", offline());
#if defined(LS_HAVE_LIBCAMERA)
  if (!libcamera) {
    EXPECT_NE(libcamera.error().find("libcamera"), std::string::npos);
  }
#else
  ASSERT_FALSE(libcamera);
  EXPECT_NE(libcamera.error().find("no libcamera support"), std::string::npos);
#endif
}

}  // namespace
}  // namespace ls::capture
