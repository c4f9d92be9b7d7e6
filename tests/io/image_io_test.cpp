// Reading, writing and loading images (common/io/src/image_io.cpp), on the bundled maps and on
// small files written here byte by byte.
#include "ls/io/image_io.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace ls {
namespace {

namespace fs = std::filesystem;

/// A fresh directory for one test's files, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("ls_io_" + std::string(info->name()) + "_" + std::to_string(std::random_device{}()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

void writeBytes(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// --- A minimal PNG encoder (stored deflate blocks) for files OpenCV must refuse -------------
std::uint32_t crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t k = 0; k < n; ++k) {
    c ^= p[k];
    for (int b = 0; b < 8; ++b) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}

void chunk(std::vector<std::uint8_t>& out, const char* type,
           const std::vector<std::uint8_t>& data) {
  put32(out, static_cast<std::uint32_t>(data.size()));
  std::vector<std::uint8_t> body(type, type + 4);
  body.insert(body.end(), data.begin(), data.end());
  out.insert(out.end(), body.begin(), body.end());
  put32(out, crc32(body.data(), body.size()));
}

/// A PNG of colour type 0 (grey, 1 channel), 4 (grey + alpha, 2), 2 (RGB, 3) or 6 (RGBA, 4),
/// 8 or 16 bits per sample, every sample = value (big-endian for 16 bits).
std::vector<std::uint8_t> makePng(int w, int h, int colorType, std::uint16_t value,
                                  int bitDepth = 8) {
  const int channels = colorType == 0 ? 1 : colorType == 4 ? 2 : colorType == 2 ? 3 : 4;
  std::vector<std::uint8_t> raw;  // filter byte 0, then the row
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);
    for (int x = 0; x < w * channels; ++x) {
      if (bitDepth == 16) raw.push_back(static_cast<std::uint8_t>(value >> 8));
      raw.push_back(static_cast<std::uint8_t>(value));
    }
  }
  // zlib stream: header, stored blocks of up to 65535 bytes, Adler-32.
  std::vector<std::uint8_t> z = {0x78, 0x01};
  std::size_t pos = 0;
  do {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - pos);
    z.push_back(pos + n == raw.size() ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(n));
    z.push_back(static_cast<std::uint8_t>(n >> 8));
    z.push_back(static_cast<std::uint8_t>(~n));
    z.push_back(static_cast<std::uint8_t>(~n >> 8));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos),
             raw.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
  } while (pos < raw.size());
  std::uint32_t a = 1, b = 0;
  for (std::uint8_t c : raw) {
    a = (a + c) % 65521u;
    b = (b + a) % 65521u;
  }
  put32(z, (b << 16) | a);

  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<std::uint8_t> ihdr;
  put32(ihdr, static_cast<std::uint32_t>(w));
  put32(ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(),
              {static_cast<std::uint8_t>(bitDepth), static_cast<std::uint8_t>(colorType), 0, 0, 0});
  chunk(png, "IHDR", ihdr);
  chunk(png, "IDAT", z);
  chunk(png, "IEND", {});
  return png;
}

bool startsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

std::vector<fs::path> bundledMaps() {
  std::vector<fs::path> maps;
  for (const auto& e : fs::directory_iterator(fs::path(LS_DATA_DIR) / "hdri")) {
    if (e.path().extension() == ".exr") maps.push_back(e.path());
  }
  std::sort(maps.begin(), maps.end());
  return maps;
}

TEST(ImageIo, BundledMapsLoadSanitisedAndFinite) {
  const std::vector<fs::path> maps = bundledMaps();
  ASSERT_GE(maps.size(), 6u);
  for (const fs::path& p : maps) {
    const Result<LoadedMap> m = loadEnvironmentMap(p);
    ASSERT_TRUE(m.ok()) << m.error();
    EXPECT_EQ(m->sourceWidth, 512) << p;
    EXPECT_EQ(m->sourceHeight, 256) << p;
    EXPECT_FALSE(m->wasPolar);
    // The bundled maps were stored with a lossy codec: ringing leaves negative values.
    EXPECT_GT(m->sanitized.negative, 0u) << p;
    EXPECT_EQ(m->map.width, kDefaultPolarWidth);
    EXPECT_EQ(m->map.height, kDefaultPolarHeight);
    ASSERT_EQ(m->map.rgb.size(), 3 * m->map.cellCount());
    for (float v : m->map.rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << p;
    // The polar map carries the sanitised image's upper-hemisphere power.
    Result<Image> img = readImage(p);
    ASSERT_TRUE(img.ok());
    const SanitizeReport again = sanitizeEnvironmentImage(img.value(), kDefaultPolarWidth,
                                                          kDefaultPolarHeight);
    EXPECT_EQ(again.total(), m->sanitized.total());
    const glm::dvec3 direct = totalPower(polarFromEquirect(img.value()));
    const glm::dvec3 loaded = totalPower(m->map);
    EXPECT_GT(luminance(loaded.x, loaded.y, loaded.z), 0.0) << p;
    for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(loaded[c], direct[c]) << p;
  }
}

TEST(ImageIo, ReadsRgbAsFloatAndWritesExrBackBitExact) {
  TempDir dir;
  Image img{5, 3, {}};
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> U(0.0f, 1e4f);
  for (int k = 0; k < 45; ++k) img.rgb.push_back(U(rng));
  img.rgb[0] = 1e-30f;  // tiny values survive float EXR
  img.rgb[1] = 3e38f;
  img.rgb[2] = -2.0f;  // negatives are written and read as they are; sanitising is explicit
  const fs::path p = dir / "a.exr";
  ASSERT_TRUE(writeImage(p, img).ok());
  const Result<Image> back = readImage(p);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->width, 5);
  EXPECT_EQ(back->height, 3);
  EXPECT_EQ(back->rgb, img.rgb);  // RGB order kept, values bit for bit
}

