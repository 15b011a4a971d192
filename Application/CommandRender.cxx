#include "CommandRender.h"
#include "CommandLine.h"

#include "AtomicFile.h"
#include "DisplayGeometry.h"
#include "PSFMoments.h"
#include "Binocular.h"
#include "LensSource.h"
#include "ColorImage.h"
#include "HeadlessDisplay.h"
#include "LensError.h"
#include "LensManifest.h"
#include "LensSimVersion.h"
#include "HeadPath.h"
#include "PowerMaps.h"
#include "Progress.h"
#include "VideoFile.h"
#include "Views.h"
#include "vtkDepthDependentConvolution.h"

#include <vtkCamera.h>
#include <vtkNew.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include <unistd.h>

namespace lenssim
{
namespace
{
void parseTriple(const std::string& text, const std::string& option, double out[3])
{
  std::stringstream s(text);
  std::string item;
  int n = 0;
  while (std::getline(s, item, ','))
  {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (n >= 3 || item.empty() || *end != '\0' || !std::isfinite(v))
      throw LensError(option + " '" + text + "': expected x,y,z in metres");
    out[n++] = v;
  }
  if (n != 3)
    throw LensError(option + " '" + text + "': expected x,y,z in metres");
}

Json inf2null(double v)
{
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}
} // namespace

nlohmann::ordered_json adaptiveSummary(const BlurStats& stats, const std::string& mode)
{
  return { { "tolerance_rel_max_colour", stats.tolerance }, { "error_bound_rel_max_colour", stats.adaptiveErrorBound },
    { "kernel_transform_share", stats.adaptiveTransformShare }, { "tiles_on_own_basis", stats.adaptiveBasisTiles },
    { "tiles_in_space", stats.adaptiveSpatialTiles }, { "tiles_flat", stats.adaptiveFlatTiles },
    { "tiles_on_colour_axes", stats.adaptiveAxesTiles }, { "colour_axes_flat", stats.adaptiveFlatAxes },
    { "bound", mode == "gather" ? "proven" : mode == "scatter" ? "proven (summed over the tile's nodes)"
                                                               : "measured (layered composites nonlinearly)" } };
}

void addSimulatorOptions(CLI::App* cmd, RenderRequest& r)
{
  cmd->add_option("--scene", r.sim.scene.scene,
    "builtin:NAME (" + builtinSceneList() + "; default optometry: a reading card at 40 cm, a screen\n"
    "at 70 cm, a chart at 5 m; grid: straight lines that show distortion), a scene file (.json, format\n"
    "lenssim-scene, Documentation/SceneFormat.md), or a model file that assimp reads (glTF/GLB, FBX,\n"
    "COLLADA, OBJ+MTL, 3DS, PLY, STL, X, 3MF, OFF, ...; Documentation/Application.md) or a .vtp");
  cmd->add_option("--camera", r.sim.scene.camera,
    "a model file's camera to render from, by name or index (see --list-cameras); --eye/--look override it");
  cmd->add_flag("--list-cameras", r.listCameras, "print the model file's cameras (name, field of view, position) and stop");
  cmd->add_option("--import-timeout", r.sim.scene.importTimeoutS,
       "seconds a model file's import may take before it is stopped (default 120; memory: --max-memory)")
    ->check(numberIn(0.1, 86400.0));
  cmd->add_option("--lens", r.sim.lens, "LENS: builtin:NAME, a lens.json or its folder (default builtin:progressive)");
  cmd->add_option("--size", r.size, "image size WxH in pixels (default 768x768)");
  cmd->add_option_function<double>("--fov-h", [&r](double v) { r.sim.fovH = v; r.fovGiven = true; },
    "horizontal field of view in degrees (default: the scene's or file camera's, else 60)");
  cmd->add_option("--eye", r.eye, "viewpoint x,y,z in metres (the eye's centre of rotation; default the scene's)");
  cmd->add_option("--look", r.look, "point looked at, x,y,z in metres (default the scene's)");
  cmd->add_option("--method", r.sim.method, "auto | direct | fft | lowrank | adaptive (see `lenssim apply --help`)")
    ->check(CLI::IsMember({ "auto", "direct", "fft", "lowrank", "adaptive" }));
  cmd->add_option_function<double>("--tolerance", [&r](double v) { r.sim.tolerance = v; r.toleranceGiven = true; },
       "adaptive: the largest error allowed, relative to the brightest colour, the PSF crop included (e.g. 1e-3;\n"
       "with --method auto it selects adaptive; without --psf-eps, eps = T/60)")
    ->check(numberIn(1e-9, 1.0));
  cmd->add_option("--mode", r.sim.mode, "gather | scatter | layered")->check(CLI::IsMember({ "gather", "scatter", "layered" }));
  cmd->add_option("--rank", r.sim.rank, "lowrank: basis terms (default 8)")->check(wholeNumberIn(1, 100000));
  cmd->add_option_function<double>("--psf-eps", [&r](double v) { r.sim.eps = v; r.epsGiven = true; },
       "fraction of PSF energy the pixel support may drop (default 1e-4; with --tolerance T: T/60)")
    ->check(numberIn(0.0, 0.999999));
  cmd->add_option("--psf-scale", r.sim.psfScale, "local | uniform")->check(CLI::IsMember({ "local", "uniform" }));
  cmd->add_option("--units", r.sim.scene.units,
       "a model file's units: m | cm | mm | in (default: as the file states, else m)")
    ->check(CLI::IsMember({ "m", "cm", "mm", "in" }));
  cmd->add_option("--scale", r.sim.scene.scale, "imported models: metres per model unit (instead of --units)");
  cmd->add_option("--up", r.sim.scene.up,
       "a model file's up axis x|y|z|-x|-y|-z (default: as the file states, else y)")
    ->check(CLI::IsMember({ "x", "y", "z", "-x", "-y", "-z" }));
  cmd->add_option("--display-width-mm", r.displayWidthMm,
       "a calibrated display: the picture's shown width in mm (with --display-px and --viewing-distance-mm:\n"
       "the field of view becomes 2 atan(W / 2D), overriding --fov-h, so the picture subtends the wearer's angles)")
    ->check(numberIn(1.0, 100000.0));
  cmd->add_option("--display-px", r.displayPx, "a calibrated display: its pixels across, N or WxH (sets --size)");
  cmd->add_option("--viewing-distance-mm", r.viewingDistanceMm, "a calibrated display: the viewer's eye to the screen, mm")
    ->check(numberIn(10.0, 100000.0));
  cmd->add_flag("--no-distortion{false}", r.sim.distortion,
    "blur only: do not warp through the lens's deviation map (lens format version 2; a lens without\n"
    "one, such as builtin:paper, never distorts)");
  cmd->add_option("--distance-m", r.sim.scene.distanceM,
       "imported models: distance of their nearest point ahead of the eye (default 1 m)")
    ->check(numberIn(0.05, 1000.0));
}

// "WxH", 16 to 8192 pixels a side; errors name the option and what it takes.
void parseSize(const std::string& text, const std::string& option, const std::string& expected, int& w, int& h)
{
  const auto x = text.find('x');
  // Named strings: strtol's end pointer must not outlive what it points into.
  const std::string ws = x == std::string::npos ? std::string() : text.substr(0, x);
  const std::string hs = x == std::string::npos ? std::string() : text.substr(x + 1);
  char* endW = nullptr;
  char* endH = nullptr;
  const long wl = ws.empty() ? -1 : std::strtol(ws.c_str(), &endW, 10);
  const long hl = hs.empty() ? -1 : std::strtol(hs.c_str(), &endH, 10);
  if (!endW || !endH || *endW != '\0' || *endH != '\0' || wl < 16 || hl < 16 || wl > 8192 || hl > 8192)
    throw LensError(option + " '" + text + "': expected " + expected + ", 16 to 8192 pixels a side");
  w = static_cast<int>(wl);
  h = static_cast<int>(hl);
}

void finishSimulatorOptions(RenderRequest& r)
{
  r.sim.fovGiven = r.fovGiven;
  checkToleranceOptions(r.sim.method, r.toleranceGiven);
  if (r.toleranceGiven && !r.epsGiven)
    r.sim.eps = psfEpsForTolerance(r.sim.tolerance);
  if (!r.size.empty())
    parseSize(r.size, "--size", "WxH", r.sim.width, r.sim.height);
  if (r.displayWidthMm > 0 || r.viewingDistanceMm > 0 || !r.displayPx.empty())
  {
    if (!(r.displayWidthMm > 0 && r.viewingDistanceMm > 0 && !r.displayPx.empty()))
      throw LensError("a calibrated display needs all of --display-width-mm, --display-px and --viewing-distance-mm");
    if (r.fovGiven)
      throw LensError("--fov-h and a calibrated display contradict each other: the display sets the field of view");
    int w = 0, h = 0;
    if (r.displayPx.find('x') != std::string::npos)
      parseSize(r.displayPx, "--display-px", "N or WxH", w, h);
    else
    {
      // N across: the height keeps --size's aspect (square by default).
      char* end = nullptr;
      const long n = std::strtol(r.displayPx.c_str(), &end, 10);
      if (*end != '\0' || n < 16 || n > 8192)
        throw LensError("--display-px '" + r.displayPx + "': expected N or WxH, 16 to 8192 pixels a side");
      w = static_cast<int>(n);
      h = std::clamp(static_cast<int>(std::lround(double(n) * r.sim.height / r.sim.width)), 16, 8192);
    }
    if (!r.size.empty() && (w != r.sim.width || h != r.sim.height))
      throw LensError("--size " + r.size + " and --display-px " + r.displayPx + " contradict each other");
    r.sim.width = w;
    r.sim.height = h;
    r.sim.fovH = calibratedFovHDeg(r.displayWidthMm, r.viewingDistanceMm);
    r.sim.fovGiven = true;
  }
  if (!r.eye.empty())
  {
    parseTriple(r.eye, "--eye", r.sim.eye);
    r.sim.eyeGiven = true;
  }
  if (!r.look.empty())
  {
    parseTriple(r.look, "--look", r.sim.look);
    r.sim.lookGiven = true;
  }
}

DisplayReport displayReport(const RenderRequest& r, const LensModel& lens, double fovHDeg)
{
  DisplayReport d;
  if (!(r.displayWidthMm > 0))
    return d;
  const DisplayGeometry g{ r.sim.width, r.sim.height, fovHDeg };
  const double pixelArcmin = std::atan(g.pixelTangent()) * 180 / M_PI * 60;
  const double share = shareOfNodesSharperThan(lens, std::atan(g.pixelTangent()) / 2);
  std::ostringstream l;
  l << std::fixed << std::setprecision(1) << "display " << r.displayWidthMm << " mm wide, " << r.sim.width << " x "
    << r.sim.height << " px: sit with your eye " << r.viewingDistanceMm << " mm from the screen (field of view "
    << std::setprecision(2) << fovHDeg << " deg, a pixel " << pixelArcmin << " arcmin)";
  d.line = l.str();
  if (share > 0)
  {
    std::ostringstream w;
    w << std::fixed << std::setprecision(0) << 100 * share << "% of the lens's nodes have a PSF RMS radius under half a "
      << "display pixel (" << std::setprecision(2) << pixelArcmin / 2
      << " arcmin): this display cannot show that blur (more pixels, or sit farther with a wider display)";
    d.warning = w.str();
  }
  d.json = { { "width_mm", r.displayWidthMm }, { "size_px", { r.sim.width, r.sim.height } },
    { "viewing_distance_mm", r.viewingDistanceMm }, { "fov_h_deg", fovHDeg }, { "pixel_arcmin", pixelArcmin },
    { "nodes_sharper_than_half_a_pixel", share }, { "warning", d.warning } };
  return d;
}

std::string listSceneCameras(const RenderRequest& r)
{
  SceneOptions o = r.sim.scene;
  o.camera.clear();
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  vtkNew<vtkRenderer> renderer;
  window->AddRenderer(renderer);
  const SceneInfo info = buildScene(o, renderer, window);
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(3);
  if (info.imports.empty())
  {
    out << o.scene << ": not a model file; scene files and built-in scenes set their camera in the file\n";
    return out.str();
  }
  for (const SceneImport& imp : info.imports)
  {
    out << imp.file << " (" << imp.reader << "): " << imp.cameras.size() << " camera(s)"
        << (imp.cameras.empty() ? "" : "; positions in metres in lenssim's frame, after units and up axis") << "\n";
    for (size_t i = 0; i < imp.cameras.size(); ++i)
    {
      const SceneCamera& c = imp.cameras[i];
      out << "  " << i << " '" << c.name << "': ";
      if (c.orthographic)
        out << "orthographic (lenssim renders perspective only)";
      else
        out << "fov-h " << std::setprecision(2) << c.fovHDeg << " deg (" << c.convention << ")";
      out << std::setprecision(3) << ", aspect " << c.aspect << ", eye " << c.eye[0] << "," << c.eye[1] << ","
          << c.eye[2] << ", look " << c.look[0] << "," << c.look[1] << "," << c.look[2] << "\n";
    }
  }
  return out.str();
}

nlohmann::ordered_json sceneSummary(const SceneInfo& scene)
{
  Json s = { { "name", scene.name }, { "description", scene.description }, { "source", scene.source } };
  if (!scene.cameraName.empty())
    s["file_camera"] = scene.cameraName;
  if (scene.fovHDeg > 0)
    s["fov_h_deg"] = scene.fovHDeg;
  Json imports = Json::array();
  for (const SceneImport& imp : scene.imports)
    imports.push_back({ { "file", imp.file }, { "reader", imp.reader }, { "import_s", imp.importSeconds },
      { "metres_per_unit", imp.metresPerUnit }, { "units_from", imp.unitsSource }, { "up", imp.up },
      { "triangles", imp.triangles }, { "textures_found", imp.texturesFound },
      { "textures_missing", imp.texturesMissing }, { "warnings", imp.warnings }, { "cameras", imp.cameras.size() } });
  if (!imports.empty())
    s["imports"] = imports;
  return s;
}

std::string runRender(RenderRequest r, const std::string& commandLine)
{
  namespace fs = std::filesystem;
  finishSimulatorOptions(r);
  if (r.listCameras)
    return listSceneCameras(r);
  const auto t0 = std::chrono::steady_clock::now();
  HeadlessDisplay display;
  std::vector<std::string> warnings;
  Simulator sim(r.sim, &warnings);
  for (const auto& w : warnings)
    std::cerr << "warning: " << w << "\n";
  const DisplayReport shown = displayReport(r, *sim.lens(), sim.options().fovH);
  if (!shown.warning.empty())
    std::cerr << "warning: " << shown.warning << "\n";
  if (r.eyeShiftM[0] != 0 || r.eyeShiftM[1] != 0 || r.eyeShiftM[2] != 0)
  {
    // One eye of a pair: the camera moves to that eye's centre of rotation
    // and keeps the head's direction (the lenses are fixed to the head).
    double p[3], f[3];
    sim.camera()->GetPosition(p);
    sim.camera()->GetFocalPoint(f);
    for (int k = 0; k < 3; ++k)
    {
      p[k] += r.eyeShiftM[k];
      f[k] += r.eyeShiftM[k];
    }
    sim.camera()->SetPosition(p);
    sim.camera()->SetFocalPoint(f);
  }
  // A pan of `frames` frames (the last one is written) measures the
  // interactive frame rate: the first frame pays for shader compilation and
  // the PSF spectra, the others are what an interactive session sees.
  if (r.frames < 1 || r.frames > 100000)
    throw LensError("--frames " + std::to_string(r.frames) + ": expected 1 to 100000");
  std::vector<double> tRender, tCapture, tDepth, tWarp, tBlur, tPictures, tFrame;
  // A head path: its frames and video are written into the staging folder
  // as they come, then everything is moved into place at the end.
  std::optional<HeadPath> headPath;
  if (!r.path.empty())
  {
    headPath = readHeadPath(r.path);
    if (r.frames != 1)
      throw LensError("--path and --frames contradict each other: the path sets the frames");
    if (r.sim.width % 2 || r.sim.height % 2)
      throw LensError("--size " + std::to_string(r.sim.width) + "x" + std::to_string(r.sim.height) +
        ": a video needs an even width and height");
    if (r.fps < 1 || r.fps > 240)
      throw LensError("--fps " + std::to_string(r.fps) + ": expected 1 to 240");
    r.frames = r.asRecorded ? static_cast<int>(headPath->keys.size())
                            : static_cast<int>(std::floor(headPath->duration() * r.fps + 1e-9)) + 1;
    if (r.frames > 100000)
      throw LensError(r.path + ": " + std::to_string(r.frames) + " frames at --fps " + std::to_string(r.fps) +
        "; the limit is 100000");
  }
  StagedFolder stage(r.out);
  const std::string& staged = stage.path;
  const CameraPose start = cameraPoseOf(sim.camera());
  std::unique_ptr<VideoWriter> video;
  if (headPath)
  {
    fs::create_directories(fs::path(staged) / "frames");
    video = std::make_unique<VideoWriter>((fs::path(staged) / "video.mp4").string(), r.sim.width, r.sim.height, r.fps);
  }
  Progress bar(headPath ? "render --path" : "render");
  for (int i = 0; i < r.frames; ++i)
  {
    if (headPath)
    {
      // From the starting view each frame, the head turning about the eye's
      // centre of rotation (Documentation/Application.md, "Head paths");
      // a recorded session replays row by row.
      const HeadPose pose = r.asRecorded ? headPath->keys[static_cast<size_t>(i)]
                                         : headPath->at(headPath->keys.front().timeS + static_cast<double>(i) / r.fps);
      applyHeadPose(sim.camera(), start, pose);
    }
    if (i > 0 && !headPath)
      sim.camera()->Yaw(i % 40 < 20 ? 0.25 : -0.25); // the pan of --frames (a path sets its own poses)
    const SimulatorFrame& fr = sim.renderFrame();
    if (headPath)
    {
      const PlanarImage& shown = r.pathImage == "distorted" && !fr.distorted.data.empty() ? fr.distorted : fr.blurred;
      // The 8-bit codes the frame and the video store, by table (as
      // writeColorImage encodes), not a pow per sample.
      PlanarImage srgb = shown;
      for (float& v : srgb.data)
        v = encodeSrgb8(v);
      char name[32];
      std::snprintf(name, sizeof(name), "frames/%05d.png", i);
      writeImageFile((fs::path(staged) / name).string(), srgb, { "R", "G", "B" });
      video->add(srgb);
      bar.update(static_cast<size_t>(i + 1), static_cast<size_t>(r.frames));
    }
    if (i > 0 || r.frames == 1)
    {
      tRender.push_back(fr.renderSeconds);
      tCapture.push_back(fr.captureSeconds);
      tDepth.push_back(fr.depthSeconds);
      tWarp.push_back(fr.warpSeconds);
      tBlur.push_back(fr.blurSeconds);
      tPictures.push_back(fr.picturesSeconds);
      tFrame.push_back(fr.totalSeconds);
    }
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  if (video)
    video->finish();
  const SimulatorFrame& f = sim.lastFrame();
  Views views(sim);
  views.update();

  // Everything is written into the staging folder, then moved into place.
  {
    const std::map<std::string, std::string> md = { { "Software", "lenssim " LENSSIM_VERSION },
      { "ImageDescription", commandLine }, { "lenssim:command_line", commandLine },
      { "lenssim:version", LENSSIM_VERSION } };
    auto path = [&](const char* name) { return (fs::path(staged) / name).string(); };
    // The frame's pictures are encoded and written on a second thread while
    // this one renders the lens maps and the view snapshots, which mostly
    // wait for Mesa's rasteriser: the writes (a third of a second at 768 x
    // 768, most of it the two EXR files) no longer add to the run.
    std::future<void> pictures = std::async(std::launch::async, [&] {
      writeImageFile(path("original.png"), f.originalSRGB, { "R", "G", "B" }, md);
      writeColorImage(path("blurred.png"), f.blurred, md);
      writeColorImage(path("blurred.exr"), f.blurred, md);
      writeImageFile(path("depth.exr"), f.depth, { "Z" }, md);
      if (!f.distorted.data.empty())
        writeColorImage(path("distorted.png"), f.distorted, md);
    });
    std::string distortionLine;
    if (!f.distorted.data.empty())
    {
      // The lens's distortion maps, from the map the frame used.
      const DeviationMap& map = *sim.lens()->deviation;
      const SampledDeviation dev(map, map.channels() / 2);
      fs::create_directories(fs::path(staged) / "lens-maps");
      distortionLine = writeDistortionMaps(dev, nullptr, path("lens-maps"), md);
    }
    // Wider than the frame by the legend strip, taller by the title: the
    // picture keeps about its own size.
    writeImageFile(path("depth-bands.png"),
      views.snapshot(views.depthBands(), r.sim.width * 3 / 2 + 16, r.sim.height + 34),
      { "R", "G", "B" }, md);
    writeImageFile(path("psf-slices.png"), views.snapshot(views.psfSlices(), std::max(r.sim.width, 640),
      std::max(r.sim.height * 2 / 3, 420)), { "R", "G", "B" }, md);

    const auto grid = sim.blurFilter()->GetPixelPSFGrid();
    Json s = Json::object();
    s["tool"] = "lenssim";
    s["version"] = LENSSIM_VERSION;
    s["command_line"] = commandLine;
    s["scene"] = sceneSummary(sim.sceneInfo());
    s["scene"]["depth_range_m"] = { f.nearestM, f.farthestM };
    double pos[3], fp[3];
    sim.camera()->GetPosition(pos);
    sim.camera()->GetFocalPoint(fp);
    s["camera"] = { { "eye_m", { pos[0], pos[1], pos[2] } }, { "look_m", { fp[0], fp[1], fp[2] } },
      { "fov_h_deg", sim.options().fovH }, { "size_px", { r.sim.width, r.sim.height } },
      { "clipping_range_m", { f.clippingRange[0], f.clippingRange[1] } } };
    s["lens"] = { { "spec", r.sim.lens }, { "name", sim.lens()->name }, { "description", sim.lens()->description },
      { "grid", { sim.lens()->nh(), sim.lens()->nv(), sim.lens()->nd() } },
      { "depth_axis", depthAxisName(sim.lens()->depthAxis) }, { "depths", sim.lens()->depths } };
    Json planes = Json::array();
    for (size_t p : f.stats.planesUsed)
      planes.push_back(p);
    s["blur"] = { { "method", blurMethodName(f.stats.method) }, { "mode", r.sim.mode },
      { "psf_support_px", { grid->width, grid->height } }, { "psf_eps", r.sim.eps },
      { "psf_crop_error_bound_rel_max_colour", psfCropErrorBound(r.sim.eps) },
      { "psf_windows_px", { { "width", { f.stats.supportWidthPx[0], f.stats.supportWidthPx[1] } },
                            { "height", { f.stats.supportHeightPx[0], f.stats.supportHeightPx[1] } },
                            { "per", f.stats.method == BlurMethod::Direct && r.sim.mode == "gather" ? "pixel"
                                     : f.stats.method == BlurMethod::FFT ? "tile" : "frame" } } },
      { "fft_size_min", f.stats.fftSizeMin },
      { "psf_scale", r.sim.psfScale }, { "nodes_used", f.stats.nodesUsed }, { "nodes_total", grid->nodeCount() },
      { "planes_used", planes }, { "tiles", f.stats.tiles }, { "fft_size", f.stats.fftSize },
      { "share_outside_angles", f.stats.clampedAngleShare }, { "share_outside_depths", f.stats.clampedDepthShare } };
    if (f.stats.method == BlurMethod::LowRank)
      s["blur"]["lowrank_error_bound"] = f.stats.lowRankErrorBound;
    if (f.stats.method == BlurMethod::Adaptive)
      s["blur"]["adaptive"] = adaptiveSummary(f.stats, r.sim.mode);
    if (sim.distortionMargin() > 0)
      s["distortion"] = { { "figures", distortionLine }, { "margin_px", sim.distortionMargin() }, { "share_outside_input", f.warp.outsideShare },
        { "depth_iterations_max", f.warp.maxIterations }, { "share_unsettled", f.warp.unsettledShare }, { "largest_footprint_px", f.warp.maxFootprintPx },
        { "seconds", median(tWarp) } };
    else
      s["distortion"] = { { "off", r.sim.distortion ? "the lens has no deviation map" : "--no-distortion" } };
    s["time_s"] = { { "render", median(tRender) }, { "capture", median(tCapture) }, { "depth", median(tDepth) },
      { "warp", median(tWarp) }, { "blur", median(tBlur) }, { "pictures", median(tPictures) }, { "frame", median(tFrame) },
      { "frames_timed", tFrame.size() },
      { "statistic", r.frames > 1 ? "median over the frames after the first" : "the only frame" } };
    // The calibrated display and the head path belong in the file too (they
    // were once added after it was written).
    if (!shown.line.empty())
      s["display"] = shown.json;
    s["display"]["private_xvfb"] = display.started();
    if (headPath)
      s["path"] = { { "file", r.path }, { "frames", r.frames }, { "fps", r.fps }, { "duration_s", headPath->duration() },
        { "frames_show", r.pathImage }, { "video", "video.mp4 (H.264, yuv420p)" } };
    pictures.get(); // a failed write is this run's error
    {
      std::ofstream out(path("summary.json"));
      out << s.dump(2) << "\n";
      if (!out)
        throw LensError(r.out + "/summary.json: writing failed");
    }
    stage.commit();
  }
  const auto grid = sim.blurFilter()->GetPixelPSFGrid();
  std::ostringstream line;
  line << std::fixed << std::setprecision(3) << "render: wrote " << r.out << "/ (original, "
       << (f.distorted.data.empty() ? "" : "distorted, lens-maps/, ") << "blurred, depth, depth-bands, "
       << "psf-slices, summary.json): scene " << sim.sceneInfo().name << " through " << sim.lens()->name << ", "
       << r.sim.width << "x" << r.sim.height << " at " << sim.options().fovH << " deg; depths " << f.nearestM << " to "
       << f.farthestM << " m; " << blurMethodName(f.stats.method) << "/" << r.sim.mode << ", support "
       << grid->width << " x " << grid->height << " px, windows " << supportRangeText(f.stats) << " px, nodes "
       << f.stats.nodesUsed << "/" << grid->nodeCount()
       << (approximationText(f.stats).empty() ? "" : " (" + approximationText(f.stats) + ")") << "; " << (r.frames > 1 ? "median frame " : "frame ") << median(tFrame) << " s (render "
       << median(tRender) << ", capture " << median(tCapture) << ", depth " << median(tDepth) << ", warp "
       << median(tWarp) << ", blur "
       << median(tBlur) << ", pictures " << median(tPictures) << ")" << (headPath ? "; path: " + std::to_string(r.frames) + " frames at " + std::to_string(r.fps) + " fps into frames/ and video.mp4" : std::string()) << "; total "
       << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s";
  if (!shown.line.empty())
    line << "\n" << shown.line;
  return line.str();
}

void addPairOptions(CLI::App* cmd, RenderRequest& r)
{
  cmd->add_option("--ipd-mm", r.ipdMm, "--stereo: distance between the eyes' centres of rotation (default 64)");
  cmd->add_option("--lens-right", r.lensRight, "--stereo: the right eye's lens (default --lens)");
  cmd->add_option("--lens-left", r.lensLeft, "--stereo: the left eye's lens (default --lens mirrored left to right)");
}

StagedFolder::StagedFolder(const std::string& t)
  : target(t), path(stagingFolderFor(t))
{
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec)
    throw LensError(target + ": cannot create the output folder (" + ec.message() + ")");
}

StagedFolder::~StagedFolder()
{
  std::error_code e;
  if (!committed)
    std::filesystem::remove_all(path, e);
}

void StagedFolder::commit()
{
  replaceFolder(path, target);
  committed = true;
}

void checkIpdMm(double ipdMm)
{
  if (!(ipdMm >= 40 && ipdMm <= 80))
    throw LensError("--ipd-mm " + messageNumber(ipdMm) + ": expected 40 to 80 mm");
}

std::string runStereoRender(RenderRequest r, const std::string& commandLine)
{
  namespace fs = std::filesystem;
  finishSimulatorOptions(r);
  if (r.frames != 1)
    throw LensError("--stereo renders one frame per eye, or a --path; --frames is for one eye");
  checkIpdMm(r.ipdMm);
  HeadlessDisplay display;
  // The cyclopean view: --eye/--look, else the scene's.
  double eye[3], look[3];
  {
    vtkNew<vtkRenderWindow> window;
    window->SetOffScreenRendering(1);
    vtkNew<vtkRenderer> renderer;
    window->AddRenderer(renderer);
    SceneOptions so = r.sim.scene;
    const SceneInfo info = buildScene(so, renderer, window);
    for (int k = 0; k < 3; ++k)
    {
      eye[k] = r.sim.eyeGiven ? r.sim.eye[k] : info.eye[k];
      look[k] = r.sim.lookGiven ? r.sim.look[k] : info.look[k];
    }
  }
  const HeadFrame head = headFrame(eye, look);
  glm::dvec3 fixation = head.toWorld(head.toHead(glm::dvec3(look[0], look[1], look[2])));
  if (!r.fixation.empty())
  {
    double f[3];
    parseTriple(r.fixation, "--fixation", f);
    fixation = head.toWorld(glm::dvec3(f[0], f[1], f[2]));
  }
  // The pair: --lens-right and --lens-left, else --lens for both with the
  // left one mirrored. With --focus fixed each eye keeps the accommodation
  // that makes the fixation sharp: built-in lenses are made for that eye and
  // that distance (generated once, cached).
  std::vector<std::string> warnings;
  const std::string rightSpec = r.lensRight.empty() ? r.sim.lens : r.lensRight;
  const bool fixed = r.focus == "fixed";
  if (!fixed && r.focus != "best")
    throw LensError("--focus '" + r.focus + "': expected best or fixed");
  const double distR = glm::length(fixation - eyeCentre(head, r.ipdMm, true)),
               distL = glm::length(fixation - eyeCentre(head, r.ipdMm, false));
  auto rightLens = r.sim.lensModel ? r.sim.lensModel
                                   : std::make_shared<const LensModel>(fixed
                                       ? loadLens(rightSpec, &warnings, BuiltinVariant{ true, distR })
                                       : loadLens(rightSpec, &warnings));
  std::shared_ptr<const LensModel> leftLens;
  std::string leftSpec;
  if (!r.lensLeft.empty() || fixed)
  {
    leftSpec = r.lensLeft.empty() ? rightSpec + " (left eye)" : r.lensLeft;
    leftLens = std::make_shared<const LensModel>(fixed
        ? loadLens(r.lensLeft.empty() ? rightSpec : r.lensLeft, &warnings, BuiltinVariant{ false, distL })
        : loadLens(r.lensLeft, &warnings));
  }
  else
  {
    leftLens = std::make_shared<const LensModel>(mirroredLens(*rightLens));
    leftSpec = rightSpec + " (mirrored)";
  }
  for (const auto& w : warnings)
    std::cerr << "warning: " << w << "\n";
  StagedFolder stage(r.out);
  const std::string& staged = stage.path;
  Json eyes = Json::object();
  PlanarImage blurred[2];
  Gaze gaze[2];
  std::string lines;
  // A head path moves the head: each eye's centre of rotation turns with it
  // about the cyclopean point. Each eye gets its own copy of the path with
  // that centre in the eye columns (a temporary file).
  std::optional<HeadPath> headPath;
  std::string pathFor[2];
  const std::string tmpBase = (fs::temp_directory_path() / ("lenssim-pair-" + std::to_string(getpid()))).string();
  struct RemoveFiles
  {
    std::vector<std::string> files;
    ~RemoveFiles()
    {
      std::error_code e;
      for (const auto& f : files)
        fs::remove(f, e);
    }
  } tmpFiles;
  if (!r.path.empty())
  {
    headPath = readHeadPath(r.path);
    vtkNew<vtkCamera> cyclopean;
    cyclopean->SetPosition(eye);
    cyclopean->SetFocalPoint(look);
    cyclopean->SetViewUp(0, 1, 0);
    cyclopean->OrthogonalizeViewUp();
    const CameraPose start = cameraPoseOf(cyclopean);
    for (int side = 0; side < 2; ++side)
    {
      pathFor[side] = tmpBase + (side ? "-right.csv" : "-left.csv");
      tmpFiles.files.push_back(pathFor[side]);
      std::ofstream out(pathFor[side]);
      out << "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg,eye_x_m,eye_y_m,eye_z_m\n";
      out.precision(17);
      for (const HeadPose& k : headPath->keys)
      {
        vtkNew<vtkCamera> cam;
        applyHeadPose(cam, start, k);
        shiftSideways(cam, (side ? 0.5 : -0.5) * r.ipdMm * 1e-3);
        double p[3];
        cam->GetPosition(p);
        out << k.timeS << "," << k.yawDeg << "," << k.pitchDeg << "," << k.rollDeg << "," << p[0] << "," << p[1] << ","
            << p[2] << "\n";
      }
    }
  }
  for (int side = 0; side < 2; ++side)
  {
    const bool rightEye = side == 1;
    const char* name = rightEye ? "right" : "left";
    RenderRequest e = r;
    e.stereo = false;
    e.out = (fs::path(staged) / name).string();
    e.sim.lensModel = rightEye ? rightLens : leftLens;
    e.sim.eyeGiven = e.sim.lookGiven = true;
    std::copy(eye, eye + 3, e.sim.eye);
    std::copy(look, look + 3, e.sim.look);
    const glm::dvec3 centre = eyeCentre(head, r.ipdMm, rightEye);
    if (headPath)
      e.path = pathFor[side]; // the eye's centre comes from its path
    else
      for (int k = 0; k < 3; ++k)
        e.eyeShiftM[k] = centre[k] - eye[k];
    e.eye.clear();
    e.look.clear();
    std::string eyeLine = runRender(e, commandLine);
    // Name the folder where it will be, not where it was staged.
    const size_t at = eyeLine.find(staged);
    if (at != std::string::npos)
      eyeLine.replace(at, staged.size(), r.out);
    lines += "\n  " + std::string(name) + ": " + eyeLine;
    blurred[side] = readImageFile((fs::path(e.out) / "blurred.exr").string());
    const LensModel& lens = *e.sim.lensModel;
    std::unique_ptr<SampledDeviation> dev;
    if (lens.deviation)
      dev = std::make_unique<SampledDeviation>(*lens.deviation, 0);
    gaze[side] = gazeAt(dev.get(), head, centre, fixation, lens.deviation ? lens.deviation->leverMm : 25.5);
    const Gaze& g = gaze[side];
    auto deg = [](double t) { return std::atan(t) * 180 / M_PI; };
    eyes[name] = { { "lens", rightEye ? rightSpec : leftSpec }, { "lens_name", lens.name },
      { "centre_of_rotation_m", { centre.x, centre.y, centre.z } },
      { "fixation_direction_deg", { deg(g.objectTangents.x), deg(g.objectTangents.y) } },
      { "line_of_sight_deg", { deg(g.eyeTangents.x), deg(g.eyeTangents.y) } },
      { "lens_point_mm", { g.lensPointMm.x, g.lensPointMm.y } }, { "prism_D", { g.prismD.x, g.prismD.y } },
      { "traced_through_lens", lens.deviation.has_value() }, { "converged", g.converged } };
  }
  // The stereo pictures, composed from the two finished eye images.
  PlanarImage sbs = sideBySide(blurred[0], blurred[1], std::max(8, r.sim.width / 32));
  PlanarImage ana = duboisAnaglyph(blurred[0], blurred[1]);
  for (PlanarImage* p : { &sbs, &ana })
    for (float& v : p->data)
      v = static_cast<float>(linearToSrgb(v));
  const std::map<std::string, std::string> md = { { "Software", "lenssim " LENSSIM_VERSION },
    { "lenssim:command_line", commandLine } };
  writeImageFile((fs::path(staged) / "side-by-side.png").string(), sbs, { "R", "G", "B" }, md);
  writeImageFile((fs::path(staged) / "anaglyph.png").string(), ana, { "R", "G", "B" }, md);
  const glm::dvec3 fixHead = head.toHead(fixation);
  Json s = Json::object();
  s["tool"] = "lenssim";
  s["version"] = LENSSIM_VERSION;
  s["command_line"] = commandLine;
  s["stereo"] = { { "ipd_mm", r.ipdMm }, { "focus", fixed ? "fixed at the fixation" : "best (each object in focus)" }, { "cyclopean_point_m", { eye[0], eye[1], eye[2] } },
    { "fixation_head_m", { fixHead.x, fixHead.y, fixHead.z } }, { "fixation_world_m", { fixation.x, fixation.y, fixation.z } },
    { "eyes", eyes },
    { "vertical_prism_imbalance_D", gaze[0].prismD.y - gaze[1].prismD.y },
    { "anaglyph", "red-cyan, Dubois (2001) least-squares matrices on linear light" },
    { "side_by_side", "left eye on the left (parallel viewing)" } };
  if (headPath)
    s["stereo"]["path"] = { { "file", r.path }, { "note", "each eye's frames/ and video.mp4 in left/ and right/; "
                                                           "the pair pictures are of the last frame" } };
  writeTextFile((fs::path(staged) / "summary.json").string(), s.dump(2) + "\n");
  stage.commit();
  std::ostringstream line;
  line << std::fixed << std::setprecision(2) << "render --stereo: wrote " << r.out
       << "/ (left/, right/, side-by-side.png, anaglyph.png, summary.json): IPD " << r.ipdMm << " mm, fixation "
       << fixHead.x << "," << fixHead.y << "," << fixHead.z << " m; lens points left (" << gaze[0].lensPointMm.x << ", "
       << gaze[0].lensPointMm.y << ") mm, right (" << gaze[1].lensPointMm.x << ", " << gaze[1].lensPointMm.y
       << ") mm; vertical prism imbalance " << std::setprecision(3) << gaze[0].prismD.y - gaze[1].prismD.y << " D"
       << lines;
  return line.str();
}

void addRenderCommand(CLI::App& app, int& exitCode, const std::string& commandLine)
{
  auto r = std::make_shared<RenderRequest>();
  CLI::App* cmd = app.add_subcommand("render",
    "Render a scene headless through a lens and write original.png, blurred.png, blurred.exr (linear),\n"
    "depth.exr (metres), depth-bands.png, psf-slices.png and summary.json into --out. Without an X display\n"
    "lenssim starts a private Xvfb for the run.");
  addSimulatorOptions(cmd, *r);
  cmd->add_option("--out", r->out, "output folder (default ./lenssim-out; replaced whole)");
  cmd->add_option("--frames", r->frames,
    "render a camera pan of N frames and report median stage times (the frame rate); the last is written");
  cmd->add_option("--path", r->path,
    "a head path (CSV '# lenssim-path 1': time_s, yaw_deg, pitch_deg, roll_deg[, eye_x_m, eye_y_m,\n"
    "eye_z_m]; Documentation/Application.md): writes frames/NNNNN.png and video.mp4 (H.264) along it");
  cmd->add_option("--fps", r->fps, "frames per second along --path (default 25)")->check(wholeNumberIn(1, 240));
  cmd->add_flag("--as-recorded", r->asRecorded,
    "with --path: one frame per row of the file, at its pose (replaying a session of `view --record`)");
  cmd->add_option("--path-image", r->pathImage, "what the path's frames show: blurred (default) | distorted (sharp)")
    ->check(CLI::IsMember({ "blurred", "distorted" }));
  cmd->add_flag("--stereo", r->stereo,
    "both eyes behind a spectacle pair: left/ and right/ (each what one eye's render writes), side-by-side.png,\n"
    "anaglyph.png (red-cyan, Dubois) and summary.json (each eye's fixation direction and lens point)");
  addPairOptions(cmd, *r);
  cmd->add_option("--focus", r->focus,
    "--stereo: best (the eyes focus each object, default) | fixed (they keep the accommodation that makes the\n"
    "fixation sharp: built-in lenses are made for each eye and that distance, once, then cached)")
    ->check(CLI::IsMember({ "best", "fixed" }));
  cmd->add_option("--fixation", r->fixation,
    "--stereo: where both eyes look, x,y,z in metres in the head frame (x right, y up, z back from the\n"
    "cyclopean point; default the scene's look point)");
  cmd->callback([r, &exitCode, commandLine]() {
    std::cout << (r->stereo ? runStereoRender(*r, commandLine) : runRender(*r, commandLine)) << "\n";
    exitCode = 0;
  });
}
} // namespace lenssim
