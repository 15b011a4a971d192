#pragma once
#include <CLI/CLI.hpp>

#include <string>

namespace lenssim
{
// What `lenssim apply` takes (the command line's options, one for one).
struct ApplyRequest
{
  std::string lens = "builtin:progressive";
  std::string color, depth, out;
  double fovH = 0;
  std::string method = "auto", mode = "gather", psfScale = "local", depthKind = "distance";
  int rank = 8;
  double eps = 1e-4;
  int threads = 0;
  bool distortion = true; // warp through the lens's deviation map first (format version 2)
  double displayWidthMm = 0; // shown this wide, apply says where to sit
};

// Runs one apply job and returns its summary line. Throws LensError.
std::string runApply(const ApplyRequest& request, const std::string& commandLine);

// `lenssim apply --lens LENS --color IMAGE --depth DEPTH --fov-h DEG --out OUT ...`
void addApplyCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
