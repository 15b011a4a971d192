// ExrCodec against OpenEXR as the independent reference: what OpenEXR
// writes with no, zips and zip compression, in both line orders, with half,
// float and uint channels, any data window, blocks compressed and blocks
// stored, it reads sample for sample as OpenEXR reads it; the kinds it
// leaves to OpenEXR it declines; damage makes it decline, or (where the
// damage is in samples stored as they are) read what OpenEXR reads; what
// it writes OpenEXR reads as written, attributes and all, about as small.
#include "ExrCodec.h"

#include "TestLenses.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <ImfTiledOutputFile.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <random>

using namespace lenssim;

namespace
{
using Bytes = std::vector<unsigned char>;

Bytes fileBytes(const std::string& path)
{
  std::ifstream f(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

void writeBytes(const std::string& path, const Bytes& b)
{
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// The channels of the files written here, sorted by name as the file
// stores them, one of each sample type and two floats.
struct Spec
{
  const char* name;
  Imf::PixelType type;
};
const Spec kChannels[] = { { "A", Imf::HALF }, { "B", Imf::FLOAT }, { "G", Imf::UINT }, { "R", Imf::FLOAT },
  { "Z", Imf::HALF } };

// Samples of one channel as stored (uint32 words; halves in the low 16
// bits): the top rows smooth (their blocks compress), the rest random bits
// (blocks that do not shrink are stored as they are), finite or not.
std::vector<uint32_t> samples(Imf::PixelType type, size_t w, size_t h, std::mt19937& rng)
{
  std::vector<uint32_t> s(w * h);
  for (size_t y = 0; y < h; ++y)
    for (size_t x = 0; x < w; ++x)
    {
      uint32_t v;
      if (y < h / 2)
      {
        const float f = 0.25f + 0.01f * static_cast<float>(x) + 0.003f * static_cast<float>(y);
        if (type == Imf::FLOAT)
          std::memcpy(&v, &f, 4);
        else if (type == Imf::HALF)
          v = half(f).bits();
        else
          v = static_cast<uint32_t>(x * 7 + y);
      }
      else
        v = type == Imf::HALF ? rng() & 0xffff : rng();
      s[y * w + x] = v;
    }
  return s;
}

// Writes `path` with OpenEXR: the kChannels over a w x h data window at
// (x0, y0).
void writeWithOpenExr(const std::string& path, int w, int h, int x0, int y0, Imf::Compression compression,
  Imf::LineOrder order, std::mt19937& rng)
{
  Imf::Header header(Imath::Box2i({ 0, 0 }, { 63, 63 }), Imath::Box2i({ x0, y0 }, { x0 + w - 1, y0 + h - 1 }));
  header.compression() = compression;
  header.lineOrder() = order;
  std::vector<std::vector<uint32_t>> planes;
  Imf::FrameBuffer fb;
  for (const auto& c : kChannels)
  {
    header.channels().insert(c.name, Imf::Channel(c.type));
    planes.push_back(samples(c.type, static_cast<size_t>(w), static_cast<size_t>(h), rng));
    // Every sample in a 4-byte word: a half is the word's first two bytes
    // (little-endian), the rest skipped by the stride.
    char* base = reinterpret_cast<char*>(planes.back().data()) -
      (static_cast<ptrdiff_t>(x0) + static_cast<ptrdiff_t>(y0) * w) * 4;
    fb.insert(c.name, Imf::Slice(c.type, base, 4, 4 * static_cast<size_t>(w)));
  }
  Imf::OutputFile file(path.c_str(), header);
  file.setFrameBuffer(fb);
  file.writePixels(h);
}

// OpenEXR's reading as float planes, in the file's channel order.
std::vector<std::vector<float>> readWithOpenExr(const std::string& path)
{
  Imf::InputFile file(path.c_str());
  const Imath::Box2i dw = file.header().dataWindow();
  const ptrdiff_t w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
  std::vector<std::vector<float>> planes;
  Imf::FrameBuffer fb;
  for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it)
  {
    planes.emplace_back(static_cast<size_t>(w * h));
    char* base = reinterpret_cast<char*>(planes.back().data()) - (dw.min.x + dw.min.y * w) * 4;
    fb.insert(it.name(), Imf::Slice(Imf::FLOAT, base, 4, 4 * static_cast<size_t>(w)));
  }
  file.setFrameBuffer(fb);
  file.readPixels(dw.min.y, dw.max.y);
  return planes;
}

// ExrCodec's reading; false where it declines or finds damage.
bool readWithCodec(const Bytes& bytes, std::vector<std::vector<float>>& planes, ExrLayout* layoutOut = nullptr)
{
  ExrLayout layout;
  if (!scanExr(bytes.data(), bytes.size(), layout))
    return false;
  if (layout.width * layout.height > (1 << 20))
    return false; // a damaged size: not allocated here
  planes.assign(layout.channels.size(), std::vector<float>(static_cast<size_t>(layout.width * layout.height)));
  std::vector<float*> out;
  for (auto& p : planes)
    out.push_back(p.data());
  if (layoutOut)
    *layoutOut = layout;
  return decodeExr(bytes.data(), bytes.size(), layout, out);
}

// A 40 x 64 zip file as OpenEXR writes it (four blocks: two smooth, two
// random), and its layout; the layout is empty if the codec declined it.
Bytes zipFile(const test::TempDir& dir, std::mt19937& rng, ExrLayout& layout)
{
  const std::string path = dir.str("zip.exr");
  writeWithOpenExr(path, 40, 64, 0, 0, Imf::ZIP_COMPRESSION, Imf::INCREASING_Y, rng);
  const Bytes bytes = fileBytes(path);
  if (!scanExr(bytes.data(), bytes.size(), layout))
    layout = ExrLayout();
  return bytes;
}

// Bit for bit.
bool samePlanes(const std::vector<std::vector<float>>& a, const std::vector<std::vector<float>>& b)
{
  if (a.size() != b.size())
    return false;
  for (size_t c = 0; c < a.size(); ++c)
    if (a[c].size() != b[c].size() || std::memcmp(a[c].data(), b[c].data(), 4 * a[c].size()) != 0)
      return false;
  return true;
}
// Two 8 x 8 scanline parts ("part0", "part1"), one float channel Y of 0.5.
void writeTwoParts(const std::string& path)
{
  std::vector<float> px(64, 0.5f);
  std::vector<Imf::Header> headers(2, Imf::Header(8, 8));
  for (int i = 0; i < 2; ++i)
  {
    headers[i].setName("part" + std::to_string(i));
    headers[i].setType(Imf::SCANLINEIMAGE);
    headers[i].channels().insert("Y", Imf::Channel(Imf::FLOAT));
  }
  Imf::MultiPartOutputFile file(path.c_str(), headers.data(), 2);
  for (int i = 0; i < 2; ++i)
  {
    Imf::OutputPart part(file, i);
    Imf::FrameBuffer fb;
    fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data()), 4, 32));
    part.setFrameBuffer(fb);
    part.writePixels(8);
  }
}
} // namespace

