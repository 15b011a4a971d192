// PngCodec against libpng as the independent reference: what it writes
// libpng reads back sample for sample, with the chunks asked for; what
// libpng writes with each of the five row filters, split into many IDAT
// chunks, it reads as libpng does; the kinds it leaves to libpng it
// declines; damage makes it decline, never read wrong pixels.
#include "PngCodec.h"

#include "LibpngReference.h"

#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <csetjmp>
#include <cstring>
#include <random>

using namespace lenssim;

using lenssim::test::Bytes;
using lenssim::test::encodeWithLibpng;
using lenssim::test::randomBytes;

namespace
{

struct Reader
{
  const Bytes* bytes;
  size_t at = 8;
};
void readFromMemory(png_structp png, png_bytep out, png_size_t n)
{
  auto* r = static_cast<Reader*>(png_get_io_ptr(png));
  if (r->at + n > r->bytes->size())
    png_error(png, "read past the end");
  std::memcpy(out, r->bytes->data() + r->at, n);
  r->at += n;
}

// What libpng reads from a file: its IHDR, rows (16-bit samples in host
// order), text chunks and whether it has the sRGB chunk.
struct Decoded
{
  png_uint_32 width = 0, height = 0;
  int bits = 0, channels = 0;
  Bytes rows;
  std::vector<std::pair<std::string, std::string>> text;
  bool srgb = false;
  double gamma = 0;
};

bool decodeWithLibpng(const Bytes& file, Decoded& d)
{
  if (file.size() < 8 || png_sig_cmp(file.data(), 0, 8) != 0)
    return false;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  Reader r{ &file };
  std::vector<png_bytep> rows;
  if (setjmp(png_jmpbuf(png)))
  {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, &r, readFromMemory);
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  int colorType = 0, interlace = 0;
  png_get_IHDR(png, info, &d.width, &d.height, &d.bits, &colorType, &interlace, nullptr, nullptr);
  if (d.bits == 16)
    png_set_swap(png);
  png_read_update_info(png, info);
  d.channels = png_get_channels(png, info);
  const size_t rowBytes = png_get_rowbytes(png, info);
  d.rows.assign(rowBytes * d.height, 0);
  rows.resize(d.height);
  for (png_uint_32 y = 0; y < d.height; ++y)
    rows[y] = d.rows.data() + y * rowBytes;
  png_read_image(png, rows.data());
  png_read_end(png, info);
  png_textp text = nullptr;
  int n = 0;
  png_get_text(png, info, &text, &n);
  for (int i = 0; i < n; ++i)
    d.text.emplace_back(text[i].key, std::string(text[i].text, text[i].text_length));
  int intent = 0;
  d.srgb = png_get_sRGB(png, info, &intent) != 0;
  png_get_gAMA(png, info, &d.gamma);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

// A smooth image with noise, like a rendered or blurred frame, where each
// filter has something to predict.
Bytes imageLike(int w, int h, int channels, unsigned seed)
{
  Bytes b = randomBytes(static_cast<size_t>(w) * h * channels, seed, 9);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c)
        b[(static_cast<size_t>(y) * w + x) * channels + c] += static_cast<unsigned char>((x * (c + 1) + y * 3) & 0xff);
  return b;
}

// The length field of the chunk at `at`.
uint32_t lengthAt(const Bytes& f, size_t at)
{
  return (uint32_t(f[at]) << 24) | (uint32_t(f[at + 1]) << 16) | (uint32_t(f[at + 2]) << 8) | f[at + 3];
}
// The chunks of a file: type and the offset of the length field.
std::vector<std::pair<std::string, size_t>> chunksOf(const Bytes& f)
{
  std::vector<std::pair<std::string, size_t>> chunks;
  for (size_t at = 8; at + 12 <= f.size(); at += 12 + size_t(lengthAt(f, at)))
    chunks.emplace_back(std::string(reinterpret_cast<const char*>(&f[at + 4]), 4), at);
  return chunks;
}
// Writes a right CRC (zlib's) for the chunk at `at`, after a change to its data.
void fixCrc(Bytes& f, size_t at)
{
  const uint32_t n = lengthAt(f, at);
  const uint32_t crc = static_cast<uint32_t>(crc32(0, &f[at + 4], n + 4));
  for (int i = 0; i < 4; ++i)
    f[at + 8 + n + i] = static_cast<unsigned char>(crc >> (24 - 8 * i));
}

// An RGB file of `rows` (filter-type byte first in each), made by hand
// with zlib: the signature and IHDR of `like` with the height changed.
Bytes rgbFromFilteredRows(const Bytes& like, int w, int h, const Bytes& rows)
{
  Bytes f(like.begin(), like.begin() + 8 + 25);
  for (int i = 0; i < 4; ++i)
  {
    f[16 + i] = static_cast<unsigned char>(w >> (24 - 8 * i));
    f[20 + i] = static_cast<unsigned char>(h >> (24 - 8 * i));
  }
  fixCrc(f, 8);
  Bytes z(compressBound(rows.size()));
  uLongf zn = z.size();
  if (compress(z.data(), &zn, rows.data(), rows.size()) != Z_OK)
    ADD_FAILURE() << "zlib";
  const size_t at = f.size();
  for (int i = 0; i < 4; ++i)
    f.push_back(static_cast<unsigned char>(zn >> (24 - 8 * i)));
  f.insert(f.end(), { 'I', 'D', 'A', 'T' });
  f.insert(f.end(), z.begin(), z.begin() + static_cast<std::ptrdiff_t>(zn));
  f.insert(f.end(), 4, 0);
  fixCrc(f, at);
  const Bytes iend = { 0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82 };
  f.insert(f.end(), iend.begin(), iend.end());
  return f;
}

bool decodeWithCodec(const Bytes& f, PngLayout& layout, Bytes& rows)
{
  return scanPng(f.data(), f.size(), layout) && decodePngRows(f.data(), layout, rows);
}
} // namespace

