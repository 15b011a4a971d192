#pragma once
// Colour and depth images as the product reads and writes them
// (Documentation/Conventions.md, "Sample encoding"): integer colour samples
// are sRGB, decoded on read and encoded on write; float samples are linear;
// depth is always linear.
#include "ImageFile.h"

#include <array>
#include <map>
#include <string>

namespace lenssim
{
struct ColorImageInfo
{
  bool srgb = false;       // integer samples, decoded from sRGB
  bool alphaDropped = false;
  int bitsPerSample = 32;
  int fileChannels = 0;
};

double srgbToLinear(double v);
double linearToSrgb(double v);
// What an 8-bit sRGB output stores for a linear value, as a float (code /
// 255): exactly round(255 linearToSrgb(v)) / 255, by table (no pow per sample).
float encodeSrgb8(float v);
// encodeSrgb8 of every sample, in place.
void encodeSrgb8InPlace(float* v, size_t n);
// The 8-bit codes themselves, round(255 linearToSrgb(v)), of n samples.
void encodeSrgb8Codes(const float* v, size_t n, uint8_t* codes);
// Decodes sRGB samples in place: v = srgbToLinear(v), exactly, with the pow
// taken once per 8-bit code where a sample is code / 255 as a float (what an
// 8-bit file or frame buffer gives), the formula otherwise.
void decodeSrgbInPlace(float* v, size_t n);
// srgbToLinear(k / 255.0) for every 8-bit code k (VTK's unsigned char
// frames): made once.
const std::array<float, 256>& srgb8ToLinear();

// Reads a colour image into linear light: 1 (grey) or 3 (RGB) channels; an
// alpha channel is dropped (and said so in `info`); 2 channels are grey +
// alpha. Throws LensError naming the file.
PlanarImage readColorImage(const std::string& path, ColorImageInfo* info = nullptr);

// Reads a one-channel depth map (metres, linear). Throws LensError.
PlanarImage readDepthImage(const std::string& path);

// Writes linear colour by extension: .exr and .tif/.tiff as float32 linear,
// others (.png, .jpg) 8-bit sRGB. Write-then-rename.
void writeColorImage(const std::string& path, const PlanarImage& linear,
  const std::map<std::string, std::string>& metadata = {});

// True if the file format for this path stores linear floats.
bool isLinearFloatFormat(const std::string& path);
} // namespace lenssim
