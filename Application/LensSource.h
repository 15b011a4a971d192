#pragma once
// Where the command line's LENS comes from: "builtin:NAME", or the path of a
// lens.json or of the folder that holds one.
#include "LensModel.h"

#include <string>
#include <vector>

namespace lenssim
{
// Names accepted after "builtin:", and a line about each.
std::vector<std::string> builtinLensNames();
std::string builtinLensSummary(const std::string& name);
// Where built-in lenses are cached: $LENSSIM_CACHE_DIR, else
// $XDG_CACHE_HOME/lenssim, else ~/.cache/lenssim. Entries are keyed by the
// generator's version and parameters.
std::string lensCacheFolder();
// Loads LENS; warnings from the loader are appended to `warnings`.
LensModel loadLens(const std::string& spec, std::vector<std::string>* warnings);
} // namespace lenssim
