// PNG (libpng) and OpenEXR (float RGB) files.
#include "ls/render/image_out.h"

#include <bit>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <vector>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfPixelType.h>
#include <png.h>

namespace ls::render {

namespace {
struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
}  // namespace

Status writePng(const std::filesystem::path& path, int width, int height,
                std::span<const std::uint8_t> rgba) {
  if (width <= 0 || height <= 0 ||
      rgba.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4) {
    return Error{path.string() + ": bad image size for PNG"};
  }
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.string().c_str(), "wb"));
  if (!f) return Error{path.string() + ": cannot open for writing"};
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (png == nullptr || info == nullptr) {
    png_destroy_write_struct(&png, &info);
    return Error{path.string() + ": libpng initialisation failed"};
  }
  // libpng reports errors by longjmp; nothing with a destructor lives between here and there.
  if (setjmp(png_jmpbuf(png))) {  // NOLINT(cert-err52-cpp)
    png_destroy_write_struct(&png, &info);
    return Error{path.string() + ": PNG write failed"};
  }
  png_init_io(png, f.get());
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y) {
    png_write_row(png, rgba.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width) * 4);
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fflush(f.get()) != 0) return Error{path.string() + ": write failed"};
  return {};
}

Status writeExr(const std::filesystem::path& path, int width, int height,
                std::span<const float> rgb) {
  if (width <= 0 || height <= 0 ||
      rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
    return Error{path.string() + ": bad image size for EXR"};
  }
  try {
    Imf::Header header(width, height);
    header.compression() = Imf::ZIP_COMPRESSION;
    header.channels().insert("R", Imf::Channel(Imf::FLOAT));
    header.channels().insert("G", Imf::Channel(Imf::FLOAT));
    header.channels().insert("B", Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(path.string().c_str(), header);
    Imf::FrameBuffer fb;
    char* base = const_cast<char*>(reinterpret_cast<const char*>(rgb.data()));
    const std::size_t xs = 3 * sizeof(float);
    const std::size_t ys = xs * static_cast<std::size_t>(width);
    fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
    fb.insert("G", Imf::Slice(Imf::FLOAT, base + sizeof(float), xs, ys));
    fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
    file.setFrameBuffer(fb);
    file.writePixels(height);
  } catch (const std::exception& e) {
    return Error{path.string() + ": EXR write failed (" + e.what() + ")"};
  }
  return {};
}

Result<FloatImage> readExr(const std::filesystem::path& path) {
  try {
    Imf::InputFile file(path.string().c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    FloatImage img;
    img.width = dw.max.x - dw.min.x + 1;
    img.height = dw.max.y - dw.min.y + 1;
    if (img.width <= 0 || img.height <= 0) return Error{path.string() + ": empty EXR"};
    img.rgb.assign(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height) * 3,
                   0.0f);
    const std::size_t xs = 3 * sizeof(float);
    const std::size_t ys = xs * static_cast<std::size_t>(img.width);
    char* base = reinterpret_cast<char*>(img.rgb.data()) -
                 static_cast<std::ptrdiff_t>(dw.min.x) * static_cast<std::ptrdiff_t>(xs) -
                 static_cast<std::ptrdiff_t>(dw.min.y) * static_cast<std::ptrdiff_t>(ys);
    Imf::FrameBuffer fb;
    fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
    fb.insert("G", Imf::Slice(Imf::FLOAT, base + sizeof(float), xs, ys));
    fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    return img;
  } catch (const std::exception& e) {
    return Error{path.string() + ": cannot read EXR (" + e.what() + ")"};
  }
}

Result<FloatImage> readPng(const std::filesystem::path& path) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.string().c_str(), "rb"));
  if (!f) return Error{path.string() + ": cannot open for reading"};
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (png == nullptr || info == nullptr) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Error{path.string() + ": libpng initialisation failed"};
  }
  // libpng reports errors by longjmp: the rows live in a buffer allocated before the jump point.
  FloatImage img;
  std::vector<std::uint8_t> rows;
  if (setjmp(png_jmpbuf(png))) {  // NOLINT(cert-err52-cpp)
    png_destroy_read_struct(&png, &info, nullptr);
    return Error{path.string() + ": not a readable PNG"};
  }
  png_init_io(png, f.get());
  png_read_info(png, info);
  const png_byte type = png_get_color_type(png, info);
  const int depth = png_get_bit_depth(png, info);
  if (type != PNG_COLOR_TYPE_RGB && type != PNG_COLOR_TYPE_RGBA) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Error{path.string() + ": not an RGB or RGBA PNG"};
  }
  // 16-bit samples are big-endian in the file: host order for the memcpy below
  if (depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  png_read_update_info(png, info);
  img.width = static_cast<int>(png_get_image_width(png, info));
  img.height = static_cast<int>(png_get_image_height(png, info));
  const std::size_t channels = png_get_channels(png, info);
  const std::size_t rowBytes = png_get_rowbytes(png, info);
  rows.resize(rowBytes * static_cast<std::size_t>(img.height));
  for (int y = 0; y < img.height; ++y) {
    png_read_row(png, rows.data() + static_cast<std::size_t>(y) * rowBytes, nullptr);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  const std::size_t w = static_cast<std::size_t>(img.width);
  img.rgb.resize(w * static_cast<std::size_t>(img.height) * 3);
  const float scale = depth == 16 ? 1.0f / 65535.0f : 1.0f / 255.0f;
  for (std::size_t y = 0; y < static_cast<std::size_t>(img.height); ++y) {
    const std::uint8_t* row = rows.data() + y * rowBytes;
    for (std::size_t x = 0; x < w; ++x) {
      for (std::size_t c = 0; c < 3; ++c) {
        const std::size_t i = x * channels + c;
        float v = 0.0f;
        if (depth == 16) {
          std::uint16_t s = 0;
          std::memcpy(&s, row + 2 * i, 2);
          v = static_cast<float>(s);
        } else {
          v = static_cast<float>(row[i]);
        }
        img.rgb[(y * w + x) * 3 + c] = v * scale;
      }
    }
  }
  return img;
}

}  // namespace ls::render
