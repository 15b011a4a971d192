#pragma once
#include <CLI/CLI.hpp>

namespace lenssim
{
// `lenssim info LENS [--json] [--display W --fov-h DEG ...]`
void addInfoCommand(CLI::App& app, int& exitCode);
} // namespace lenssim
