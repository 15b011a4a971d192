#pragma once
// OpenEXR's scan-line container with libdeflate for the zip blocks, for the
// files lenssim reads and writes most: a sequence's depth frames and its
// own outputs (one part, scan lines, no, zips or zip compression,
// full-resolution half, float or uint channels). OpenEXR 3.1, Debian 12's,
// deflates and inflates each block with zlib, several times slower than
// libdeflate (Benchmarks.md, "OpenEXR through libdeflate"). Reading: every
// other file, and any this finds damaged, goes to OpenEXR (ImageFormats.cxx),
// which then reads it or says what is wrong: the fast path never names an
// error itself (but see exrAttributeBeyondEnd, which readExr asks first). Writing: float channels with no, zips or zip compression
// come here, the other compressions go to OpenEXR. Internal to LensIO.
// Plain C++; the samples are little-endian, as on every host lenssim builds
// for (x86-64, AArch64).
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace lenssim
{
// A flat scan-line OpenEXR file's header and where its chunks lie, from
// scanExr.
struct ExrLayout
{
  enum class Sample
  {
    Uint = 0,
    Half = 1,
    Float = 2
  };
  struct Channel
  {
    std::string name;
    Sample type = Sample::Float;
  };
  // The data window, inclusive, as the file states it.
  int32_t xMin = 0, yMin = 0, xMax = -1, yMax = -1;
  int64_t width = 0, height = 0;
  int compression = 0;  // 0 none, 2 zips, 3 zip (OpenEXR's codes)
  int linesPerChunk = 1; // 1 for none and zips, 16 for zip
  // In the file's order, which is the order of the samples in each line
  // (the specification's: sorted by name).
  std::vector<Channel> channels;
  size_t bytesPerLine = 0; // all channels of one line, as stored
  // The chunks' offsets into the file, in increasing y.
  std::vector<uint64_t> chunks;
};

// A header attribute (of any part) whose size is negative or runs past the
// file's end: the file is damaged or cut short. OpenEXR 3.1 allocates and
// fills what such a size states, up to 2 GB, before it finds the file
// short (a 625-byte file from the image fuzzer took over 10 s under the
// sanitizers), so readExr names it first. False where the walk finds no
// such attribute or stops (a name without its end, a short size field):
// the rest is OpenEXR's to read or reject.
struct ExrAttributeSize
{
  std::string name;
  int32_t stated = 0; // bytes, as the file states them
  size_t left = 0;    // bytes of the file after the size field
};
bool exrAttributeBeyondEnd(const unsigned char* data, size_t size, ExrAttributeSize& found);

// Parses the header and the chunk offsets of a whole file in memory. True
// when the file is one decodeExr reads: version 2, one part, scan lines,
// none / zips / zip compression, every channel sampled 1 x 1, channel names
// sorted and distinct, a data window within int32, every chunk offset
// inside the file. False otherwise (nothing thrown): the file is OpenEXR's
// to read or reject. It allocates nothing in proportion to the claimed
// image: check the size (checkImageHeader) before decodeExr.
bool scanExr(const unsigned char* data, size_t size, ExrLayout& layout);

// Decodes every chunk into `planes` (one per layout channel, in the
// layout's order, each width * height floats, row y - yMin at (y - yMin) *
// width): float samples as stored, half samples widened exactly, uint
// samples converted as OpenEXR converts them to float. False when a chunk
// is damaged: its line number is not the one its offset stands for, its
// size is not what its lines hold, its zlib stream is damaged, inflates to
// more or fewer bytes than its lines hold or ends before or after the
// block's last byte.
bool decodeExr(const unsigned char* data, size_t size, const ExrLayout& layout, const std::vector<float*>& planes);

// The attributes encodeExr writes itself (and OpenEXR's other reserved
// names: tiles, type, name, version, chunkCount, ...): a string attribute
// cannot take one of these names.
bool isReservedExrAttribute(const std::string& name);

// One float channel of an image to encode.
struct ExrPlane
{
  std::string name;
  const float* samples; // width * height, rows top to bottom
};

// A whole OpenEXR file as OpenEXR writes it from the same header: one part,
// scan lines in increasing y, data and display window (0, 0) to (width - 1,
// height - 1), pixel aspect 1, screen window (0, 0) and 1, the planes as
// float channels, `compression` 0 (none), 2 (zips) or 3 (zip, libdeflate at
// the level Benchmarks.md chose; a block that would not shrink stored as it
// is), and
// `text` as string attributes. The planes' names must be distinct and not
// empty, given in any order (the file stores them sorted); the attributes'
// names neither empty nor reserved, at most 255 bytes. Throws
// std::invalid_argument for what breaks these rules, std::bad_alloc.
std::vector<unsigned char> encodeExr(int width, int height, int compression, std::vector<ExrPlane> planes,
  const std::vector<std::pair<std::string, std::string>>& text);
} // namespace lenssim