TEST(ImageIo, ReadsEightBitPngScaledToUnitRange) {
  TempDir dir;
  const fs::path p = dir / "grey.png";
  writeBytes(p, makePng(4, 2, 2, 51));
  const Result<Image> img = readImage(p);
  ASSERT_TRUE(img.ok()) << img.error();
  EXPECT_EQ(img->width, 4);
  EXPECT_EQ(img->height, 2);
  for (float v : img->rgb) EXPECT_FLOAT_EQ(v, 0.2f);
}

// An 8-bit picture is no radiance: the map loader refuses it in one line naming the file and
// its depth (readImage still reads it, for the capture's raw frames); 16-bit data is read.
TEST(ImageIo, EnvironmentMapRefusesEightBitImages) {
  TempDir dir;
  const fs::path p8 = dir / "picture.png";
  writeBytes(p8, makePng(100, 37, 2, 200));
  ASSERT_TRUE(readImage(p8).ok());
  const Result<LoadedMap> m = loadEnvironmentMap(p8);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.code(), ErrorCode::kUnsupported);
  EXPECT_TRUE(startsWith(m.error(), p8.string() + ": 8-bit image")) << m.error();
  EXPECT_EQ(m.error().find('\n'), std::string::npos) << m.error();
  const fs::path p16 = dir / "linear16.png";
  writeBytes(p16, makePng(100, 37, 2, 0x4000, 16));
  const Result<LoadedMap> ok = loadEnvironmentMap(p16);
  ASSERT_TRUE(ok.ok()) << ok.error();
  const glm::dvec3 power = totalPower(ok->map);
  EXPECT_GT(power.x + power.y + power.z, 0.0);
}

TEST(ImageIo, ReadsSixteenBitAndDropsAlpha) {
  TempDir dir;
  const fs::path p16 = dir / "rgb16.png";
  writeBytes(p16, makePng(3, 2, 2, 0x8000, 16));
  const Result<Image> a = readImage(p16);
  ASSERT_TRUE(a.ok()) << a.error();
  for (float v : a->rgb) EXPECT_FLOAT_EQ(v, 32768.0f / 65535.0f);
  const fs::path rgba = dir / "rgba.png";
  writeBytes(rgba, makePng(2, 2, 6, 255));
  const Result<Image> b = readImage(rgba);
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_EQ(b->rgb.size(), 12u);  // 3 channels kept of 4
  for (float v : b->rgb) EXPECT_EQ(v, 1.0f);
}

TEST(ImageIo, WritesHdrAndPfm) {
  TempDir dir;
  Image img{4, 3, {}};
  for (int k = 0; k < 36; ++k) img.rgb.push_back(0.01f * static_cast<float>(k * k + 1));
  // PFM stores float32: bit-exact. Radiance HDR stores RGBE: 8-bit mantissas, ~1% of the
  // pixel's largest channel.
  const Status pfm = writeImage(dir / "a.pfm", img);
  ASSERT_TRUE(pfm.ok()) << pfm.error();
  const Result<Image> p = readImage(dir / "a.pfm");
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->rgb, img.rgb);
  const Status hdr = writeImage(dir / "a.HDR", img);
  ASSERT_TRUE(hdr.ok()) << hdr.error();
  const Result<Image> h = readImage(dir / "a.HDR");
  ASSERT_TRUE(h.ok()) << h.error();
  ASSERT_EQ(h->rgb.size(), img.rgb.size());
  for (std::size_t k = 0; k < img.rgb.size(); ++k) {
    const std::size_t px = k - k % 3;
    const float big = std::max({img.rgb[px], img.rgb[px + 1], img.rgb[px + 2]});
    EXPECT_NEAR(h->rgb[k], img.rgb[k], 0.01f * big) << k;
  }
}