TEST(ExrCodec, ReadsWhatOpenExrWritesAsOpenExrReadsIt)
{
  test::TempDir dir;
  std::mt19937 rng(7);
  int files = 0;
  for (Imf::Compression compression : { Imf::NO_COMPRESSION, Imf::ZIPS_COMPRESSION, Imf::ZIP_COMPRESSION })
    for (Imf::LineOrder order : { Imf::INCREASING_Y, Imf::DECREASING_Y })
      // Sizes below one block, not a whole number of 16-line blocks, and
      // data windows off the origin (negative too).
      for (auto [w, h, x0, y0] : { std::array<int, 4>{ 1, 1, 0, 0 }, { 17, 33, 0, 0 }, { 40, 64, -3, 5 },
             { 5, 50, 2, -20 } })
      {
        const std::string path = dir.str("f" + std::to_string(files++) + ".exr");
        writeWithOpenExr(path, w, h, x0, y0, compression, order, rng);
        const Bytes bytes = fileBytes(path);
        std::vector<std::vector<float>> codec;
        ExrLayout layout;
        ASSERT_TRUE(readWithCodec(bytes, codec, &layout)) << path;
        EXPECT_EQ(layout.width, w);
        EXPECT_EQ(layout.height, h);
        EXPECT_EQ(layout.xMin, x0);
        EXPECT_EQ(layout.yMin, y0);
        ASSERT_EQ(layout.channels.size(), std::size(kChannels));
        for (size_t c = 0; c < layout.channels.size(); ++c)
        {
          EXPECT_EQ(layout.channels[c].name, kChannels[c].name);
          EXPECT_EQ(static_cast<int>(layout.channels[c].type), static_cast<int>(kChannels[c].type));
        }
        EXPECT_TRUE(samePlanes(codec, readWithOpenExr(path))) << path;
      }
}

