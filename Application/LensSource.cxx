#include "LensSource.h"

#include "LensError.h"
#include "LensGenerator.h"
#include "LensManifest.h"
#include "LensSimVersion.h"

#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <sstream>

namespace lenssim
{
namespace fs = std::filesystem;
namespace
{
struct Builtin
{
  const char* name;
  const char* summary;
  std::function<LensGeneratorOptions()> options;
};

const std::vector<Builtin>& builtins()
{
  static const std::vector<Builtin> list = {
    { "progressive", "progressive lens, add 2 D, 60-year-old wearer (the default lens)",
      [] { return LensGeneratorOptions{}; } },
    { "paper", "the paper's test lens: 5 D error at 5 m, perfect vision at 1 m",
      [] {
        LensGeneratorOptions o;
        o.preset = LensPreset::Paper;
        return o;
      } },
    { "single-vision", "corrected -3 D myope in single-vision distance glasses, 60 years old",
      [] {
        LensGeneratorOptions o;
        o.preset = LensPreset::SingleVision;
        o.eyeRx = { -3, 0, 180 };
        return o;
      } },
    { "eye", "the eye alone, emmetropic, 60 years old",
      [] {
        LensGeneratorOptions o;
        o.preset = LensPreset::Eye;
        return o;
      } },
  };
  return list;
}

// The cache key: generator version and every option that shapes the model.
std::string cacheKey(const std::string& name, const LensGeneratorOptions& o)
{
  std::ostringstream s;
  s << LENSSIM_VERSION << "|" << name << "|" << lensPresetName(o.preset) << "|" << o.rightEye << "|"
    << o.eyeRx.sphere << "," << o.eyeRx.cylinder << "," << o.eyeRx.axisDeg << "|" << o.pupilMm << "|"
    << o.wavelengthsNm.size() << "|" << o.accommodationD << "|" << o.pitchArcmin << "|" << o.psfSize << "|"
    << o.addD << "|" << o.corridorMm << "|" << o.insetMm << "|" << progressiveStyleName(o.design) << "|surface-2-deviation|" << o.paperErrorD << "|" << o.paperNearM;
  if (o.fixationM)
    s << "|fixation " << std::setprecision(17) << *o.fixationM; // only then: the plain entries keep their keys
  std::ostringstream hex;
  hex << std::hex << std::setw(16) << std::setfill('0') << std::hash<std::string>{}(s.str());
  return name + "-" + hex.str();
}
} // namespace

std::string lensCacheFolder()
{
  if (const char* d = std::getenv("LENSSIM_CACHE_DIR"); d && *d)
    return d;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x)
    return (fs::path(x) / "lenssim").string();
  if (const char* h = std::getenv("HOME"); h && *h)
    return (fs::path(h) / ".cache" / "lenssim").string();
  return (fs::temp_directory_path() / "lenssim-cache").string();
}

std::vector<std::string> builtinLensNames()
{
  std::vector<std::string> names;
  for (const auto& b : builtins())
    names.push_back(b.name);
  return names;
}

std::string builtinLensSummary(const std::string& name)
{
  for (const auto& b : builtins())
    if (name == b.name)
      return b.summary;
  return {};
}

LensModel loadLens(const std::string& spec, std::vector<std::string>* warnings)
{
  return loadLens(spec, warnings, BuiltinVariant{});
}

LensModel loadLens(const std::string& spec, std::vector<std::string>* warnings, const BuiltinVariant& variant)
{
  const std::string prefix = "builtin:";
  const bool plain = variant.rightEye && !variant.fixationM;
  if (spec.compare(0, prefix.size(), prefix) != 0)
  {
    if (!plain)
      throw LensError("LENS '" + spec + "': a lens file's PSFs are what they are; for another eye or a fixed focus "
        "make it so: lenssim make-lens ... --eye left|right --focus fixed:METRES");
    return loadLensModel(spec, warnings);
  }
  const std::string name = spec.substr(prefix.size());
  for (const auto& b : builtins())
  {
    if (name != b.name)
      continue;
    LensGeneratorOptions o = b.options();
    o.rightEye = variant.rightEye;
    if (variant.fixationM)
      o.fixationM = variant.fixationM;
    const fs::path folder = fs::path(lensCacheFolder()) / cacheKey(name, o);
    std::error_code ec;
    if (fs::exists(folder / "lens.json", ec))
    {
      try
      {
        return loadLensModel(folder.string(), warnings);
      }
      catch (const LensError&)
      {
        // A damaged cache entry is rebuilt below.
      }
    }
    LensModel m = generateLens(o, warnings);
    m.name = name;
    if (!plain)
    {
      std::ostringstream v;
      v << std::setprecision(3) << " (" << (variant.rightEye ? "right" : "left") << " eye";
      if (variant.fixationM)
        v << ", focused at " << *variant.fixationM << " m";
      m.name += v.str() + ")";
    }
    try
    {
      fs::create_directories(folder.parent_path(), ec);
      saveLensModel(m, folder.string());
    }
    catch (const LensError& e)
    {
      if (warnings)
        warnings->push_back(std::string("cannot cache built-in lens '") + name + "': " + e.what());
    }
    return m;
  }
  std::string known;
  for (const auto& n : builtinLensNames())
    known += (known.empty() ? "" : ", ") + n;
  throw LensError("LENS '" + spec + "': no built-in lens named '" + name + "' (built-in lenses: " + known + ")");
}
} // namespace lenssim
