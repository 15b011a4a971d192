#include "ExrCodec.h"

#include "DeflateHandles.h"

#include <half.h>
#include <libdeflate.h>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include <algorithm>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>

namespace lenssim
{
namespace
{
constexpr uint32_t kMagic = 20000630;
constexpr uint32_t kVersion = 2;
// Version flags (the specification's bits 9 to 12): long names are fine,
// tiles, deep data and several parts are OpenEXR's to read.
constexpr uint32_t kLongNames = 0x400;
constexpr uint32_t kMultipart = 0x1000;

uint32_t le32(const unsigned char* p)
{
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
int32_t le32s(const unsigned char* p)
{
  const uint32_t u = le32(p);
  int32_t s;
  std::memcpy(&s, &u, 4);
  return s;
}
uint64_t le64(const unsigned char* p)
{
  return uint64_t(le32(p)) | (uint64_t(le32(p + 4)) << 32);
}

// A null-terminated string of at most `limit` characters at p, within end.
bool readName(const unsigned char*& p, const unsigned char* end, size_t limit, std::string& out)
{
  const unsigned char* q = p;
  while (q < end && *q != 0)
    ++q;
  if (q == end || static_cast<size_t>(q - p) > limit)
    return false;
  out.assign(reinterpret_cast<const char*>(p), static_cast<size_t>(q - p));
  p = q + 1;
  return true;
}

bool parseChannels(const unsigned char* p, const unsigned char* end, size_t nameLimit,
  std::vector<ExrLayout::Channel>& channels)
{
  channels.clear();
  while (true)
  {
    if (p >= end)
      return false;
    if (*p == 0)
      return p + 1 == end;
    ExrLayout::Channel c;
    if (!readName(p, end, nameLimit, c.name) || end - p < 16)
      return false;
    const int32_t type = le32s(p);
    const int32_t xSampling = le32s(p + 8), ySampling = le32s(p + 12);
    p += 16;
    if (type < 0 || type > 2 || xSampling != 1 || ySampling != 1)
      return false;
    // The samples lie in the list's order; OpenEXR sorts the names itself,
    // so a list out of order or with a name twice is left to it.
    if (!channels.empty() && !(channels.back().name < c.name))
      return false;
    c.type = static_cast<ExrLayout::Sample>(type);
    channels.push_back(std::move(c));
  }
}

size_t sampleBytes(ExrLayout::Sample s)
{
  return s == ExrLayout::Sample::Half ? 2 : 4;
}

// The predictor and the byte split of OpenEXR's zip blocks, undone: the
// inflated bytes are differences (+128) of the bytes in an order that has
// every sample's first half of bytes before all the second halves. The
// differences are summed 16 at a time (a prefix sum in 4 shifted adds) and
// the halves interleaved 32 bytes at a time: a third of a block's decoding
// before, a tenth now (Benchmarks.md).
void unpredict(unsigned char* t, size_t n, unsigned char* out)
{
  size_t i = 1;
#ifdef __SSE2__
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  __m128i carry = _mm_set1_epi8(static_cast<char>(n ? t[0] : 0));
  for (; i + 16 <= n; i += 16)
  {
    __m128i x = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(t + i)), bias); // - 128
    x = _mm_add_epi8(x, _mm_slli_si128(x, 1));
    x = _mm_add_epi8(x, _mm_slli_si128(x, 2));
    x = _mm_add_epi8(x, _mm_slli_si128(x, 4));
    x = _mm_add_epi8(x, _mm_slli_si128(x, 8));
    x = _mm_add_epi8(x, carry);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(t + i), x);
    // The last byte in every lane.
    carry = _mm_shuffle_epi32(_mm_shufflehi_epi16(_mm_unpackhi_epi8(x, x), 0xff), 0xff);
  }
#endif
  for (; i < n; ++i)
    t[i] = static_cast<unsigned char>(t[i - 1] + t[i] - 128);
  const unsigned char* t1 = t;
  const unsigned char* t2 = t + (n + 1) / 2;
  size_t k = 0;
#ifdef __SSE2__
  for (; k + 32 <= n; k += 32)
  {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t1 + k / 2));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t2 + k / 2));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + k), _mm_unpacklo_epi8(a, b));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + k + 16), _mm_unpackhi_epi8(a, b));
  }