TEST(ExrCodec, BlocksCompressedAndBlocksStoredBothOccur)
{
  // The test above reads both kinds only if OpenEXR wrote both: a zip
  // file's smooth top blocks shrink, its random bottom ones do not.
  test::TempDir dir;
  std::mt19937 rng(3);
  ExrLayout layout;
  const Bytes bytes = zipFile(dir, rng, layout);
  ASSERT_EQ(layout.chunks.size(), 4u);
  int stored = 0, compressed = 0;
  for (uint64_t offset : layout.chunks)
  {
    int32_t packed;
    std::memcpy(&packed, bytes.data() + offset + 4, 4);
    (static_cast<size_t>(packed) == 16 * layout.bytesPerLine ? stored : compressed)++;
  }
  EXPECT_EQ(stored, 2);
  EXPECT_EQ(compressed, 2);
}

TEST(ExrCodec, DeclinesWhatItLeavesToOpenExr)
{
  test::TempDir dir;
  std::mt19937 rng(11);
  Bytes bytes;
  ExrLayout layout;
  for (Imf::Compression c : { Imf::RLE_COMPRESSION, Imf::PIZ_COMPRESSION, Imf::PXR24_COMPRESSION,
         Imf::B44_COMPRESSION, Imf::DWAA_COMPRESSION })
  {
    writeWithOpenExr(dir.str("c.exr"), 8, 8, 0, 0, c, Imf::INCREASING_Y, rng);
    bytes = fileBytes(dir.str("c.exr"));
    EXPECT_FALSE(scanExr(bytes.data(), bytes.size(), layout)) << c;
  }
  std::vector<float> px(64, 0.5f);
  {
    // Tiled.
    Imf::Header header(8, 8);
    header.setTileDescription(Imf::TileDescription(4, 4));
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    Imf::TiledOutputFile file(dir.str("t.exr").c_str(), header);
    Imf::FrameBuffer fb;
    fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data()), 4, 32));
    file.setFrameBuffer(fb);
    file.writeTiles(0, 1, 0, 1);
  }
  bytes = fileBytes(dir.str("t.exr"));
  EXPECT_FALSE(scanExr(bytes.data(), bytes.size(), layout));
  writeTwoParts(dir.str("m.exr")); // two parts
  bytes = fileBytes(dir.str("m.exr"));
  EXPECT_FALSE(scanExr(bytes.data(), bytes.size(), layout));
  {
    // A subsampled channel.
    Imf::Header header(8, 8);
    header.channels().insert("C", Imf::Channel(Imf::FLOAT, 2, 2));
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(dir.str("s.exr").c_str(), header);
    Imf::FrameBuffer fb;
    fb.insert("C", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data()), 4, 32, 2, 2));
    fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data()), 4, 32));
    file.setFrameBuffer(fb);
    file.writePixels(8);
  }
  bytes = fileBytes(dir.str("s.exr"));
  EXPECT_FALSE(scanExr(bytes.data(), bytes.size(), layout));
  // Not OpenEXR at all, and nothing.
  bytes = { 'v', '/', '1', 1, 2, 0, 0, 0 };
  EXPECT_FALSE(scanExr(bytes.data(), bytes.size(), layout));
  EXPECT_FALSE(scanExr(bytes.data(), 0, layout));
}

