#pragma once
#include "Simulator.h"

#include <CLI/CLI.hpp>

#include <string>

namespace lenssim
{
struct RenderRequest
{
  SimulatorOptions sim;
  std::string out = "lenssim-out";
  std::string eye, look, size;
  int frames = 1; // more: a camera pan of that many frames, median stage times reported
  std::string path;  // a head path file (HeadPath.h): numbered frames and a video
  int fps = 25;
  std::string pathImage = "blurred"; // what the path's frames show: blurred | distorted
};

// Options shared by render and view (scene, lens, size, camera, method).
void addSimulatorOptions(CLI::App* cmd, RenderRequest& r);
// Parses --size, --eye, --look into the simulator options.
void finishSimulatorOptions(RenderRequest& r);
// Renders headless and writes the outputs into r.out; returns the summary line.
std::string runRender(RenderRequest r, const std::string& commandLine);

void addRenderCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
