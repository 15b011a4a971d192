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
  double tolerance = 0; // adaptive (and auto): the largest error allowed, relative to the brightest colour
  double eps = 1e-4;    // with a tolerance and no --psf-eps: psfEpsForTolerance
  int threads = 0;
  bool distortion = true; // warp through the lens's deviation map first (format version 2)
  double displayWidthMm = 0; // shown this wide, apply says where to sit
  // Image sequences: --color, --depth and --out as printf patterns with one
  // frame number (%d, %04d), or a list file of color,depth,out lines.
  std::string list;
  bool skipExisting = false;      // frames whose output is there are left alone
  std::string exrCompression;     // "" = zip (the default); none, rle, zips, zip, piz, pxr24, b44, dwaa, dwab
};

// One frame of a sequence: its inputs and output.
struct ApplyFrame
{
  long long number = 0;
  std::string color, depth, out;
};
// The frames a request names: one, those of the patterns (every frame number
// whose colour file exists, in order), or the list file's. Throws LensError
// naming what is missing or inconsistent.
std::vector<ApplyFrame> applyFrames(const ApplyRequest& request);

// Runs one apply job and returns its summary line. Throws LensError.
std::string runApply(const ApplyRequest& request, const std::string& commandLine);

// `lenssim apply --lens LENS --color IMAGE --depth DEPTH --fov-h DEG --out OUT ...`
void addApplyCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
