#pragma once
#include <CLI/CLI.hpp>

namespace lenssim
{
// `lenssim make-lens PRESET [options] --out DIR`
void addMakeLensCommand(CLI::App& app, int& exitCode);
} // namespace lenssim