TEST(ImageIo, LoadsPolarSizedImageAsIs) {
  TempDir dir;
  Image img{360, 90, std::vector<float>(3 * 360 * 90, 0.5f)};
  img.rgb[7] = -1.0f;
  img.rgb[8] = std::numeric_limits<float>::infinity();
  img.rgb[3 * 360 * 45] = 1e6f;
  const fs::path p = dir / "polar.exr";
  ASSERT_TRUE(writeImage(p, img).ok());
  const Result<LoadedMap> m = loadEnvironmentMap(p, 360, 90);
  ASSERT_TRUE(m.ok()) << m.error();
  EXPECT_TRUE(m->wasPolar);
  EXPECT_EQ(m->sanitized.negative, 1u);
  EXPECT_EQ(m->sanitized.infinite, 1u);
  EXPECT_EQ(m->map.rgb[7], 0.0f);
  EXPECT_EQ(m->map.rgb[8], 0.0f);
  EXPECT_EQ(m->map.cell(0, 45)[0], 1e6f);
  EXPECT_EQ(m->map.rgb[6], 0.5f);
  // The same file asked for at another size is an equirect map: only its upper half counts.
  const Result<LoadedMap> e = loadEnvironmentMap(p, 90, 30);
  ASSERT_TRUE(e.ok());
  EXPECT_FALSE(e->wasPolar);
  EXPECT_EQ(e->map.width, 90);
  EXPECT_EQ(e->map.height, 30);
}

TEST(ImageIo, ErrorsNameThePathOnOneLine) {
  TempDir dir;
  const fs::path missing = dir / "missing.exr";
  const fs::path text = dir / "notes.exr";
  {
    std::ofstream f(text);
    f << "this is not an image\n";
  }
  const fs::path grey = dir / "grey.png";
  writeBytes(grey, makePng(3, 3, 0, 200));
  const fs::path greyAlpha = dir / "grey_alpha.png";
  writeBytes(greyAlpha, makePng(3, 3, 4, 200));
  const fs::path truncated = dir / "truncated.exr";
  {
    std::ifstream in(fs::path(LS_DATA_DIR) / "hdri" / "park.exr", std::ios::binary);
    std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
    ASSERT_GT(bytes.size(), 4000u);
    std::ofstream out(truncated, std::ios::binary);
    out.write(bytes.data(), 3000);
  }
  // A PFM header announcing a 0 x 0 image.
  const fs::path empty = dir / "empty.pfm";
  {
    std::ofstream f(empty, std::ios::binary);
    f << "PF\n0 0\n-1.0\n";
  }

  struct Case {
    fs::path path;
    std::string mentions;
  };
  const Case cases[] = {{missing, "no such file"},
                        {dir / "", "not a regular file"},
                        {text, "cannot decode"},
                        {grey, "1-channel"},
                        {greyAlpha, "2-channel"},
                        {truncated, "cannot decode OpenEXR data"},
                        {empty, "zero-size"}};
  for (const Case& c : cases) {
    const Result<Image> r = readImage(c.path);
    ASSERT_FALSE(r.ok()) << c.path;
    EXPECT_TRUE(startsWith(r.error(), c.path.string() + ": ")) << r.error();
    EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
    EXPECT_NE(r.error().find(c.mentions), std::string::npos) << r.error();
    // The loader passes the same error through.
    const Result<LoadedMap> m = loadEnvironmentMap(c.path);
    ASSERT_FALSE(m.ok());
    EXPECT_EQ(m.error(), r.error());
  }
  EXPECT_FALSE(loadEnvironmentMap(fs::path(LS_DATA_DIR) / "hdri" / "park.exr", 0, 90).ok());
}

TEST(ImageIo, WriteRefusesEmptyImagesAndClippingFormats) {
  TempDir dir;
  EXPECT_FALSE(writeImage(dir / "e.exr", Image{}).ok());
  const Image img{2, 2, std::vector<float>(12, 1.0f)};
  const Status png = writeImage(dir / "x.png", img);
  EXPECT_FALSE(png.ok());
  EXPECT_NE(png.error().find("x.png"), std::string::npos);
  const Image bad{2, 2, std::vector<float>(5, 1.0f)};
  EXPECT_FALSE(writeImage(dir / "bad.exr", bad).ok());
  EXPECT_FALSE(writeImage(dir / "no_such_dir" / "a.exr", img).ok());
}

}  // namespace
}  // namespace ls
