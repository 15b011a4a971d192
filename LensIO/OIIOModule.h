#pragma once
// OpenImageIO behind a loadable module (liblenssim_oiio.so), for the image
// formats lenssim does not read itself. Debian's OpenImageIO links about 260
// libraries (OpenCV, OpenVDB, DCMTK, libheif, ...); linked into lenssim,
// resolving their symbols took 0.2 s of every process start (0.26 s of
// 0.27 s: Benchmarks.md). PNG and OpenEXR, the formats lenssim writes and its
// lenses and studies use, go through libpng and OpenEXR directly
// (ImageFormats.h); everything else loads this module on first use. Internal
// to LensIO. Plain C++.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace lenssim
{
// What the module reports of an image before its pixels are read.
struct OIIOSpec
{
  int width = 0, height = 0, depth = 1, channels = 0;
  std::string format;
  int bitsPerSample = 32;
  bool isFloat = true;
  std::vector<std::string> channelNames;
  int alphaChannel = -1;
};

// The module's entry points (errors come back as text; nothing throws
// across the module boundary).
struct OIIOApi
{
  int layout; // kOIIOApiLayout
  // A file (data null) or bytes in memory named `path` (for the reader's choice).
  void* (*open)(const char* path, const unsigned char* data, size_t size, std::string* error);
  void (*spec)(void* handle, OIIOSpec* spec);
  // Interleaved pixels of every channel, as float or as 8-bit.
  bool (*read)(void* handle, bool eightBit, void* pixels, std::string* error);
  void (*close)(void* handle);
  // Writes `path`'s format (by its name) to `temporaryPath`.
  bool (*write)(const char* path, const char* temporaryPath, int width, int height, int channels,
    const float* interleaved, const std::vector<std::string>* channelNames,
    const std::vector<std::pair<std::string, std::string>>* attributes, std::string* error);
};
constexpr int kOIIOApiLayout = 1;

// An image the module opened, closed when this goes.
struct OIIOInput
{
  const OIIOApi& api;
  void* handle;
  ~OIIOInput() { api.close(handle); }
};

// The module, loaded on first use (LENSSIM_OIIO_MODULE, else beside the
// executable, else where the build put it). Throws LensError saying where it
// looked and what `purpose` needed it.
const OIIOApi& oiioModule(const std::string& purpose);
} // namespace lenssim