// A header attribute whose size runs past the file's end (or is negative),
// in a one-part file and in a later part of a multipart one, is found with
// its name and sizes; intact files, and every cut of one, give either
// nothing or an attribute that truly overruns the cut.
TEST(ExrCodec, AnAttributeRunningPastTheEndIsFound)
{
  test::TempDir dir;
  std::mt19937 rng(3);
  writeWithOpenExr(dir.str("ok.exr"), 8, 8, 0, 0, Imf::ZIP_COMPRESSION, Imf::INCREASING_Y, rng);
  const Bytes ok = fileBytes(dir.str("ok.exr"));
  ExrAttributeSize found;
  EXPECT_FALSE(exrAttributeBeyondEnd(ok.data(), ok.size(), found));
  // The first attribute: its name, its type, then its size.
  const size_t nameEnd = std::find(ok.begin() + 8, ok.end(), 0) - ok.begin();
  const size_t typeEnd = std::find(ok.begin() + static_cast<ptrdiff_t>(nameEnd) + 1, ok.end(), 0) - ok.begin();
  const std::string firstName(ok.begin() + 8, ok.begin() + static_cast<ptrdiff_t>(nameEnd));
  const size_t sizeAt = typeEnd + 1;
  for (int32_t stated : { int32_t(0x73736513), int32_t(ok.size()), int32_t(-1) })
  {
    Bytes bad = ok;
    std::memcpy(bad.data() + sizeAt, &stated, 4);
    found = {};
    ASSERT_TRUE(exrAttributeBeyondEnd(bad.data(), bad.size(), found)) << stated;
    EXPECT_EQ(found.name, firstName);
    EXPECT_EQ(found.stated, stated);
    EXPECT_EQ(found.left, ok.size() - sizeAt - 4);
  }
  int overruns = 0;
  for (size_t keep = 0; keep < ok.size(); ++keep)
    if (exrAttributeBeyondEnd(ok.data(), keep, found))
    {
      ++overruns;
      EXPECT_TRUE(found.stated < 0 || static_cast<size_t>(found.stated) > found.left) << keep;
    }
  EXPECT_GT(overruns, 0); // cuts inside an attribute's value
  // Two parts: the second header's name attribute made too long.
  writeTwoParts(dir.str("m.exr"));
  Bytes multi = fileBytes(dir.str("m.exr"));
  EXPECT_FALSE(exrAttributeBeyondEnd(multi.data(), multi.size(), found));
  const std::string key("name\0string\0", 12);
  const auto first = std::search(multi.begin(), multi.end(), key.begin(), key.end());
  ASSERT_NE(first, multi.end());
  const auto second = std::search(first + 1, multi.end(), key.begin(), key.end());
  ASSERT_NE(second, multi.end());
  const int32_t stated = 1 << 30;
  std::memcpy(&*(second + 12), &stated, 4);
  ASSERT_TRUE(exrAttributeBeyondEnd(multi.data(), multi.size(), found));
  EXPECT_EQ(found.name, "name");
  EXPECT_EQ(found.stated, stated);
  // Not OpenEXR: nothing.
  const Bytes png = { 0x89, 'P', 'N', 'G', 13, 10, 26, 10 };
  EXPECT_FALSE(exrAttributeBeyondEnd(png.data(), png.size(), found));
}

