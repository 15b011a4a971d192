#pragma once
#include <CLI/CLI.hpp>

#include <string>

namespace lenssim
{
// `lenssim bench [--lens ...] [--sizes 256,512,1024] [--quick] [--out DIR]`
void addBenchCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
