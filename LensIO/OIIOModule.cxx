#include "OIIOModule.h"

#include "LensError.h"

#include <dlfcn.h>
#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <filesystem>
#include <mutex>

namespace lenssim
{
namespace
{
constexpr const char* kModuleName = "liblenssim_oiio.so";

// Where to look, in order: LENSSIM_OIIO_MODULE, beside the executable, where
// this build put it.
std::vector<std::string> modulePlaces()
{
  std::vector<std::string> places;
  if (const char* env = std::getenv("LENSSIM_OIIO_MODULE"); env && *env)
    places.emplace_back(env);
  char exe[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0)
  {
    exe[n] = '\0';
    places.push_back((std::filesystem::path(exe).parent_path() / kModuleName).string());
  }
#ifdef LENSSIM_OIIO_MODULE_PATH
  places.emplace_back(LENSSIM_OIIO_MODULE_PATH);
#endif
  return places;
}
} // namespace

const OIIOApi& oiioModule(const std::string& purpose)
{
  static std::once_flag once;
  static const OIIOApi* api = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    std::string tried;
    for (const std::string& place : modulePlaces())
    {
      std::error_code ec;
      if (!std::filesystem::exists(place, ec))
      {
        tried += (tried.empty() ? "" : ", ") + place;
        continue;
      }
      // Local: OpenImageIO's 260 libraries resolve among themselves, and
      // the module is never unloaded.
      void* handle = dlopen(place.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!handle)
      {
        failure = place + ": " + dlerror();
        return;
      }
      using Entry = const OIIOApi* (*)();
      auto entry = reinterpret_cast<Entry>(dlsym(handle, "lenssim_oiio_api"));
      const OIIOApi* a = entry ? entry() : nullptr;
      if (!a || a->layout != kOIIOApiLayout)
      {
        failure = place + ": not lenssim's OpenImageIO module of this version";
        return;
      }
      api = a;
      return;
    }
    failure = std::string(kModuleName) + " not found (looked at " + tried + ")";
  });
  if (!api)
    throw LensError(purpose + " needs OpenImageIO, and its module could not be loaded: " + failure +
      " (PNG and OpenEXR files do not need it)");
  return *api;
}
} // namespace lenssim