#endif
  for (; k + 1 < n; k += 2)
  {
    out[k] = t1[k / 2];
    out[k + 1] = t2[k / 2];
  }
  if (k < n)
    out[k] = t1[k / 2];
}

// The predictor and the byte split, done: what unpredict undoes, into `t`
// from `raw` (split 32 bytes at a time, differences 16 at a time).
void predict(const unsigned char* raw, size_t n, unsigned char* t)
{
  unsigned char* t1 = t;
  unsigned char* t2 = t + (n + 1) / 2;
  size_t i = 0;
#ifdef __SSE2__
  const __m128i low = _mm_set1_epi16(0xff);
  for (; i + 32 <= n; i += 32)
  {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(raw + i));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(raw + i + 16));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(t1 + i / 2),
      _mm_packus_epi16(_mm_and_si128(a, low), _mm_and_si128(b, low)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(t2 + i / 2),
      _mm_packus_epi16(_mm_srli_epi16(a, 8), _mm_srli_epi16(b, 8)));
  }
#endif
  for (; i + 1 < n; i += 2)
  {
    t1[i / 2] = raw[i];
    t2[i / 2] = raw[i + 1];
  }
  if (i < n)
    t1[i / 2] = raw[i];
  // Each difference from the byte before it as it was: last to first.
  size_t k = n;
#ifdef __SSE2__
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  for (; k >= 17; k -= 16)
  {
    const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t + k - 16));
    const __m128i before = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t + k - 17));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(t + k - 16), _mm_xor_si128(_mm_sub_epi8(x, before), bias));
  }
#endif
  for (; k >= 2; --k)
    t[k - 1] = static_cast<unsigned char>(t[k - 1] - t[k - 2] + 128);
}

void putLe32(std::vector<unsigned char>& out, uint32_t v)
{
  const unsigned char b[4] = { static_cast<unsigned char>(v), static_cast<unsigned char>(v >> 8),
    static_cast<unsigned char>(v >> 16), static_cast<unsigned char>(v >> 24) };
  out.insert(out.end(), b, b + 4);
}
void putFloat(std::vector<unsigned char>& out, float f)
{
  uint32_t u;
  std::memcpy(&u, &f, 4);
  putLe32(out, u);
}
void putString(std::vector<unsigned char>& out, const std::string& s)
{
  out.insert(out.end(), s.begin(), s.end());
  out.push_back(0);
}
// An attribute as the header stores it: name, type, size, value.
std::vector<unsigned char> attribute(const std::string& name, const char* type, const std::vector<unsigned char>& value)
{
  std::vector<unsigned char> a;
  putString(a, name);
  putString(a, type);
  putLe32(a, static_cast<uint32_t>(value.size()));
  a.insert(a.end(), value.begin(), value.end());
  return a;
}

// libdeflate's level for zip blocks: level 1 on a blurred 1024 x 1024 RGB
// frame 72 ms for 2% more bytes than OpenEXR's zlib (212 ms), level 4 98 ms
// for as many, level 6 122 ms for 0.6% fewer (Benchmarks.md, "OpenEXR
// through libdeflate"). A float frame's low mantissa bits hardly compress
// at any level, and a sequence with EXR outputs waits on the write.
constexpr int kExrDeflateLevel = 1;
} // namespace

bool exrAttributeBeyondEnd(const unsigned char* data, size_t size, ExrAttributeSize& found)
{
  if (size < 8 || le32(data) != kMagic)
    return false;
  const bool multipart = (le32(data + 4) & kMultipart) != 0;
  const unsigned char* p = data + 8;
  const unsigned char* end = data + size;
  // One header (every part's, in a multipart file, where an empty header
  // ends the list): attributes up to a 0 byte. A name longer than the
  // specification's 255 stops the walk: OpenEXR rejects it.
  while (p < end && *p != 0)
  {
    while (p < end && *p != 0)
    {
      std::string name, type;
      if (!readName(p, end, 255, name) || !readName(p, end, 255, type) || end - p < 4)
        return false;
      const int32_t bytes = le32s(p);
      p += 4;
      if (bytes < 0 || end - p < bytes)
      {
        found = { name, bytes, static_cast<size_t>(end - p) };
        return true;
      }
      p += bytes;
    }
    if (p == end || !multipart)
      return false;
    ++p; // the header's closing 0
  }
  return false;
}

