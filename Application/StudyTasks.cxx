#include "StudyTasks.h"

#include "AtomicFile.h"
#include "ColorImage.h"
#include "CommandRender.h"
#include "DepthBuffer.h"
#include "Distortion.h"
#include "HeadlessDisplay.h"
#include "ImageQuality.h"
#include "JsonFields.h"
#include "LensError.h"
#include "LensFigures.h"
#include "LensManifest.h"
#include "LensSimVersion.h"
#include "LensSource.h"
#include "Simulator.h"
#include "Views.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>

namespace lenssim
{
namespace fs = std::filesystem;
namespace
{
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

Json number(double v)
{
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

void writeJson(const std::string& path, const Json& j)
{
  writeTextFile(path, j.dump(2) + "\n");
}

// The lens's own figures as results.csv names them.
Json lensFiguresJson(const LensFigures& f)
{
  return { { "max_cylinder_D", number(f.maxCylinderD) }, { "far_width_mm", number(f.farWidthMm) },
    { "intermediate_width_mm", number(f.intermediateWidthMm) }, { "near_width_mm", number(f.nearWidthMm) },
    { "max_prism_pD", number(f.maxPrismD) }, { "magnification_far_ratio", number(f.magnificationFar) },
    { "magnification_near_ratio", number(f.magnificationNear) },
    { "motion_gain_clear_max_ratio", number(f.motionGainClearMax) },
    { "motion_gain_periphery_max_ratio", number(f.motionGainPeripheryMax) },
    { "swim_clear_max_ratio", number(f.swimClearMax) }, { "swim_periphery_max_ratio", number(f.swimPeripheryMax) } };
}

const char* kImageFigures[] = { "ssim", "psf_rms_over_1arcmin_share" };

SimulatorOptions simulatorOptions(const Study& s, const StudyScene& scene, const StudyView& view, int w, int h)
{
  SimulatorOptions o;
  o.scene.scene = scene.spec;
  o.scene.camera = view.camera;
  o.width = w;
  o.height = h;
  if (view.fovHDeg)
  {
    o.fovH = *view.fovHDeg;
    o.fovGiven = true;
  }
  if (view.eyeM)
  {
    std::copy(view.eyeM->begin(), view.eyeM->end(), o.eye);
    o.eyeGiven = true;
  }
  if (view.lookM)
  {
    std::copy(view.lookM->begin(), view.lookM->end(), o.look);
    o.lookGiven = true;
  }
  o.distortion = s.distortion;
  return o;
}

std::map<std::string, std::string> imageMetadata(const std::string& what)
{
  // Nothing that changes from run to run (no command line, no time): the
  // job folders are the same byte for byte however the sweep ran.
  return { { "Software", "lenssim " LENSSIM_VERSION }, { "lenssim:study_task", what } };
}

void writeTiming(const std::string& outDir, const StudyTask& t, const Json& seconds)
{
  const fs::path dir = fs::path(outDir) / ".sweep" / "timings";
  fs::create_directories(dir);
  Json j = { { "task", t.folder },
    { "kind", t.kind == StudyTaskKind::Lens ? "lens" : t.kind == StudyTaskKind::Reference ? "reference" : "job" },
    { "seconds", seconds } };
  writeJson((dir / (fs::path(t.folder).filename().string() + ".json")).string(), j);
}

void runLensTask(const StudyPlan& plan, const StudyTask& t, const std::string& outDir)
{
  const auto t0 = Clock::now();
  const StudyLens& l = plan.study.lenses[t.index];
  const std::string target = (fs::path(outDir) / t.folder).string();
  StagedFolder stage(target);
  LensFigures figures;
  Json info;
  double generateS = 0;
  if (!l.path.empty())
  {
    // A lens file: its figures from its own deviation map (no design: no
    // cylinder, no zones).
    std::vector<std::string> warnings;
    const LensModel m = loadLensModel(l.path, &warnings);
    if (m.deviation)
    {
      const SampledDeviation dev(*m.deviation, m.deviation->channels() / 2);
      figures = lensFigures(nullptr, &dev);
    }
    info = { { "path", l.path }, { "name", m.name } };
  }
  else
  {
    const LensGeneratorOptions& o = plan.lensOptions[t.index];
    const auto design = makeDesign(o);
    std::vector<std::string> warnings;
    const auto tg = Clock::now();
    LensModel m = generateLens(o, &warnings, nullptr, design.get());
    generateS = since(tg);
    m.name = l.key;
    saveLensModel(m, (fs::path(stage.path) / "lens").string());
    if (hasSpectacleLens(o.preset))
    {
      const LensDeviation dev(deviationOptions(o, *design, 550.0));
      figures = lensFigures(design.get(), &dev);
    }
    else
      figures = lensFigures(nullptr, nullptr);
    info = { { "params", l.params }, { "design", design->describe() },
      { "grid", { m.nh(), m.nv(), m.nd() } } };
  }
  Json j = { { "tool", "lenssim" }, { "version", LENSSIM_VERSION }, { "lens", l.key }, { "hash", t.hash },
    { "info", info }, { "figures", lensFiguresJson(figures) },
    { "far_point_mm", { number(figures.farPoint.x), number(figures.farPoint.y) } },
    { "near_point_mm", { number(figures.nearPoint.x), number(figures.nearPoint.y) } } };
  writeJson((fs::path(stage.path) / "figures.json").string(), j);
  stage.commit();
  writeTiming(outDir, t, { { "generate", generateS }, { "total", since(t0) } });
}

void runReferenceTask(const StudyPlan& plan, const StudyTask& t, const std::string& outDir)
{
  const auto t0 = Clock::now();
  const StudyReference& r = plan.references[t.index];
  const Study& s = plan.study;
  SimulatorOptions o = simulatorOptions(s, s.scenes[r.scene], s.views[r.view], r.width, r.height);
  o.lens = "builtin:eye";
  o.distortion = false;
  const std::string target = (fs::path(outDir) / t.folder).string();
  HeadlessDisplay display;
  std::vector<std::string> warnings;
  Simulator sim(o, &warnings);
  const SimulatorFrame& f = sim.renderFrame();
  StagedFolder stage(target);
  writeColorImage((fs::path(stage.path) / "blurred.png").string(), f.blurred, imageMetadata(t.folder));
  writeJson((fs::path(stage.path) / "reference.json").string(),
    { { "tool", "lenssim" }, { "version", LENSSIM_VERSION }, { "hash", t.hash }, { "lens", "builtin:eye" },
      { "distortion", false }, { "scene", s.scenes[r.scene].spec }, { "view", s.views[r.view].name },
      { "size_px", { r.width, r.height } } });
  stage.commit();
  writeTiming(outDir, t, { { "render", f.renderSeconds }, { "blur", f.blurSeconds }, { "total", since(t0) } });
}

void runJobTask(const StudyPlan& plan, const StudyTask& t, const std::string& outDir)
{
  const auto t0 = Clock::now();
  const Study& s = plan.study;
  const StudyJob& job = s.jobs[t.index];
  const StudyTask& lensTask = plan.tasks[t.needs[0]];
  const StudyTask& refTask = plan.tasks[t.needs[1]];
  const StudyLens& l = s.lenses[job.lens];
  const StudyView& view = s.views[job.view];
  const fs::path lensDir = fs::path(outDir) / lensTask.folder;
  std::vector<std::string> warnings;
  auto lens = std::make_shared<LensModel>(loadLensModel(l.path.empty() ? (lensDir / "lens").string() : l.path, &warnings));
  SimulatorOptions o = simulatorOptions(s, s.scenes[job.scene], view, job.width, job.height);
  o.lensModel = lens;
  o.lens = l.key;
  o.method = job.method;
  o.mode = job.mode;
  if (job.tolerance > 0)
  {
    o.tolerance = job.tolerance;
    o.eps = psfEpsForTolerance(job.tolerance);
  }
  HeadlessDisplay display;
  Simulator sim(o, &warnings);
  const SimulatorFrame& f = sim.renderFrame();
  const double renderS = f.totalSeconds;

  const std::string target = (fs::path(outDir) / t.folder).string();
  StagedFolder stage(target);
  auto path = [&](const char* name) { return (fs::path(stage.path) / name).string(); };
  auto wants = [&](const char* name) { return std::find(s.outputs.begin(), s.outputs.end(), name) != s.outputs.end(); };
  const auto md = imageMetadata(t.folder);
  const auto tw = Clock::now();
  // The blurred picture as written (8-bit sRGB) is what the index compares:
  // a reader of the PNGs gets the same figure.
  const std::string blurredPng = wants("blurred.png") ? path("blurred.png") : path(".blurred-for-figures.png");
  writeColorImage(blurredPng, f.blurred, md);
  if (wants("blurred.exr"))
    writeColorImage(path("blurred.exr"), f.blurred, md);
  if (wants("original.png"))
    writeImageFile(path("original.png"), f.originalSRGB, { "R", "G", "B" }, md);
  if (wants("distorted.png") && !f.distorted.data.empty())
    writeColorImage(path("distorted.png"), f.distorted, md);
  if (wants("depth.exr"))
    writeImageFile(path("depth.exr"), f.depth, { "Z" }, md);
  if (wants("depth-bands.png") || wants("psf-slices.png"))
  {
    Views views(sim);
    views.update();
    if (wants("depth-bands.png"))
      writeImageFile(path("depth-bands.png"), views.snapshot(views.depthBands(), job.width * 3 / 2 + 16, job.height + 34),
        { "R", "G", "B" }, md);
    if (wants("psf-slices.png"))
      writeImageFile(path("psf-slices.png"), views.snapshot(views.psfSlices(), std::max(job.width, 640),
        std::max(job.height * 2 / 3, 420)), { "R", "G", "B" }, md);
  }
  double videoS = 0;
  if (wants("video.mp4") && !view.path.empty())
  {
    // The head path's video, rendered as `render --path` does, from this
    // job's lens and viewpoint.
    const auto tv = Clock::now();
    RenderRequest rr;
    rr.sim = o;
    rr.path = view.path;
    rr.fps = view.fps;
    rr.out = path(".path-render");
    runRender(rr, "lenssim sweep " + t.folder);
    fs::rename(fs::path(rr.out) / "video.mp4", path("video.mp4"));
    fs::remove_all(rr.out);
    videoS = since(tv);
  }
  const double writeS = since(tw);

  // The image's figures.
  const auto tf = Clock::now();
  const PlanarImage mine = luma(readImageFile(blurredPng));
  const PlanarImage reference = luma(readImageFile((fs::path(outDir) / refTask.folder / "blurred.png").string()));
  if (mine.width != reference.width || mine.height != reference.height)
    throw LensError(t.folder + ": the reference view has another size");
  const SSIMResult ssim = structuralSimilarity(mine, reference);
  const int channel = lens->channels() / 2; // 550 nm of an RGB lens
  const PlanarImage rms = psfRmsRadiusMap(*lens, f.depth, sim.display(), channel);
  const std::vector<int> bands = distanceBands(f.depth, s.depthBandEdgesM);
  const int nb = static_cast<int>(s.depthBandEdgesM.size()) + 1;
  PlanarImage over(rms.width, rms.height, 1);
  size_t overAll = 0;
  for (size_t i = 0; i < rms.data.size(); ++i)
  {
    over.data[i] = rms.data[i] > 1.0f ? 1.0f : 0.0f;
    overAll += rms.data[i] > 1.0f;
  }
  std::vector<size_t> counts;
  const auto ssimBands = bandMeans(ssim.map, ssim.pad, bands, nb, &counts);
  std::vector<size_t> allCounts;
  const auto overBands = bandMeans(over, 0, bands, nb, &allCounts);
  if (!wants("blurred.png"))
    fs::remove(blurredPng);
  const double figuresS = since(tf);

  const Json lensFig = readJsonFile((lensDir / "figures.json").string());
  Json fig = lensFig.at("figures");
  fig["ssim"] = number(ssim.mean);
  const auto names = depthBandNames(s.depthBandEdgesM);
  for (int b = 0; b < nb; ++b)
    fig["ssim_" + names[static_cast<size_t>(b)]] = number(ssimBands[static_cast<size_t>(b)]);
  fig["psf_rms_over_1arcmin_share"] = static_cast<double>(overAll) / static_cast<double>(rms.data.size());
  {
    std::vector<float> sorted = rms.data;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    fig["psf_rms_median_arcmin"] = sorted[sorted.size() / 2];
  }
  for (int b = 0; b < nb; ++b)
    fig["psf_rms_over_1arcmin_share_" + names[static_cast<size_t>(b)]] = number(overBands[static_cast<size_t>(b)]);
  for (int b = 0; b < nb; ++b)
    fig["pixels_share_" + names[static_cast<size_t>(b)]] =
      static_cast<double>(allCounts[static_cast<size_t>(b)]) / static_cast<double>(rms.data.size());
  Json result = { { "tool", "lenssim" }, { "version", LENSSIM_VERSION }, { "job", job.key }, { "hash", job.hash },
    { "params", job.params }, { "figures", fig } };
  if (wants("summary.json"))
  {
    Json summary = result;
    summary["blur"] = { { "method", blurMethodName(f.stats.method) }, { "mode", job.mode },
      { "nodes_used", f.stats.nodesUsed }, { "tiles", f.stats.tiles },
      { "share_outside_angles", f.stats.clampedAngleShare }, { "share_outside_depths", f.stats.clampedDepthShare } };
    if (f.stats.method == BlurMethod::Adaptive)
      summary["blur"]["adaptive"] = adaptiveSummary(f.stats, job.mode);
    summary["scene"] = { { "name", sim.sceneInfo().name }, { "depth_range_m", { f.nearestM, f.farthestM } } };
    summary["reference"] = refTask.folder;
    summary["lens_folder"] = l.path.empty() ? lensTask.folder + "/lens" : l.path;
    writeJson(path("summary.json"), summary);
  }
  // Written last: a folder with result.json is a finished job.
  writeJson(path("result.json"), result);
  stage.commit();
  writeTiming(outDir, t, { { "render", f.renderSeconds }, { "capture", f.captureSeconds }, { "depth", f.depthSeconds },
    { "warp", f.warpSeconds }, { "blur", f.blurSeconds }, { "frame", renderS }, { "write", writeS - videoS },
    { "video", videoS }, { "figures", figuresS }, { "total", since(t0) } });
}
} // namespace

LensGeneratorOptions studyLensOptions(const StudyLens& l, const std::string& source)
{
  LensGeneratorOptions o;
  std::string key = "preset";
  try
  {
    o.preset = parseLensPreset(l.params.at("preset").get<std::string>());
    if (o.preset == LensPreset::SingleVision)
      o.singleVision = { 0, 0, 180 };
    for (auto it = l.params.begin(); it != l.params.end(); ++it)
    {
      key = it.key();
      const Json& v = it.value();
      if (key == "preset")
        continue;
      if (key == "add_D")
        o.addD = v.get<double>();
      else if (key == "corridor_mm")
        o.corridorMm = v.get<double>();
      else if (key == "inset_mm")
        o.insetMm = v.get<double>();
      else if (key == "design")
        o.design = parseProgressiveStyle(v.get<std::string>());
      else if (key == "thinning_prism_D")
        o.thinningPrismD = v.get<double>();
      else if (key == "sphere_D")
        o.singleVision.sphere = v.get<double>();
      else if (key == "cylinder_D")
        o.singleVision.cylinder = v.get<double>();
      else if (key == "axis_deg")
        o.singleVision.axisDeg = v.get<double>();
      else if (key == "eye_rx")
        o.eyeRx = parseSphereCylinder(v.get<std::string>(), "eye_rx");
      else if (key == "eye")
      {
        const std::string e = v.get<std::string>();
        if (e != "right" && e != "left")
          throw LensError("'" + e + "': expected right or left");
        o.rightEye = e == "right";
      }
      else if (key == "age_years")
        o.accommodationD = accommodationAmplitude(v.get<double>());
      else if (key == "pupil_mm")
        o.pupilMm = v.get<double>();
      else if (key == "material")
      {
        const LensMaterial m = parseLensMaterial(v.get<std::string>());
        o.index = m.index;
        o.abbe = m.abbe;
      }
      else if (key == "index")
        o.index = v.get<double>();
      else if (key == "abbe")
        o.abbe = v.get<double>();
      else if (key == "rgb")
        o.wavelengthsNm = v.get<bool>() ? std::vector<double>{ 610, 550, 465 } : std::vector<double>{ 550 };
      else if (key == "pitch_arcmin")
        o.pitchArcmin = v.get<double>();
      else if (key == "h_angles_deg")
        o.hAnglesDeg = parseAxisList(v.get<std::string>(), "h_angles_deg");
      else if (key == "v_angles_deg")
        o.vAnglesDeg = parseAxisList(v.get<std::string>(), "v_angles_deg");
      else if (key == "depths")
        o.depths = parseAxisList(v.get<std::string>(), "depths");
      else
        throw LensError("not a lens parameter");
    }
  }
  catch (const LensError& e)
  {
    throw LensError(source + ": " + l.where + "." + key + ": " + e.what());
  }
  return o;
}

StudyPlan planStudy(const std::string& studyPath)
{
  StudyPlan p;
  p.study = readStudy(studyPath, LENSSIM_VERSION);
  const Study& s = p.study;
  p.lensOptions.resize(s.lenses.size());
  for (size_t i = 0; i < s.lenses.size(); ++i)
  {
    const StudyLens& l = s.lenses[i];
    if (l.path.empty())
      p.lensOptions[i] = studyLensOptions(l, studyPath);
    StudyTask t;
    t.kind = StudyTaskKind::Lens;
    t.index = i;
    t.hash = stableHash(Json({ { "lenssim", LENSSIM_VERSION }, { "lens", l.params } }).dump());
    t.folder = "lenses/" + l.key + "-" + t.hash.substr(0, 12);
    p.lensTask.push_back(p.tasks.size());
    p.tasks.push_back(t);
  }
  std::map<std::string, size_t> refOf;
  std::vector<size_t> jobRef(s.jobs.size());
  for (size_t k = 0; k < s.jobs.size(); ++k)
  {
    const StudyJob& j = s.jobs[k];
    const Json key = { { "lenssim", LENSSIM_VERSION }, { "scene", j.params.at("scene") }, { "view", j.params.at("view") },
      { "size_px", j.params.at("size_px") } };
    const std::string h = stableHash(key.dump());
    auto it = refOf.find(h);
    if (it == refOf.end())
    {
      StudyTask t;
      t.kind = StudyTaskKind::Reference;
      t.index = p.references.size();
      t.hash = h;
      t.folder = "references/" + s.scenes[j.scene].name + "__" + s.views[j.view].name + "__" + std::to_string(j.width) +
        "x" + std::to_string(j.height) + "-" + h.substr(0, 12);
      p.references.push_back({ j.scene, j.view, j.width, j.height });
      it = refOf.emplace(h, p.tasks.size()).first;
      p.tasks.push_back(t);
    }
    jobRef[k] = it->second;
  }
  for (size_t k = 0; k < s.jobs.size(); ++k)
  {
    StudyTask t;
    t.kind = StudyTaskKind::Job;
    t.index = k;
    t.hash = s.jobs[k].hash;
    t.folder = "jobs/" + s.jobs[k].folder();
    t.needs = { p.lensTask[s.jobs[k].lens], jobRef[k] };
    p.jobTask.push_back(p.tasks.size());
    p.tasks.push_back(t);
  }
  return p;
}

bool taskFinished(const StudyPlan& plan, size_t task, const std::string& outDir)
{
  const StudyTask& t = plan.tasks[task];
  const fs::path dir = fs::path(outDir) / t.folder;
  std::error_code ec;
  try
  {
    if (t.kind == StudyTaskKind::Lens)
      return fs::exists(dir / "figures.json", ec) && readJsonFile((dir / "figures.json").string()).value("hash", "") == t.hash;
    if (t.kind == StudyTaskKind::Reference)
      return fs::exists(dir / "blurred.png", ec) && fs::exists(dir / "reference.json", ec) &&
        readJsonFile((dir / "reference.json").string()).value("hash", "") == t.hash;
    if (!fs::exists(dir / "result.json", ec) || readJsonFile((dir / "result.json").string()).value("hash", "") != t.hash)
      return false;
    const StudyJob& job = plan.study.jobs[t.index];
    for (const auto& o : plan.study.outputs)
    {
      if (o == "video.mp4" && plan.study.views[job.view].path.empty())
        continue;
      if (o == "distorted.png" && !fs::exists(dir / o, ec))
        continue; // a lens without a deviation map has none
      if (!fs::exists(dir / o, ec))
        return false;
    }
    return true;
  }
  catch (const LensError&)
  {
    return false; // a damaged folder is redone
  }
}

std::vector<std::string> lensFigureColumns()
{
  std::vector<std::string> cols;
  const Json lens = lensFiguresJson(LensFigures{});
  for (auto it = lens.begin(); it != lens.end(); ++it)
    cols.push_back(it.key());
  return cols;
}

std::vector<std::string> figureColumns(const Study& study)
{
  std::vector<std::string> cols = lensFigureColumns();
  const auto names = depthBandNames(study.depthBandEdgesM);
  cols.push_back(kImageFigures[0]);
  for (const auto& n : names)
    cols.push_back(std::string(kImageFigures[0]) + "_" + n);
  cols.push_back(kImageFigures[1]);
  for (const auto& n : names)
    cols.push_back(std::string(kImageFigures[1]) + "_" + n);
  cols.push_back("psf_rms_median_arcmin");
  for (const auto& n : names)
    cols.push_back("pixels_share_" + n);
  return cols;
}

void runStudyTask(const StudyPlan& plan, size_t task, const std::string& outDir)
{
  if (task >= plan.tasks.size())
    throw LensError("sweep-task: no task " + std::to_string(task) + " in " + plan.study.source);
  const StudyTask& t = plan.tasks[task];
  if (t.kind == StudyTaskKind::Lens)
    runLensTask(plan, t, outDir);
  else if (t.kind == StudyTaskKind::Reference)
    runReferenceTask(plan, t, outDir);
  else
    runJobTask(plan, t, outDir);
}
} // namespace lenssim