TEST(ExrCodec, DamageMakesItDeclineOrReadWhatOpenExrReads)
{
  test::TempDir dir;
  std::mt19937 rng(5);
  ExrLayout layout;
  const Bytes ok = zipFile(dir, rng, layout);
  ASSERT_FALSE(layout.chunks.empty());
  const size_t firstChunk = layout.chunks[0];
  std::vector<std::vector<float>> planes;
  // Cut anywhere: never read.
  for (size_t keep = 0; keep < ok.size(); keep += 97)
  {
    const Bytes cut(ok.begin(), ok.begin() + static_cast<ptrdiff_t>(keep));
    EXPECT_FALSE(readWithCodec(cut, planes)) << keep;
  }
  // A byte changed in a block's line number or size: declined. In a
  // compressed block's stream (the first block, smooth): declined, or (a
  // bit the code does not depend on, such as the length of an unused code
  // in a Huffman table) the very same samples, as the stream's checksum
  // then proves.
  std::vector<std::vector<float>> good;
  ASSERT_TRUE(readWithCodec(ok, good));
  int32_t packed;
  std::memcpy(&packed, ok.data() + firstChunk + 4, 4);
  ASSERT_LT(static_cast<size_t>(packed), 16 * layout.bytesPerLine);
  int declined = 0;
  for (size_t at : { firstChunk, firstChunk + 4, firstChunk + 8 + 2, firstChunk + 8 + packed / 3,
         firstChunk + 8 + packed / 2, firstChunk + 8 + packed - 2 })
  {
    Bytes bad = ok;
    bad[at] ^= 0x10;
    if (readWithCodec(bad, planes))
      EXPECT_TRUE(at >= firstChunk + 8 && samePlanes(planes, good)) << at - firstChunk << " of " << packed;
    else
      ++declined;
  }
  EXPECT_GE(declined, 4);
  // A byte changed anywhere after the header (the offsets, the blocks): the
  // codec declines, or reads exactly what OpenEXR reads from that file (in
  // a stored block the changed byte is a changed sample for both).
  const std::string badPath = dir.str("bad.exr");
  int read = 0;
  const size_t headerEnd = firstChunk - 8 * layout.chunks.size();
  for (int trial = 0; trial < 300; ++trial)
  {
    Bytes bad = ok;
    const size_t at = headerEnd + rng() % (ok.size() - headerEnd);
    bad[at] = static_cast<unsigned char>(bad[at] ^ (1 + rng() % 255));
    if (!readWithCodec(bad, planes))
      continue;
    ++read;
    writeBytes(badPath, bad);
    EXPECT_TRUE(samePlanes(planes, readWithOpenExr(badPath))) << "byte " << at;
  }
  EXPECT_GT(read, 50); // half the file is stored blocks
}