bool scanExr(const unsigned char* data, size_t size, ExrLayout& layout)
{
  layout = ExrLayout();
  if (size < 8 || le32(data) != kMagic)
    return false;
  const uint32_t version = le32(data + 4);
  if ((version & 0xff) != kVersion || (version & ~uint32_t(0xff) & ~kLongNames) != 0)
    return false;
  const size_t nameLimit = (version & kLongNames) ? 255 : 31;
  const unsigned char* p = data + 8;
  const unsigned char* end = data + size;
  bool haveChannels = false, haveCompression = false, haveWindow = false;
  while (true)
  {
    if (p >= end)
      return false;
    if (*p == 0)
    {
      ++p;
      break;
    }
    std::string name, type;
    if (!readName(p, end, nameLimit, name) || !readName(p, end, nameLimit, type) || end - p < 4)
      return false;
    const int32_t bytes = le32s(p);
    p += 4;
    if (bytes < 0 || end - p < bytes)
      return false;
    const unsigned char* value = p;
    p += bytes;
    if (name == "channels")
    {
      if (type != "chlist" || !parseChannels(value, value + bytes, nameLimit, layout.channels))
        return false;
      haveChannels = true;
    }
    else if (name == "compression")
    {
      if (type != "compression" || bytes != 1)
        return false;
      layout.compression = value[0];
      haveCompression = true;
    }
    else if (name == "dataWindow")
    {
      if (type != "box2i" || bytes != 16)
        return false;
      layout.xMin = le32s(value);
      layout.yMin = le32s(value + 4);
      layout.xMax = le32s(value + 8);
      layout.yMax = le32s(value + 12);
      haveWindow = true;
    }
    else if (name == "tiles")
      return false;
    else if (name == "type")
    {
      if (std::string(reinterpret_cast<const char*>(value), static_cast<size_t>(bytes)) != "scanlineimage")
        return false;
    }
  }
  if (!haveChannels || !haveCompression || !haveWindow || layout.channels.empty())
    return false;
  if (layout.compression != 0 && layout.compression != 2 && layout.compression != 3)
    return false;
  if (layout.xMax < layout.xMin || layout.yMax < layout.yMin)
    return false;
  layout.width = int64_t(layout.xMax) - layout.xMin + 1;
  layout.height = int64_t(layout.yMax) - layout.yMin + 1;
  layout.linesPerChunk = layout.compression == 3 ? 16 : 1;
  for (const auto& c : layout.channels)
    layout.bytesPerLine += sampleBytes(c.type);
  layout.bytesPerLine *= static_cast<size_t>(layout.width);
  const uint64_t chunks = (static_cast<uint64_t>(layout.height) + layout.linesPerChunk - 1) / layout.linesPerChunk;
  // The offset table and each chunk's 8-byte head lie inside the file.
  if (chunks > (static_cast<uint64_t>(end - p)) / 8)
    return false;
  layout.chunks.resize(chunks);
  for (uint64_t i = 0; i < chunks; ++i)
  {
    const uint64_t offset = le64(p + 8 * i);
    if (offset < static_cast<uint64_t>(p - data) + 8 * chunks || offset > size - 8)
      return false;
    layout.chunks[i] = offset;
  }
  return true;
}

