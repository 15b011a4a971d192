#pragma once
// PNG's container and row filters, with libdeflate for the zlib stream
// instead of libpng's zlib: deflate a third faster for a fifth fewer bytes,
// inflate five times faster (a 1024 x 1024 blurred frame: Benchmarks.md,
// "Sequences and image files"). Writing always goes through here; reading
// takes the common files (8 or 16 bits, grey, grey + alpha, RGB or RGBA,
// not interlaced, no transparency chunk) and leaves every other file, and
// any it finds damaged, to libpng (ImageFormats.cxx), which then reads it or
// says what is wrong. Internal to LensIO. Plain C++.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace lenssim
{
// A PNG's header and where its compressed pixels lie, from scanPng.
struct PngLayout
{
  uint32_t width = 0;
  uint32_t height = 0;
  int bitDepth = 0;  // 8 or 16
  int channels = 0;  // 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA
  size_t rowBytes = 0;
  // The IDAT chunks' data, as offsets and lengths into the file's bytes.
  std::vector<std::pair<size_t, size_t>> idat;
};

// Walks the chunks of a whole PNG file in memory. True when the file is one
// decodePngRows reads: signature, IHDR first, IDAT chunks in one run, IEND,
// every critical chunk's CRC right, and the kind above. False otherwise
// (nothing thrown): the file is libpng's to read or reject.
bool scanPng(const unsigned char* data, size_t size, PngLayout& layout);

// Inflates and unfilters the pixels: `rows` gets height rows of rowBytes,
// samples interleaved, 16-bit samples in host order. False when the zlib
// stream is damaged or does not hold exactly the image's bytes. It
// allocates the image's bytes: check the header's size first
// (checkImageHeader).
bool decodePngRows(const unsigned char* data, const PngLayout& layout, std::vector<unsigned char>& rows);

// A whole 8-bit PNG file: `pixels` holds height rows of width * channels
// samples (1 to 4 channels as above). The "up" filter on every row but the
// first (on images rendered or blurred it compresses as well as libpng's
// choice among five filters per row, at no cost for choosing), libdeflate at
// level 3; with `srgb` the sRGB chunk and its gAMA and cHRM fallbacks, as
// libpng writes them; `text` as tEXt chunks, each keyword cleaned as libpng
// cleans it (Latin-1 letters, single spaces, at most 79 characters) and
// left out when nothing remains.
std::vector<unsigned char> encodePng(const unsigned char* pixels, int width, int height, int channels, bool srgb,
  const std::vector<std::pair<std::string, std::string>>& text);
} // namespace lenssim