TEST(PngCodec, WhatItWritesLibpngReadsAsWritten)
{
  struct Case
  {
    int w, h, channels;
  };
  // Sizes down to one pixel, odd widths, and one whose stream spans
  // several IDAT chunks (random samples do not compress).
  for (const Case& k : { Case{ 1, 1, 1 }, Case{ 7, 5, 2 }, Case{ 33, 17, 3 }, Case{ 5, 40, 4 }, Case{ 700, 600, 4 } })
  {
    const Bytes pixels = k.w > 100 ? randomBytes(static_cast<size_t>(k.w) * k.h * k.channels, 3)
                                   : imageLike(k.w, k.h, k.channels, 4);
    const Bytes file = encodePng(pixels.data(), k.w, k.h, k.channels, false, {});
    Decoded d;
    ASSERT_TRUE(decodeWithLibpng(file, d)) << k.w << " x " << k.h;
    EXPECT_EQ(d.width, static_cast<png_uint_32>(k.w));
    EXPECT_EQ(d.height, static_cast<png_uint_32>(k.h));
    EXPECT_EQ(d.bits, 8);
    EXPECT_EQ(d.channels, k.channels);
    EXPECT_EQ(d.rows, pixels) << k.w << " x " << k.h << " x " << k.channels;
    EXPECT_FALSE(d.srgb);
    if (k.w == 700)
    {
      size_t idat = 0;
      for (const auto& [type, at] : chunksOf(file))
        idat += type == "IDAT";
      EXPECT_GT(idat, 1u);
    }
    // And reads it back itself.
    PngLayout layout;
    Bytes rows;
    ASSERT_TRUE(decodeWithCodec(file, layout, rows));
    EXPECT_EQ(rows, pixels);
  }
}

TEST(PngCodec, ChunksAsLibpngWritesThem)
{
  const Bytes pixels = imageLike(9, 4, 3, 1);
  // Keys cleaned as libpng cleans them; one with nothing left is left out.
  const std::vector<std::pair<std::string, std::string>> text = { { "Software", "lenssim 0.1" },
    { "  two   spaces ", "v" }, { "tab\there", "w" }, { "\t \n", "dropped" },
    { "lenssim:command_line", "lenssim render --size 9x4" } };
  const Bytes ours = encodePng(pixels.data(), 9, 4, 3, true, text);
  Decoded d;
  ASSERT_TRUE(decodeWithLibpng(ours, d));
  EXPECT_TRUE(d.srgb);
  EXPECT_NEAR(d.gamma, 1 / 2.2, 1e-5);
  // The same text written by libpng itself (less the key libpng rejects).
  std::vector<std::pair<std::string, std::string>> kept(text);
  kept.erase(kept.begin() + 3);
  Decoded ref;
  ASSERT_TRUE(decodeWithLibpng(encodeWithLibpng(pixels, 9, 4, 8, PNG_COLOR_TYPE_RGB, PNG_FILTER_UP,
                                 PNG_INTERLACE_NONE, 8192, kept),
    ref));
  EXPECT_EQ(d.text, ref.text);
  ASSERT_EQ(d.text.size(), 4u);
  EXPECT_EQ(d.text[1].first, "two spaces");
  EXPECT_EQ(d.text[2].first, "tab here");
  // Every chunk before the pixels, IEND last.
  const auto chunks = chunksOf(ours);
  EXPECT_EQ(chunks.front().first, "IHDR");
  EXPECT_EQ(chunks.back().first, "IEND");
  EXPECT_EQ(chunks[chunks.size() - 2].first, "IDAT");
}

