// libFuzzer: the image loaders (lenssim's PNG and OpenEXR readers, chosen by
// the file's first bytes, and OpenImageIO's module for the rest; then the PSF
// checks) on any file contents. The bytes go to a temporary file, since the
// readers read files; the extension comes from the first byte so that every
// OpenImageIO reader gets tried.
#include "ColorImage.h"
#include "LensError.h"
#include "LensModel.h"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
  if (size < 1)
    return 0;
  static const char* exts[] = { ".exr", ".png", ".tif", ".fits", ".hdr", ".jpg", ".bmp", ".pnm" };
  const std::string path = "/tmp/lenssim-fuzz-" + std::to_string(getpid()) + exts[data[0] % 8];
  if (FILE* f = std::fopen(path.c_str(), "wb"))
  {
    std::fwrite(data + 1, 1, size - 1, f);
    std::fclose(f);
  }
  try
  {
    lenssim::PlanarImage img = lenssim::readImageFile(path);
    if (img.channels == 1 || img.channels == 3)
    {
      lenssim::PSFImage psf(std::move(img));
      lenssim::checkAndNormalisePSF(psf, "fuzz");
    }
  }
  catch (const lenssim::LensError&)
  {
  }
  try
  {
    (void)lenssim::readColorImage(path);
  }
  catch (const lenssim::LensError&)
  {
  }
  std::remove(path.c_str());
  return 0;
}
