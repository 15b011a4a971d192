#include "LensSource.h"

#include "LensError.h"
#include "LensManifest.h"

namespace lenssim
{
std::vector<std::string> builtinLensNames()
{
  // Filled by the lens generator (make-lens presets); none in this build.
  return {};
}

LensModel loadLens(const std::string& spec, std::vector<std::string>* warnings)
{
  const std::string prefix = "builtin:";
  if (spec.compare(0, prefix.size(), prefix) == 0)
  {
    const std::string name = spec.substr(prefix.size());
    std::string known;
    for (const auto& n : builtinLensNames())
    {
      known += (known.empty() ? "" : ", ") + n;
    }
    throw LensError("LENS '" + spec + "': no built-in lens named '" + name + "' (built-in lenses: " +
      (known.empty() ? std::string("none in this build") : known) + ")");
  }
  return loadLensModel(spec, warnings);
}
} // namespace lenssim
