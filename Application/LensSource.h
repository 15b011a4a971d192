#pragma once
// Where the command line's LENS comes from: "builtin:NAME", or the path of a
// lens.json or of the folder that holds one.
#include "LensModel.h"

#include <optional>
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

// A built-in lens made for one eye of a pair and a fixed focus (the
// accommodation that makes a point at `fixationM` sharp): generated and
// cached like the others. Throws LensError for a lens file (a file's PSFs
// are what they are: make it with `make-lens --eye ... --focus fixed:M`).
struct BuiltinVariant
{
  bool rightEye = true;
  std::optional<double> fixationM;
};
LensModel loadLens(const std::string& spec, std::vector<std::string>* warnings, const BuiltinVariant& variant);
} // namespace lenssim
