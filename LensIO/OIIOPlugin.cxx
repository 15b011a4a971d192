// The OpenImageIO module (OIIOModule.h): the only code that links
// OpenImageIO. Loaded by lenssim on first use.
#include "OIIOModule.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <memory>

namespace
{
struct Handle
{
  std::unique_ptr<OIIO::Filesystem::IOMemReader> memory;
  std::unique_ptr<OIIO::ImageInput> in;
};

void* openImage(const char* path, const unsigned char* data, size_t size, std::string* error)
{
  auto h = std::make_unique<Handle>();
  if (data)
  {
    h->memory = std::make_unique<OIIO::Filesystem::IOMemReader>(data, size);
    h->in = OIIO::ImageInput::open(path, nullptr, h->memory.get());
  }
  else
    h->in = OIIO::ImageInput::open(path);
  if (!h->in)
  {
    *error = OIIO::geterror();
    return nullptr;
  }
  return h.release();
}

void specOf(void* handle, lenssim::OIIOSpec* s)
{
  const OIIO::ImageSpec& spec = static_cast<Handle*>(handle)->in->spec();
  s->width = spec.width;
  s->height = spec.height;
  s->depth = spec.depth;
  s->channels = spec.nchannels;
  s->format = static_cast<Handle*>(handle)->in->format_name();
  s->bitsPerSample = static_cast<int>(spec.format.size() * 8);
  s->isFloat = spec.format.is_floating_point();
  s->channelNames = spec.channelnames;
  s->alphaChannel = spec.alpha_channel;
}

bool readPixels(void* handle, bool eightBit, void* pixels, std::string* error)
{
  OIIO::ImageInput& in = *static_cast<Handle*>(handle)->in;
  if (!in.read_image(0, 0, 0, in.spec().nchannels, eightBit ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT, pixels))
  {
    *error = in.geterror();
    return false;
  }
  return true;
}

void closeImage(void* handle)
{
  auto* h = static_cast<Handle*>(handle);
  if (h->in)
    h->in->close();
  delete h;
}

bool writeImage(const char* path, const char* temporaryPath, int width, int height, int channels,
  const float* interleaved, const std::vector<std::string>* names,
  const std::vector<std::pair<std::string, std::string>>* attributes, std::string* error)
{
  std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(path);
  if (!out)
  {
    *error = "no image format for this file name (" + OIIO::geterror() + ")";
    return false;
  }
  const std::string fmt = out->format_name();
  const bool floatFormat = fmt == "openexr" || fmt == "tiff" || fmt == "fits" || fmt == "hdr";
  OIIO::ImageSpec spec(width, height, channels, floatFormat ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  if (static_cast<int>(names->size()) == channels)
    spec.channelnames = *names;
  if (fmt == "tiff")
    spec.attribute("compression", "zip");
  for (const auto& [key, value] : *attributes)
    spec.attribute(key, value);
  if (!out->open(temporaryPath, spec))
  {
    *error = "cannot open for writing (" + out->geterror() + ")";
    return false;
  }
  if (!out->write_image(OIIO::TypeDesc::FLOAT, interleaved) || !out->close())
  {
    *error = "writing failed (" + out->geterror() + ")";
    return false;
  }
  return true;
}

const lenssim::OIIOApi kApi = { lenssim::kOIIOApiLayout, openImage, specOf, readPixels, closeImage, writeImage };
} // namespace

extern "C" __attribute__((visibility("default"))) const lenssim::OIIOApi* lenssim_oiio_api()
{
  return &kApi;
}
