#include "PngCodec.h"

#include "DeflateHandles.h"

#include <libdeflate.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>

namespace lenssim
{
namespace
{
const unsigned char kSignature[8] = { 137, 80, 78, 71, 13, 10, 26, 10 };
// IDAT chunks of at most 1 MiB: a blurred 1024 x 1024 frame is one chunk
// (the reader then inflates it where it lies), larger images several.
constexpr size_t kIdatChunk = size_t(1) << 20;
// libdeflate's level 3: on a blurred 1024 x 1024 frame 9.9 ms for 235 KB
// against zlib's level 2 (what libpng wrote before) 14.3 ms for 296 KB;
// levels 1 and 2 save no time, level 6 costs twice (Benchmarks.md).
constexpr int kDeflateLevel = 3;

uint32_t be32(const unsigned char* p)
{
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}
void putBe32(std::vector<unsigned char>& out, uint32_t v)
{
  const unsigned char b[4] = { static_cast<unsigned char>(v >> 24), static_cast<unsigned char>(v >> 16),
    static_cast<unsigned char>(v >> 8), static_cast<unsigned char>(v) };
  out.insert(out.end(), b, b + 4);
}

void putChunk(std::vector<unsigned char>& out, const char type[4], const unsigned char* data, size_t length)
{
  putBe32(out, static_cast<uint32_t>(length));
  const size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  if (length)
    out.insert(out.end(), data, data + length);
  putBe32(out, libdeflate_crc32(0, out.data() + start, length + 4));
}

// libpng's png_check_keyword: printable Latin-1 kept, each run of spaces
// and invalid characters one space, none leading or trailing, 79 at most.
std::string cleanKeyword(const std::string& key)
{
  std::string k;
  bool space = true;
  for (size_t i = 0; i < key.size() && key[i] != '\0' && k.size() < 79; ++i)
  {
    const auto ch = static_cast<unsigned char>(key[i]);
    if ((ch > 32 && ch <= 126) || ch >= 161)
    {
      k.push_back(static_cast<char>(ch));
      space = false;
    }
    else if (!space)
    {
      k.push_back(' ');
      space = true;
    }
  }
  if (!k.empty() && space)
    k.pop_back();
  return k;
}

int paeth(int a, int b, int c)
{
  const int p = a + b - c;
  const int pa = p > a ? p - a : a - p, pb = p > b ? p - b : b - p, pc = p > c ? p - c : c - p;
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// Undoes one row's filter in place; `prior` is the row above, unfiltered
// (zeros for the first).
bool unfilter(int type, unsigned char* row, const unsigned char* prior, size_t n, size_t bpp)
{
  switch (type)
  {
    case 0:
      return true;
    case 1:
      for (size_t i = bpp; i < n; ++i)
        row[i] = static_cast<unsigned char>(row[i] + row[i - bpp]);
      return true;
    case 2:
      for (size_t i = 0; i < n; ++i)
        row[i] = static_cast<unsigned char>(row[i] + prior[i]);
      return true;
    case 3:
      for (size_t i = 0; i < n; ++i)
      {
        const int left = i >= bpp ? row[i - bpp] : 0;
        row[i] = static_cast<unsigned char>(row[i] + ((left + prior[i]) >> 1));
      }
      return true;
    case 4:
      for (size_t i = 0; i < n; ++i)
      {
        const int left = i >= bpp ? row[i - bpp] : 0, upLeft = i >= bpp ? prior[i - bpp] : 0;
        row[i] = static_cast<unsigned char>(row[i] + paeth(left, prior[i], upLeft));
      }
      return true;
    default:
      return false;
  }
}
} // namespace

bool scanPng(const unsigned char* data, size_t size, PngLayout& layout)
{
  layout = PngLayout();
  if (size < 8 + 25 || std::memcmp(data, kSignature, 8) != 0)
    return false;
  size_t pos = 8;
  bool first = true, idatDone = false;
  while (pos + 12 <= size)
  {
    const uint32_t length = be32(data + pos);
    const unsigned char* type = data + pos + 4;
    if (length > 0x7fffffffu || size - pos - 12 < length)
      return false;
    for (int i = 0; i < 4; ++i)
      if (!((type[i] >= 'A' && type[i] <= 'Z') || (type[i] >= 'a' && type[i] <= 'z')))
        return false;
    const unsigned char* body = type + 4;
    const bool critical = !(type[0] & 0x20);
    if (critical && libdeflate_crc32(0, type, length + 4) != be32(body + length))
      return false;
    const std::string name(reinterpret_cast<const char*>(type), 4);
    if (first != (name == "IHDR"))
      return false;
    if (!layout.idat.empty() && name != "IDAT")
      idatDone = true;
    if (name == "IHDR")
    {
      if (length != 13)
        return false;
      layout.width = be32(body);
      layout.height = be32(body + 4);
      layout.bitDepth = body[8];
      const int colorType = body[9];
      layout.channels = colorType == 0 ? 1 : colorType == 4 ? 2 : colorType == 2 ? 3 : colorType == 6 ? 4 : 0;
      if (layout.width == 0 || layout.height == 0 || layout.width > 0x7fffffffu || layout.height > 0x7fffffffu ||
        (layout.bitDepth != 8 && layout.bitDepth != 16) || layout.channels == 0 || body[10] != 0 || body[11] != 0 ||
        body[12] != 0)
        return false;
      layout.rowBytes = size_t(layout.width) * layout.channels * (layout.bitDepth / 8);
      first = false;
    }
    else if (name == "IDAT")
    {
      if (idatDone)
        return false;
      layout.idat.emplace_back(pos + 8, length);
    }
    else if (name == "IEND")
      return !layout.idat.empty();
    else if (name == "tRNS")
      return false; // transparency expanded to alpha: libpng's
    else if (name == "PLTE")
    {
      // A suggested palette of an RGB image is allowed and means nothing
      // to the pixels; in a grey image it is an error for libpng to report.
      if (layout.channels < 3 || !layout.idat.empty())
        return false;
    }
    else if (critical)
      return false; // a chunk this reader does not know
    pos += 12 + size_t(length);
  }
  return false; // no IEND: truncated
}

bool decodePngRows(const unsigned char* data, const PngLayout& layout, std::vector<unsigned char>& rows)
{
  const size_t stride = layout.rowBytes + 1, H = layout.height;
  // The zlib stream, where it lies when in one chunk.
  std::vector<unsigned char> joined;
  const unsigned char* stream = data + layout.idat.front().first;
  size_t streamBytes = layout.idat.front().second;
  if (layout.idat.size() > 1)
  {
    for (const auto& [offset, length] : layout.idat)
      joined.insert(joined.end(), data + offset, data + offset + length);
    stream = joined.data();
    streamBytes = joined.size();
  }
  DeflateDecompressor d(libdeflate_alloc_decompressor());
  if (!d)
    throw std::bad_alloc();
  rows.resize(stride * H);
  // Exactly the image's bytes: fewer or more is damage for libpng to judge.
  if (libdeflate_zlib_decompress(d.get(), stream, streamBytes, rows.data(), rows.size(), nullptr) !=
    LIBDEFLATE_SUCCESS)
    return false;
  // Each row unfiltered where it was inflated, then moved down to close the
  // filter-type bytes' gaps (the row above already has).
  const size_t bpp = static_cast<size_t>(layout.channels) * (layout.bitDepth / 8);
  const std::vector<unsigned char> zeros(layout.rowBytes, 0);
  for (size_t y = 0; y < H; ++y)
  {
    unsigned char* row = rows.data() + y * stride + 1;
    const unsigned char* prior = y ? rows.data() + (y - 1) * layout.rowBytes : zeros.data();
    if (!unfilter(row[-1], row, prior, layout.rowBytes, bpp))
      return false;
    std::memmove(rows.data() + y * layout.rowBytes, row, layout.rowBytes);
  }
  rows.resize(layout.rowBytes * H);
  if (layout.bitDepth == 16)
    for (size_t i = 0; i + 1 < rows.size(); i += 2)
    {
      const uint16_t v = static_cast<uint16_t>((rows[i] << 8) | rows[i + 1]);
      std::memcpy(&rows[i], &v, 2);
    }
  return true;
}

std::vector<unsigned char> encodePng(const unsigned char* pixels, int width, int height, int channels, bool srgb,
  const std::vector<std::pair<std::string, std::string>>& text)
{
  const size_t W = static_cast<size_t>(width), H = static_cast<size_t>(height);
  const size_t rowBytes = W * channels, stride = rowBytes + 1;
  // Buffers left uninitialised (every byte is written before it is read):
  // zero-filling the two took a tenth of writing a 1024 x 1024 frame.
  const size_t filteredBytes = stride * H;
  std::unique_ptr<unsigned char[]> filtered(new unsigned char[filteredBytes]);
  for (size_t y = 0; y < H; ++y)
  {
    unsigned char* f = filtered.get() + y * stride;
    const unsigned char* p = pixels + y * rowBytes;
    if (y == 0)
    {
      f[0] = 0; // no row above: "up" would store the row as it is
      std::memcpy(f + 1, p, rowBytes);
      continue;
    }
    f[0] = 2;
    const unsigned char* above = p - rowBytes;
    for (size_t i = 0; i < rowBytes; ++i)
      f[1 + i] = static_cast<unsigned char>(p[i] - above[i]);
  }
  DeflateCompressor c(libdeflate_alloc_compressor(kDeflateLevel));
  if (!c)
    throw std::bad_alloc();
  const size_t zBound = libdeflate_zlib_compress_bound(c.get(), filteredBytes);
  std::unique_ptr<unsigned char[]> z(new unsigned char[zBound]);
  const size_t zBytes = libdeflate_zlib_compress(c.get(), filtered.get(), filteredBytes, z.get(), zBound);
  if (zBytes == 0) // cannot happen within the bound libdeflate gave
    throw std::runtime_error("deflate failed");
  filtered.reset();

  std::vector<unsigned char> out(kSignature, kSignature + 8);
  out.reserve(zBytes + 4096);
  std::vector<unsigned char> ihdr;
  putBe32(ihdr, static_cast<uint32_t>(width));
  putBe32(ihdr, static_cast<uint32_t>(height));
  const unsigned char colorType = channels == 1 ? 0 : channels == 2 ? 4 : channels == 3 ? 2 : 6;
  ihdr.insert(ihdr.end(), { 8, colorType, 0, 0, 0 });
  putChunk(out, "IHDR", ihdr.data(), ihdr.size());
  if (srgb)
  {
    // libpng's png_set_sRGB_gAMA_and_cHRM: gamma 1/2.2 and the sRGB
    // primaries for readers that know only those chunks.
    std::vector<unsigned char> gama, chrm;
    putBe32(gama, 45455);
    putChunk(out, "gAMA", gama.data(), gama.size());
    const unsigned char intent = 0; // perceptual
    putChunk(out, "sRGB", &intent, 1);
    for (uint32_t v : { 31270u, 32900u, 64000u, 33000u, 30000u, 60000u, 15000u, 6000u })
      putBe32(chrm, v);
    putChunk(out, "cHRM", chrm.data(), chrm.size());
  }
  for (const auto& [key, value] : text)
  {
    const std::string k = cleanKeyword(key);
    if (k.empty())
      continue;
    std::vector<unsigned char> t(k.begin(), k.end());
    t.push_back(0);
    t.insert(t.end(), value.begin(), value.begin() + static_cast<std::ptrdiff_t>(std::strlen(value.c_str())));
    putChunk(out, "tEXt", t.data(), t.size());
  }
  for (size_t at = 0; at < zBytes; at += kIdatChunk)
    putChunk(out, "IDAT", z.get() + at, std::min(kIdatChunk, zBytes - at));
  putChunk(out, "IEND", nullptr, 0);
  return out;
}
} // namespace lenssim
