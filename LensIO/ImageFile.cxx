#include "ImageFile.h"

#include "AtomicFile.h"
#include "ImageFormats.h"
#include "LensError.h"
#include "MemoryLimit.h"
#include "OIIOModule.h"

#include <algorithm>
#include <filesystem>
#include <memory>
#include <stdexcept>

namespace lenssim
{
namespace fs = std::filesystem;

void checkImageHeader(const std::string& path, int w, int h, int depth, int c)
{
  if (w <= 0 || h <= 0 || c <= 0)
  {
    throw LensError(path + ": image header declares an empty image (" + std::to_string(w) + " x " +
      std::to_string(h) + ", " + std::to_string(c) + " channels)");
  }
  if (w > kMaxImageDimension || h > kMaxImageDimension || depth > 1)
  {
    throw LensError(path + ": image header declares " + std::to_string(w) + " x " + std::to_string(h) + " x " +
      std::to_string(depth) + " samples; the limit is " + std::to_string(kMaxImageDimension) +
      " per side and depth 1");
  }
  if (c > 64)
  {
    throw LensError(path + ": image header declares " + std::to_string(c) + " channels; expected at most 4");
  }
  // Read, then kept planar: twice the pixels as floats.
  checkMemory(2.0 * w * h * c * sizeof(float), path + ": reading a " + std::to_string(w) + " x " + std::to_string(h) +
    " x " + std::to_string(c) + " image");
}

namespace
{
// readImageFile's, with an 8-bit PNG's code values or without (nullptr).
PlanarImage readImageFileWith(const std::string& path, ImageFileInfo* info, const std::array<float, 256>* codeValues)
{
  if (info)
    info->codeValuesApplied = false;
  std::error_code ec;
  if (!fs::exists(path, ec))
  {
    throw LensError(path + ": file not found");
  }
  if (fs::is_directory(path, ec))
  {
    throw LensError(path + ": is a folder, expected an image file");
  }
  switch (imageFormatOfFile(path))
  {
    case ImageFormat::PNG:
      return readPng(path, info, codeValues);
    case ImageFormat::OpenEXR:
      return readExr(path, info);
    case ImageFormat::Other:
      break;
  }
  const OIIOApi& oiio = oiioModule(path + ": this image format");
  std::string why;
  void* in = oiio.open(path.c_str(), nullptr, 0, &why);
  if (!in)
  {
    throw LensError(path + ": not a readable image (" + (why.empty() ? "unknown format" : why) + ")");
  }
  const OIIOInput closer{ oiio, in };
  OIIOSpec spec;
  oiio.spec(in, &spec);
  checkImageHeader(path, spec.width, spec.height, spec.depth, spec.channels);
  const int w = spec.width, h = spec.height, c = spec.channels;
  std::vector<float> interleaved(static_cast<size_t>(w) * h * c);
  if (!oiio.read(in, false, interleaved.data(), &why))
  {
    throw LensError(path + ": could not read the pixels (" + (why.empty() ? "truncated or corrupt" : why) + ")");
  }
  if (info)
  {
    info->format = spec.format;
    info->bitsPerSample = spec.bitsPerSample;
    info->isFloat = spec.isFloat;
    info->channelNames = spec.channelNames;
    info->alphaChannel = spec.alphaChannel;
  }

  PlanarImage img(w, h, c);
  for (int ch = 0; ch < c; ++ch)
  {
    float* dst = img.channel(ch);
    for (size_t i = 0; i < img.planeSize(); ++i)
    {
      dst[i] = interleaved[i * c + ch];
    }
  }
  return img;
}
} // namespace

PlanarImage readImageFile(const std::string& path, ImageFileInfo* info)
{
  return readImageFileWith(path, info, nullptr);
}

PlanarImage readImageFile(const std::string& path, ImageFileInfo* info, const std::array<float, 256>& codeValues)
{
  if (!info)
    throw std::invalid_argument("readImageFile with code values needs the info");
  return readImageFileWith(path, info, &codeValues);
}

void writeImageFile(const std::string& path, const PlanarImage& image,
  const std::vector<std::string>& channelNames, const std::map<std::string, std::string>& attributes)
{
  if (image.width <= 0 || image.height <= 0 || image.channels <= 0)
  {
    throw LensError(path + ": refusing to write an empty image");
  }
  const ImageFormat format = imageFormatOfName(path);
  const OIIOApi* oiio = format == ImageFormat::Other ? &oiioModule(path + ": writing this image format") : nullptr;
  AtomicFile target(path);
  if (format == ImageFormat::PNG)
    writePng(path, target.temporaryPath(), image, attributes);
  else if (format == ImageFormat::OpenEXR)
    writeExr(path, target.temporaryPath(), image, channelNames, attributes);
  else
  {
    std::vector<float> interleaved(image.planeSize() * image.channels);
    for (int ch = 0; ch < image.channels; ++ch)
    {
      const float* src = image.channel(ch);
      for (size_t i = 0; i < image.planeSize(); ++i)
      {
        interleaved[i * image.channels + ch] = src[i];
      }
    }
    const std::vector<std::pair<std::string, std::string>> attrs(attributes.begin(), attributes.end());
    std::string why;
    if (!oiio->write(path.c_str(), target.temporaryPath().c_str(), image.width, image.height, image.channels,
          interleaved.data(), &channelNames, &attrs, &why))
    {
      throw LensError(path + ": " + why);
    }
  }
  target.commit();
}

void writePngSamples(const std::string& path, const unsigned char* samples, int width, int height, int channels,
  const std::map<std::string, std::string>& attributes)
{
  if (width <= 0 || height <= 0 || channels <= 0)
    throw LensError(path + ": refusing to write an empty image");
  AtomicFile target(path);
  writePngCodes(path, target.temporaryPath(), samples, width, height, channels, attributes);
  target.commit();
}

} // namespace lenssim