TEST(PngCodec, ReadsWhatLibpngWritesWithEachFilter)
{
  const int colorTypes[] = { PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
    PNG_COLOR_TYPE_RGB_ALPHA };
  const int filters[] = { PNG_FILTER_NONE, PNG_FILTER_SUB, PNG_FILTER_UP, PNG_FILTER_AVG, PNG_FILTER_PAETH,
    PNG_ALL_FILTERS };
  unsigned seed = 10;
  for (int bits : { 8, 16 })
    for (int ct = 0; ct < 4; ++ct)
      for (int filter : filters)
        for (int w : { 1, 13 })
          for (bool smooth : { true, false })
          {
            // Smooth samples, and uniformly random ones, which tie the
            // Paeth predictor's distances often enough to test its order.
            const int channels = ct + 1, h = 23;
            const Bytes pixels = smooth ? imageLike(w * (bits / 8), h, channels, ++seed)
                                        : randomBytes(static_cast<size_t>(w) * (bits / 8) * h * channels, ++seed);
            // IDAT chunks of 64 bytes: the stream spans many.
            const Bytes file = encodeWithLibpng(pixels, w, h, bits, colorTypes[ct], filter, PNG_INTERLACE_NONE, 64);
            Decoded ref;
            ASSERT_TRUE(decodeWithLibpng(file, ref));
            PngLayout layout;
            Bytes rows;
            ASSERT_TRUE(decodeWithCodec(file, layout, rows)) << bits << " bits, colour type " << colorTypes[ct];
            EXPECT_EQ(layout.width, static_cast<uint32_t>(w));
            EXPECT_EQ(layout.height, static_cast<uint32_t>(h));
            EXPECT_EQ(layout.bitDepth, bits);
            EXPECT_EQ(layout.channels, channels);
            EXPECT_GT(layout.idat.size(), w > 1 ? 1u : 0u);
            EXPECT_EQ(rows, ref.rows) << bits << " bits, colour type " << colorTypes[ct] << ", filter " << filter
                                      << ", width " << w;
          }
}

TEST(PngCodec, LeavesOtherKindsToLibpng)
{
  PngLayout layout;
  // Palette, grey below 8 bits, interlaced, a transparency chunk.
  const Bytes palette = randomBytes(6 * 5, 1, 16);
  const Bytes p = encodeWithLibpng(palette, 6, 5, 8, PNG_COLOR_TYPE_PALETTE, PNG_FILTER_NONE);
  EXPECT_FALSE(scanPng(p.data(), p.size(), layout));
  const Bytes grey4 = randomBytes(3 * 5, 2);
  const Bytes g = encodeWithLibpng(grey4, 6, 5, 4, PNG_COLOR_TYPE_GRAY, PNG_FILTER_NONE);
  EXPECT_FALSE(scanPng(g.data(), g.size(), layout));
  const Bytes rgb = imageLike(6, 5, 3, 3);
  const Bytes i = encodeWithLibpng(rgb, 6, 5, 8, PNG_COLOR_TYPE_RGB, PNG_FILTER_NONE, PNG_INTERLACE_ADAM7);
  EXPECT_FALSE(scanPng(i.data(), i.size(), layout));
  // The same RGB file, plain, is read; with a transparent colour (tRNS)
  // it is left to libpng, which turns that colour into alpha.
  const Bytes plain = encodeWithLibpng(rgb, 6, 5, 8, PNG_COLOR_TYPE_RGB, PNG_FILTER_NONE);
  EXPECT_TRUE(scanPng(plain.data(), plain.size(), layout));
  png_color_16 key{};
  key.red = rgb[0];
  const Bytes t =
    encodeWithLibpng(rgb, 6, 5, 8, PNG_COLOR_TYPE_RGB, PNG_FILTER_NONE, PNG_INTERLACE_NONE, 8192, {}, &key);
  EXPECT_FALSE(scanPng(t.data(), t.size(), layout));
}