bool decodeExr(const unsigned char* data, size_t size, const ExrLayout& layout, const std::vector<float*>& planes)
{
  if (planes.size() != layout.channels.size())
    return false;
  DeflateDecompressor d;
  std::vector<unsigned char> inflated, lines;
  const size_t W = static_cast<size_t>(layout.width);
  for (size_t i = 0; i < layout.chunks.size(); ++i)
  {
    const unsigned char* chunk = data + layout.chunks[i];
    const int64_t y0 = int64_t(layout.yMin) + int64_t(i) * layout.linesPerChunk;
    const int64_t count = std::min<int64_t>(layout.linesPerChunk, int64_t(layout.yMax) - y0 + 1);
    const size_t expected = static_cast<size_t>(count) * layout.bytesPerLine;
    const int32_t packed = le32s(chunk + 4);
    if (le32s(chunk) != y0 || packed < 0 || static_cast<uint64_t>(packed) > size - layout.chunks[i] - 8)
      return false;
    const unsigned char* stored = chunk + 8;
    const unsigned char* raw = stored;
    // A block that would not shrink is stored as it is.
    if (static_cast<size_t>(packed) != expected)
    {
      if (layout.compression == 0 || static_cast<size_t>(packed) > expected)
        return false;
      if (!d)
        d.reset(libdeflate_alloc_decompressor());
      if (!d)
        throw std::bad_alloc();
      inflated.resize(expected);
      lines.resize(expected);
      // Exactly the block's bytes make exactly its lines (a damaged size
      // shows as a stream that ends early or does not end).
      size_t used = 0;
      if (libdeflate_zlib_decompress_ex(d.get(), stored, static_cast<size_t>(packed), inflated.data(), expected,
            &used, nullptr) != LIBDEFLATE_SUCCESS ||
        used != static_cast<size_t>(packed))
        return false;
      unpredict(inflated.data(), expected, lines.data());
      raw = lines.data();
    }
    for (int64_t l = 0; l < count; ++l)
    {
      const size_t row = static_cast<size_t>(y0 + l - layout.yMin) * W;
      for (size_t c = 0; c < layout.channels.size(); ++c)
      {
        float* out = planes[c] + row;
        switch (layout.channels[c].type)
        {
          case ExrLayout::Sample::Float:
            std::memcpy(out, raw, 4 * W); // little-endian, as the host
            raw += 4 * W;
            break;
          case ExrLayout::Sample::Half:
            for (size_t x = 0; x < W; ++x, raw += 2)
              out[x] = imath_half_to_float(static_cast<imath_half_bits_t>(raw[0] | (raw[1] << 8)));
            break;
          case ExrLayout::Sample::Uint:
            for (size_t x = 0; x < W; ++x, raw += 4)
              out[x] = static_cast<float>(le32(raw));
            break;
        }
      }
    }
  }
  return true;
}

bool isReservedExrAttribute(const std::string& name)
{
  static const char* const kReserved[] = { "channels", "compression", "dataWindow", "displayWindow", "lineOrder",
    "pixelAspectRatio", "screenWindowCenter", "screenWindowWidth", "tiles", "type", "name", "version",
    "chunkCount", "maxSamplesPerPixel" };
  for (const char* r : kReserved)
    if (name == r)
      return true;
  return false;
}

