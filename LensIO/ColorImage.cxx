#include "ColorImage.h"

#include "LensError.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

namespace lenssim
{
double srgbToLinear(double v)
{
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

double linearToSrgb(double v)
{
  v = std::clamp(v, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

bool isLinearFloatFormat(const std::string& path)
{
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".exr" || ext == ".tif" || ext == ".tiff" || ext == ".hdr" || ext == ".fits";
}

PlanarImage readColorImage(const std::string& path, ColorImageInfo* info)
{
  ImageFileInfo fi;
  PlanarImage img = readImageFile(path, &fi);
  ColorImageInfo ci;
  ci.fileChannels = img.channels;
  ci.bitsPerSample = fi.bitsPerSample;
  int keep = img.channels;
  if (img.channels == 2 || img.channels == 4)
  {
    keep = img.channels - 1;
    ci.alphaDropped = true;
  }
  else if (img.channels > 4)
  {
    throw LensError(path + ": " + std::to_string(img.channels) +
      " channels; a colour image has 1 (grey), 3 (RGB) or 4 (RGBA)");
  }
  PlanarImage out(img.width, img.height, keep);
  std::copy(img.data.begin(), img.data.begin() + out.data.size(), out.data.begin());
  ci.srgb = !fi.isFloat;
  for (float& v : out.data)
  {
    if (!std::isfinite(v) || v < 0.0f)
    {
      const size_t i = static_cast<size_t>(&v - out.data.data());
      const size_t px = i % out.planeSize();
      throw LensError(path + ": colour sample at (row " + std::to_string(px / out.width) + ", col " +
        std::to_string(px % out.width) + ") is " + std::to_string(v) +
        "; colour must be finite and non-negative (linear light)");
    }
    if (ci.srgb)
      v = static_cast<float>(srgbToLinear(v));
  }
  if (info)
    *info = ci;
  return out;
}

PlanarImage readDepthImage(const std::string& path)
{
  PlanarImage img = readImageFile(path);
  if (img.channels != 1)
  {
    throw LensError(path + ": a depth map has one channel (metres), found " + std::to_string(img.channels));
  }
  return img;
}

void writeColorImage(const std::string& path, const PlanarImage& linear,
  const std::map<std::string, std::string>& metadata)
{
  const bool floatOut = isLinearFloatFormat(path);
  std::vector<std::string> names;
  if (linear.channels == 1)
    names = { "Y" };
  else if (linear.channels == 3)
    names = { "R", "G", "B" };
  if (floatOut)
  {
    writeImageFile(path, linear, names, metadata);
    return;
  }
  PlanarImage enc = linear;
  for (float& v : enc.data)
    v = static_cast<float>(std::round(linearToSrgb(v) * 255.0) / 255.0);
  std::map<std::string, std::string> md = metadata;
  md["oiio:ColorSpace"] = "sRGB";
  writeImageFile(path, enc, names, md);
}
} // namespace lenssim