TEST(ExrCodec, WhatItWritesOpenExrReadsAsWritten)
{
  test::TempDir dir;
  std::mt19937 rng(13);
  int files = 0;
  for (int compression : { 0, 2, 3 })
    for (auto [w, h] : { std::array<int, 2>{ 1, 1 }, { 17, 33 }, { 40, 64 } })
    {
      // Three planes, named out of order; smooth on top, random bits below.
      const char* names[] = { "R", "B", "depth.Z" };
      std::vector<std::vector<uint32_t>> bits;
      std::vector<ExrPlane> planes;
      for (const char* n : names)
      {
        bits.push_back(samples(Imf::FLOAT, static_cast<size_t>(w), static_cast<size_t>(h), rng));
        planes.push_back({ n, reinterpret_cast<const float*>(bits.back().data()) });
      }
      const std::string longName(40, 'k'); // beyond 31 bytes: the long-names flag
      const std::vector<std::pair<std::string, std::string>> text = { { "Software", "lenssim test" },
        { longName, "x" }, { "empty", "" } };
      const Bytes bytes = encodeExr(w, h, compression, planes, text);
      const std::string path = dir.str("w" + std::to_string(files++) + ".exr");
      writeBytes(path, bytes);

      Imf::InputFile file(path.c_str());
      const Imf::Header& header = file.header();
      EXPECT_EQ(static_cast<int>(header.compression()), compression);
      EXPECT_EQ(header.dataWindow(), Imath::Box2i({ 0, 0 }, { w - 1, h - 1 }));
      EXPECT_EQ(header.displayWindow(), header.dataWindow());
      EXPECT_EQ(header.lineOrder(), Imf::INCREASING_Y);
      EXPECT_EQ(header.pixelAspectRatio(), 1.0f);
      for (const auto& [k, v] : text)
      {
        const auto* a = header.findTypedAttribute<Imf::StringAttribute>(k.c_str());
        ASSERT_NE(a, nullptr) << k;
        EXPECT_EQ(a->value(), v);
      }
      std::vector<std::string> stored;
      for (auto it = header.channels().begin(); it != header.channels().end(); ++it)
      {
        stored.push_back(it.name());
        EXPECT_EQ(it.channel().type, Imf::FLOAT);
      }
      EXPECT_EQ(stored, (std::vector<std::string>{ "B", "R", "depth.Z" }));
      // OpenEXR's samples, in sorted order: B, R, depth.Z = planes 1, 0, 2.
      const auto back = readWithOpenExr(path);
      ASSERT_EQ(back.size(), 3u);
      for (auto [file, given] : { std::array<size_t, 2>{ 0, 1 }, { 1, 0 }, { 2, 2 } })
        EXPECT_EQ(std::memcmp(back[file].data(), bits[given].data(), 4 * bits[given].size()), 0)
          << path << " channel " << file;
      std::vector<std::vector<float>> codec;
      ASSERT_TRUE(readWithCodec(bytes, codec)) << path;
      EXPECT_TRUE(samePlanes(codec, back));
    }
}

TEST(ExrCodec, ZipShrinksWhatOpenExrShrinksAsMuch)
{
  // A smooth float image (a depth map's kind): zip shrinks it, to within a
  // tenth of what OpenEXR's own zip writes.
  test::TempDir dir;
  const int w = 256, h = 128;
  std::vector<float> depth(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      depth[static_cast<size_t>(y) * w + x] = 0.4f + 0.002f * static_cast<float>(x) + 0.0001f * static_cast<float>(y * y);
  const Bytes ours = encodeExr(w, h, 3, { { "Y", depth.data() } }, {});
  Imf::Header header(w, h);
  header.compression() = Imf::ZIP_COMPRESSION;
  header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
  {
    Imf::OutputFile file(dir.str("ref.exr").c_str(), header);
    Imf::FrameBuffer fb;
    fb.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(depth.data()), 4, 4 * w));
    file.setFrameBuffer(fb);
    file.writePixels(h);
  }
  const size_t theirs = fileBytes(dir.str("ref.exr")).size();
  EXPECT_LT(ours.size(), depth.size() * 4 / 2);
  EXPECT_LT(static_cast<double>(ours.size()), 1.1 * static_cast<double>(theirs)) << theirs;
}

TEST(ExrCodec, EncodingRejectsWhatBreaksItsRules)
{
  const float one = 1.0f;
  EXPECT_THROW(encodeExr(0, 1, 3, { { "Y", &one } }, {}), std::invalid_argument);
  EXPECT_THROW(encodeExr(1, 1, 1, { { "Y", &one } }, {}), std::invalid_argument); // rle: OpenEXR's
  EXPECT_THROW(encodeExr(1, 1, 3, {}, {}), std::invalid_argument);
  EXPECT_THROW(encodeExr(1, 1, 3, { { "Y", &one }, { "Y", &one } }, {}), std::invalid_argument);
  EXPECT_THROW(encodeExr(1, 1, 3, { { "", &one } }, {}), std::invalid_argument);
  EXPECT_THROW(encodeExr(1, 1, 3, { { "Y", &one } }, { { "channels", "x" } }), std::invalid_argument);
  EXPECT_THROW(encodeExr(1, 1, 3, { { "Y", &one } }, { { "", "x" } }), std::invalid_argument);
  EXPECT_NO_THROW(encodeExr(1, 1, 3, { { "Y", &one } }, { { "channel", "x" } }));
}
