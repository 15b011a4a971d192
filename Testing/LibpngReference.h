#pragma once
// PNG files written by libpng in memory, the reference that lenssim's own
// PNG codec (LensIO/PngCodec.h) and its fall-back to libpng are tested
// against: every filter, colour type, bit depth, interlacing, IDAT chunk
// size and transparency chunk libpng writes; and the random samples they
// are made of.
#include <gtest/gtest.h>
#include <png.h>

#include <csetjmp>
#include <cstring>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace lenssim::test
{
using Bytes = std::vector<unsigned char>;

// n samples uniform in [0, range), the same for the same seed.
inline Bytes randomBytes(size_t n, unsigned seed, int range = 256)
{
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, range - 1);
  Bytes b(n);
  for (auto& v : b)
    v = static_cast<unsigned char>(u(rng));
  return b;
}

inline void writePngToMemory(png_structp png, png_bytep data, png_size_t n)
{
  auto* out = static_cast<Bytes*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}
inline void flushNothing(png_structp) {}

// libpng writing `pixels` (16-bit samples in host order) with the given row
// filters, colour type (a palette has 16 entries) and interlacing, in IDAT
// chunks of `chunk` bytes, with text chunks and a transparent colour.
inline Bytes encodeWithLibpng(const Bytes& pixels, int w, int h, int bits, int colorType, int filters,
  int interlace = PNG_INTERLACE_NONE, size_t chunk = 8192,
  const std::vector<std::pair<std::string, std::string>>& text = {}, const png_color_16* transparent = nullptr)
{
  Bytes out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  const int channels = colorType == PNG_COLOR_TYPE_GRAY ? 1
    : colorType == PNG_COLOR_TYPE_GRAY_ALPHA            ? 2
    : colorType == PNG_COLOR_TYPE_RGB                   ? 3
    : colorType == PNG_COLOR_TYPE_PALETTE               ? 1
                                                        : 4;
  const size_t rowBytes = (static_cast<size_t>(w) * channels * bits + 7) / 8;
  std::vector<png_bytep> rows(h);
  for (int y = 0; y < h; ++y)
    rows[y] = const_cast<unsigned char*>(pixels.data()) + y * rowBytes;
  std::vector<png_text> t(text.size());
  if (setjmp(png_jmpbuf(png)))
  {
    png_destroy_write_struct(&png, &info);
    ADD_FAILURE() << "libpng could not write the reference";
    return {};
  }
  png_set_write_fn(png, &out, writePngToMemory, flushNothing);
  png_set_compression_buffer_size(png, chunk);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, filters);
  png_set_IHDR(png, info, w, h, bits, colorType, interlace, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_color palette[16];
  for (int i = 0; i < 16; ++i)
    palette[i] = { static_cast<png_byte>(i * 16), static_cast<png_byte>(255 - i * 16), static_cast<png_byte>(i) };
  if (colorType == PNG_COLOR_TYPE_PALETTE)
    png_set_PLTE(png, info, palette, 16);
  if (transparent)
    png_set_tRNS(png, info, nullptr, 0, transparent);
  for (size_t i = 0; i < text.size(); ++i)
  {
    std::memset(&t[i], 0, sizeof(png_text));
    t[i].compression = PNG_TEXT_COMPRESSION_NONE;
    t[i].key = const_cast<char*>(text[i].first.c_str());
    t[i].text = const_cast<char*>(text[i].second.c_str());
  }
  if (!t.empty())
    png_set_text(png, info, t.data(), static_cast<int>(t.size()));
  png_write_info(png, info);
  if (bits == 16)
    png_set_swap(png);
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

} // namespace lenssim::test