std::vector<unsigned char> encodeExr(int width, int height, int compression, std::vector<ExrPlane> planes,
  const std::vector<std::pair<std::string, std::string>>& text)
{
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("an empty image");
  if (compression != 0 && compression != 2 && compression != 3)
    throw std::invalid_argument("compression " + std::to_string(compression) + " is not none, zips or zip");
  if (planes.empty())
    throw std::invalid_argument("no channels");
  std::sort(planes.begin(), planes.end(), [](const ExrPlane& a, const ExrPlane& b) { return a.name < b.name; });
  bool longNames = false;
  for (size_t c = 0; c < planes.size(); ++c)
  {
    if (planes[c].name.empty() || planes[c].name.size() > 255 || (c > 0 && planes[c].name == planes[c - 1].name))
      throw std::invalid_argument("channel name '" + planes[c].name + "' empty, too long or given twice");
    longNames = longNames || planes[c].name.size() > 31;
  }
  for (const auto& [k, v] : text)
  {
    if (k.empty() || k.size() > 255 || isReservedExrAttribute(k))
      throw std::invalid_argument("attribute name '" + k + "' empty, too long or reserved");
    if (v.size() > size_t(INT32_MAX))
      throw std::invalid_argument("attribute '" + k + "' too long");
    longNames = longNames || k.size() > 31;
  }
  std::vector<unsigned char> out;
  putLe32(out, kMagic);
  putLe32(out, kVersion | (longNames ? kLongNames : 0));
  // The header's attributes, in the order OpenEXR writes them (by name).
  std::vector<std::pair<std::string, std::vector<unsigned char>>> attributes;
  std::vector<unsigned char> v;
  for (const auto& p : planes)
  {
    putString(v, p.name);
    putLe32(v, 2); // float
    putLe32(v, 0); // pLinear, then reserved
    putLe32(v, 1); // x and y sampling
    putLe32(v, 1);
  }
  v.push_back(0);
  attributes.emplace_back("channels", attribute("channels", "chlist", v));
  attributes.emplace_back("compression",
    attribute("compression", "compression", { static_cast<unsigned char>(compression) }));
  v.clear();
  for (uint32_t c : { 0u, 0u, static_cast<uint32_t>(width - 1), static_cast<uint32_t>(height - 1) })
    putLe32(v, c);
  attributes.emplace_back("dataWindow", attribute("dataWindow", "box2i", v));
  attributes.emplace_back("displayWindow", attribute("displayWindow", "box2i", v));
  attributes.emplace_back("lineOrder", attribute("lineOrder", "lineOrder", { 0 })); // increasing y
  v.clear();
  putFloat(v, 1.0f);
  attributes.emplace_back("pixelAspectRatio", attribute("pixelAspectRatio", "float", v));
  attributes.emplace_back("screenWindowWidth", attribute("screenWindowWidth", "float", v));
  v.clear();
  putFloat(v, 0.0f);
  putFloat(v, 0.0f);
  attributes.emplace_back("screenWindowCenter", attribute("screenWindowCenter", "v2f", v));
  for (const auto& [k, value] : text)
    attributes.emplace_back(k, attribute(k, "string", std::vector<unsigned char>(value.begin(), value.end())));
  // A name given twice keeps its last value, as OpenEXR's header does.
  std::stable_sort(attributes.begin(), attributes.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (size_t i = 0; i < attributes.size(); ++i)
    if (i + 1 == attributes.size() || attributes[i + 1].first != attributes[i].first)
      out.insert(out.end(), attributes[i].second.begin(), attributes[i].second.end());
  out.push_back(0);

  const size_t W = static_cast<size_t>(width), lineBytes = 4 * W * planes.size();
  const int lines = compression == 3 ? 16 : 1;
  const size_t chunks = (static_cast<size_t>(height) + lines - 1) / lines;
  if (lineBytes * lines > size_t(INT32_MAX))
    throw std::invalid_argument("lines too long for one block");
  const size_t table = out.size();
  out.resize(out.size() + 8 * chunks);
  DeflateCompressor z;
  if (compression != 0)
  {
    z.reset(libdeflate_alloc_compressor(kExrDeflateLevel));
    if (!z)
      throw std::bad_alloc();
  }
  std::vector<unsigned char> raw(lineBytes * lines), split(raw.size()), packed;
  if (z)
    packed.resize(libdeflate_zlib_compress_bound(z.get(), raw.size()));
  for (size_t i = 0; i < chunks; ++i)
  {
    const size_t y0 = i * lines, count = std::min<size_t>(lines, static_cast<size_t>(height) - y0);
    const size_t n = count * lineBytes;
    unsigned char* r = raw.data();
    for (size_t l = 0; l < count; ++l)
      for (const auto& p : planes)
      {
        std::memcpy(r, p.samples + (y0 + l) * W, 4 * W);
        r += 4 * W;
      }
    const unsigned char* block = raw.data();
    size_t blockBytes = n;
    if (z)
    {
      predict(raw.data(), n, split.data());
      const size_t zBytes = libdeflate_zlib_compress(z.get(), split.data(), n, packed.data(), packed.size());
      // Stored as it is unless it shrinks, as OpenEXR does.
      if (zBytes > 0 && zBytes < n)
      {
        block = packed.data();
        blockBytes = zBytes;
      }
    }
    const uint64_t offset = out.size();
    for (int b = 0; b < 8; ++b)
      out[table + 8 * i + b] = static_cast<unsigned char>(offset >> (8 * b));
    putLe32(out, static_cast<uint32_t>(y0));
    putLe32(out, static_cast<uint32_t>(blockBytes));
    out.insert(out.end(), block, block + blockBytes);
  }
  return out;
}
} // namespace lenssim
