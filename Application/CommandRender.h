#pragma once
#include "Simulator.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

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
  bool asRecorded = false; // --path: one frame per row (a recorded session), not sampled at --fps
  // view: a usability-test session
  std::string record, compareLens;
  bool blind = false;
  long long seed = -1; // -1: from the clock, logged
  bool fovGiven = false;
  bool toleranceGiven = false, epsGiven = false;
  bool listCameras = false;
  // Both eyes (Binocular.h): a pair of renders from the two centres of
  // rotation, their lenses, the fixation.
  bool stereo = false;
  double ipdMm = 64;
  std::string lensLeft, lensRight, fixation;
  std::string focus = "best"; // --stereo: best | fixed (the eyes keep the fixation's accommodation)
  double eyeShiftM[3] = { 0, 0, 0 };
  // A calibrated display (DisplayGeometry.h): physical width, pixels
  // (N or WxH), the viewer's distance; 0 / "" when not given.
  double displayWidthMm = 0, viewingDistanceMm = 0;
  std::string displayPx;
  bool fullscreen = false; // view // moves the camera after the scene set it (one eye of a pair) // print the model file's cameras and stop
};

// Options shared by render and view (scene, lens, size, camera, method).
void addSimulatorOptions(CLI::App* cmd, RenderRequest& r);
// The display's line for the summary and its JSON (where to sit, pixel
// angle), and a warning when some of the lens's blur is under half a pixel.
struct DisplayReport
{
  std::string line, warning;
  nlohmann::ordered_json json;
};
DisplayReport displayReport(const RenderRequest& r, const LensModel& lens, double fovHDeg);
// Parses --size, --eye, --look and the display options into the simulator options.
void finishSimulatorOptions(RenderRequest& r);
// --list-cameras: the cameras of the model file, one per line (for stdout).
std::string listSceneCameras(const RenderRequest& r);
// The scene as summary.json records it: name, source, each import's reader,
// time, units, textures found and missing, and the file camera used.
nlohmann::ordered_json sceneSummary(const SceneInfo& scene);
// An adaptive frame as summary.json records it (render and study jobs): the
// tolerance, the bound met, the kernel transform share, the tiles on their
// own basis, and whether the bound is proven for `mode`.
nlohmann::ordered_json adaptiveSummary(const BlurStats& stats, const std::string& mode);
// --ipd-mm, --lens-right, --lens-left (render and view --stereo).
void addPairOptions(CLI::App* cmd, RenderRequest& r);

// An output folder built under a temporary name beside its target and put
// in place whole by commit(); removed if commit() is never reached.
struct StagedFolder
{
  explicit StagedFolder(const std::string& target);
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;
  void commit();
  std::string target, path;
  bool committed = false;
};

// Both eyes: left/ and right/ (each what a one-eye render writes),
// side-by-side.png, anaglyph.png and summary.json into r.out.
std::string runStereoRender(RenderRequest r, const std::string& commandLine);
// --stereo's --ipd-mm: 40 to 80 mm (render's and view's one check).
void checkIpdMm(double ipdMm);
// Renders headless and writes the outputs into r.out; returns the summary line.
std::string runRender(RenderRequest r, const std::string& commandLine);

void addRenderCommand(CLI::App& app, int& exitCode, const std::string& commandLine);
} // namespace lenssim
