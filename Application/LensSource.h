#pragma once
// Where the command line's LENS comes from: "builtin:NAME", or the path of a
// lens.json or of the folder that holds one.
#include "LensModel.h"

#include <string>
#include <vector>

namespace lenssim
{
// Names accepted after "builtin:".
std::vector<std::string> builtinLensNames();
// Loads LENS; warnings from the loader are appended to `warnings`.
LensModel loadLens(const std::string& spec, std::vector<std::string>* warnings);
} // namespace lenssim
