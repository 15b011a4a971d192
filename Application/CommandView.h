#pragma once
#include <CLI/CLI.hpp>

#include <string>

namespace lenssim
{
// `lenssim view [options]`: the interactive window (needs an X display).
void addViewCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
