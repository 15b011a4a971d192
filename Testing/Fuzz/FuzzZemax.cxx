// libFuzzer: the Zemax FFT PSF listing parser, on any bytes.
#include "LensError.h"
#include "ZemaxPSF.h"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try
  {
    (void)lenssim::looksLikeZemaxListing(bytes);
    lenssim::PSFImage p = lenssim::parseZemaxListing(bytes, "fuzz.txt");
    if (p.width % 2 == 0 || p.height % 2 == 0 || p.data.size() != p.planeSize())
      __builtin_trap(); // the centre must be the geometric centre of an odd picture
  }
  catch (const lenssim::LensError&)
  {
  }
  return 0;
}
