#pragma once
// `lenssim sweep STUDY.json --out DIR`: a study's jobs on N local workers or
// under MPI (Documentation/Studies.md), and `lenssim sweep-task`, the
// process that runs one of its tasks.
#include <CLI/CLI.hpp>

#include <string>

namespace lenssim
{
void addSweepCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
