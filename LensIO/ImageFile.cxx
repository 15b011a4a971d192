#include "ImageFile.h"

#include "AtomicFile.h"
#include "LensError.h"
#include "MemoryLimit.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <filesystem>
#include <memory>

namespace lenssim
{
namespace fs = std::filesystem;

PlanarImage readImageFile(const std::string& path, ImageFileInfo* info)
{
  std::error_code ec;
  if (!fs::exists(path, ec))
  {
    throw LensError(path + ": file not found");
  }
  if (fs::is_directory(path, ec))
  {
    throw LensError(path + ": is a folder, expected an image file");
  }
  auto in = OIIO::ImageInput::open(path);
  if (!in)
  {
    std::string why = OIIO::geterror();
    throw LensError(path + ": not a readable image (" + (why.empty() ? "unknown format" : why) + ")");
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
  {
    throw LensError(path + ": image header declares an empty image (" + std::to_string(spec.width) +
      " x " + std::to_string(spec.height) + ", " + std::to_string(spec.nchannels) + " channels)");
  }
  if (spec.width > kMaxImageDimension || spec.height > kMaxImageDimension || spec.depth > 1)
  {
    throw LensError(path + ": image header declares " + std::to_string(spec.width) + " x " +
      std::to_string(spec.height) + " x " + std::to_string(spec.depth) +
      " samples; the limit is " + std::to_string(kMaxImageDimension) + " per side and depth 1");
  }
  if (spec.nchannels > 64)
  {
    throw LensError(path + ": image header declares " + std::to_string(spec.nchannels) +
      " channels; expected at most 4");
  }
  const int w = spec.width, h = spec.height, c = spec.nchannels;
  // Read interleaved, then kept planar: twice the pixels as floats.
  checkMemory(2.0 * w * h * c * sizeof(float), path + ": reading a " + std::to_string(w) + " x " + std::to_string(h) +
    " x " + std::to_string(c) + " image");
  std::vector<float> interleaved(static_cast<size_t>(w) * h * c);
  if (!in->read_image(0, 0, 0, c, OIIO::TypeDesc::FLOAT, interleaved.data()))
  {
    std::string why = in->geterror();
    throw LensError(path + ": could not read the pixels (" + (why.empty() ? "truncated or corrupt" : why) + ")");
  }
  if (info)
  {
    info->format = in->format_name();
    info->bitsPerSample = static_cast<int>(spec.format.size() * 8);
    info->isFloat = spec.format.is_floating_point();
    info->channelNames = spec.channelnames;
    info->alphaChannel = spec.alpha_channel;
  }
  in->close();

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

void writeImageFile(const std::string& path, const PlanarImage& image,
  const std::vector<std::string>& channelNames, const std::map<std::string, std::string>& attributes)
{
  if (image.width <= 0 || image.height <= 0 || image.channels <= 0)
  {
    throw LensError(path + ": refusing to write an empty image");
  }
  std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(path);
  if (!out)
  {
    throw LensError(path + ": no image format for this file name (" + OIIO::geterror() + ")");
  }
  const std::string fmt = out->format_name();
  const bool floatFormat = fmt == "openexr" || fmt == "tiff" || fmt == "fits" || fmt == "hdr";
  OIIO::ImageSpec spec(image.width, image.height, image.channels,
    floatFormat ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  if (static_cast<int>(channelNames.size()) == image.channels)
  {
    spec.channelnames = channelNames;
  }
  if (fmt == "openexr" || fmt == "tiff")
  {
    spec.attribute("compression", "zip");
  }
  // OpenImageIO stamps OpenEXR files with the time of writing (capDate)
  // unless told otherwise: without it the same lens or frame writes the same
  // bytes, which a study's reruns and its workers rely on.
  if (fmt == "openexr")
  {
    spec.attribute("DateTime", "");
  }
  // zlib level 3, not libpng's 6: a 1024 x 1024 blurred frame encodes in
  // 0.043 s instead of 0.095 s for 22% more bytes (Benchmarks.md).
  if (fmt == "png")
  {
    spec.attribute("png:compressionLevel", 3);
  }
  for (const auto& [key, value] : attributes)
  {
    spec.attribute(key, value);
  }

  std::vector<float> interleaved(image.planeSize() * image.channels);
  for (int ch = 0; ch < image.channels; ++ch)
  {
    const float* src = image.channel(ch);
    for (size_t i = 0; i < image.planeSize(); ++i)
    {
      interleaved[i * image.channels + ch] = src[i];
    }
  }

  AtomicFile target(path);
  if (!out->open(target.temporaryPath(), spec))
  {
    throw LensError(path + ": cannot open for writing (" + out->geterror() + ")");
  }
  if (!out->write_image(OIIO::TypeDesc::FLOAT, interleaved.data()) || !out->close())
  {
    throw LensError(path + ": writing failed (" + out->geterror() + ")");
  }
  target.commit();
}

} // namespace lenssim
