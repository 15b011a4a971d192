// libFuzzer: the lens manifest parser must answer any bytes with a result or
// a LensError, never a crash, a hang or undefined behaviour.
#include "LensError.h"
#include "LensManifest.h"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
  const std::string text(reinterpret_cast<const char*>(data), size);
  try
  {
    std::vector<std::string> warnings;
    lenssim::LensModel m = lenssim::parseLensManifest(text, "fuzz/lens.json", &warnings);
    // A parsed manifest must describe a consistent grid.
    if (m.files.size() != m.nodeCount())
      __builtin_trap();
    (void)lenssim::lensManifestJson(m).dump();
  }
  catch (const lenssim::LensError&)
  {
  }
  return 0;
}
