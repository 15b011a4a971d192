#pragma once
#include <CLI/CLI.hpp>

#include <string>

namespace lenssim
{
// `lenssim make-lens PRESET [options] --out DIR`
void addMakeLensCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