TEST(PngCodec, DamageMakesItDecline)
{
  const Bytes pixels = imageLike(40, 30, 3, 7);
  const Bytes good = encodePng(pixels.data(), 40, 30, 3, false, {});
  PngLayout layout;
  Bytes rows;
  ASSERT_TRUE(decodeWithCodec(good, layout, rows));
  size_t idat = 0;
  for (const auto& [type, at] : chunksOf(good))
    if (type == "IDAT")
      idat = at;
  ASSERT_GT(idat, 0u);
  // A changed byte in the pixels: the chunk's CRC no longer matches.
  Bytes bad = good;
  bad[idat + 8 + lengthAt(bad, idat) / 2] ^= 0x5a;
  EXPECT_FALSE(scanPng(bad.data(), bad.size(), layout));
  // The same change with the CRC made right: the zlib stream's own check
  // (or its structure) fails instead.
  fixCrc(bad, idat);
  ASSERT_TRUE(scanPng(bad.data(), bad.size(), layout));
  EXPECT_FALSE(decodePngRows(bad.data(), layout, rows));
  // Truncated anywhere: no IEND.
  for (size_t keep : { size_t(8), size_t(30), good.size() / 2, good.size() - 1 })
    EXPECT_FALSE(scanPng(good.data(), keep, layout)) << keep;
  // A header of 40 x 29 over the pixels of 40 x 30: more data than the
  // image holds.
  Bytes tall = good;
  tall[8 + 8 + 7] = 29;
  fixCrc(tall, 8);
  ASSERT_TRUE(scanPng(tall.data(), tall.size(), layout));
  EXPECT_FALSE(decodePngRows(tall.data(), layout, rows));
  // A filter type beyond the five; the same rows with type 0 read.
  Bytes raw((40 * 3 + 1) * 2, 7);
  raw[0] = 5;
  raw[40 * 3 + 1] = 0;
  const Bytes five = rgbFromFilteredRows(good, 40, 2, raw);
  ASSERT_TRUE(scanPng(five.data(), five.size(), layout));
  EXPECT_FALSE(decodePngRows(five.data(), layout, rows));
  raw[0] = 0;
  const Bytes zero = rgbFromFilteredRows(good, 40, 2, raw);
  ASSERT_TRUE(decodeWithCodec(zero, layout, rows));
  EXPECT_EQ(rows, Bytes(40 * 3 * 2, 7));
}

TEST(PngCodec, RandomDamageIsDeclinedOrDecodedInBounds)
{
  // Single bytes changed anywhere in a file, with every chunk's CRC then
  // made right so the damage reaches the header checks and the decoder
  // (run under AddressSanitizer in the sanitizer build): each file is
  // declined, or decoded to exactly the rows its header declares.
  const Bytes pixels = imageLike(23, 9, 4, 8);
  const Bytes good = encodePng(pixels.data(), 23, 9, 4, true, { { "k", "v" } });
  std::mt19937 rng(12);
  int decoded = 0, declined = 0;
  for (int trial = 0; trial < 2000; ++trial)
  {
    Bytes f = good;
    for (int n = 1 + trial % 3; n > 0; --n)
      f[8 + rng() % (f.size() - 8)] = static_cast<unsigned char>(rng());
    for (const auto& [type, at] : chunksOf(f))
      if (at + 12 + lengthAt(f, at) <= f.size())
        fixCrc(f, at);
    PngLayout layout;
    Bytes rows;
    if (scanPng(f.data(), f.size(), layout) && layout.rowBytes * layout.height < (size_t(1) << 26) &&
      decodePngRows(f.data(), layout, rows))
    {
      EXPECT_EQ(rows.size(), layout.rowBytes * layout.height);
      ++decoded;
    }
    else
      ++declined;
  }
  // Both outcomes occur (a changed text byte still decodes).
  EXPECT_GT(decoded, 0);
  EXPECT_GT(declined, 0);
}
