#pragma once
// Float images in memory and on disk, through OpenImageIO. Plain C++.
//
// In memory an image is planar and top-down (row 0 = top of the picture, as
// in the file): data[(c * height + row) * width + col]. VTK images are
// bottom-up; the flip happens once, in the VTK adapters.
#include <array>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace lenssim
{
struct PlanarImage
{
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<float> data;

  PlanarImage() = default;
  PlanarImage(int w, int h, int c)
    : width(w), height(h), channels(c), data(static_cast<size_t>(w) * h * c, 0.0f)
  {
  }
  // Gives the image this shape keeping its storage where it can (a frame
  // loop refills the same buffers: fresh ones cost a page fault per 4 KB).
  // The samples are left unspecified: for images every sample of which the
  // caller then writes.
  void reshape(int w, int h, int c)
  {
    width = w;
    height = h;
    channels = c;
    data.resize(static_cast<size_t>(w) * h * c);
  }
  size_t planeSize() const { return static_cast<size_t>(width) * height; }
  float* channel(int c) { return data.data() + c * planeSize(); }
  const float* channel(int c) const { return data.data() + c * planeSize(); }
  float& at(int c, int row, int col) { return channel(c)[static_cast<size_t>(row) * width + col]; }
  float at(int c, int row, int col) const
  {
    return channel(c)[static_cast<size_t>(row) * width + col];
  }
};

struct ImageFileInfo
{
  std::string format;         // OpenImageIO's format name ("openexr", "png", ...)
  int bitsPerSample = 32;     // of the stored samples
  bool isFloat = true;        // stored as floating point
  std::vector<std::string> channelNames;
  int alphaChannel = -1;      // index of an alpha channel, or -1
  bool codeValuesApplied = false; // 8-bit samples came out as codeValues[code] (readImageFile)
};

// Largest width or height accepted from any image file, checked on the header
// before any pixel is read, so a corrupt or hostile header cannot make the
// program allocate gigabytes.
constexpr int kMaxImageDimension = 32768;

// Reads every channel of the first subimage as float (the stored numbers, no
// colour conversion). Throws LensError naming the file on any failure.
PlanarImage readImageFile(const std::string& path, ImageFileInfo* info = nullptr);

// The same, but an 8-bit PNG's samples come out as codeValues[code] instead
// of code / 255, in the pass that widens them (a colour image's sRGB
// decoding: readColorImage). Other files, 16-bit PNGs among them, read as
// above; info->codeValuesApplied (info must be given) says which it was.
PlanarImage readImageFile(const std::string& path, ImageFileInfo* info, const std::array<float, 256>& codeValues);

// Writes an image; format by extension. EXR files are float32 with lossless
// (zip) compression. `attributes` become string metadata. The file is written
// under a temporary name beside the target and renamed, so a reader never
// sees a half-written file. Throws LensError naming the file.
void writeImageFile(const std::string& path, const PlanarImage& image,
  const std::vector<std::string>& channelNames,
  const std::map<std::string, std::string>& attributes = {});

// An image already quantised to 8 bits, `samples` interleaved (height rows
// of width * channels, 1 to 4 channels), written as writeImageFile writes a
// PNG: for writers that hold the codes (writeColorImage), without a float
// copy to quantise again. Throws LensError naming the file.
void writePngSamples(const std::string& path, const unsigned char* samples, int width, int height, int channels,
  const std::map<std::string, std::string>& attributes = {});

} // namespace lenssim
