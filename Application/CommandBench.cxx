#include "CommandBench.h"
#include "CommandLine.h"

#include "InvariantConvolution.h"

#include "AtomicFile.h"
#include "ColorImage.h"
#include "GroundTruth.h"
#include "HeadlessDisplay.h"
#include "LensError.h"
#include "LensGenerator.h"
#include "LensSimVersion.h"
#include "MemoryLimit.h"
#include "Simulator.h"
#include "WindowCapture.h"
#include "vtkDepthDependentConvolution.h"

#include <vtkAxis.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPen.h>
#include <vtkChartLegend.h>
#include <vtkPlot.h>
#include <vtkPlotPoints.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

namespace lenssim
{
namespace
{
struct BenchCli
{
  std::string lens = "builtin:progressive";
  std::string scene = "builtin:optometry";
  std::string sizes = "256,512,1024";
  bool quick = false;
  std::string out = "lenssim-bench";
  int repetitions = 5;
  bool groundTruth = true;
  int samples = 128;
  double focusM = 1.0;
  double pupilMm = 4.0;
};

// The grid with only every `step`-th depth plane (and the last): fewer
// planes, cheaper and less exact.
PixelPSFGrid thinPlanes(const PixelPSFGrid& g, int step)
{
  std::vector<size_t> keep;
  for (size_t d = 0; d < g.nd(); d += step)
    keep.push_back(d);
  if (keep.back() != g.nd() - 1)
    keep.push_back(g.nd() - 1);
  PixelPSFGrid t = g;
  t.depths.clear();
  t.psfs.clear();
  t.scaleX.clear();
  t.scaleY.clear();
  t.energyKept.clear();
  t.nodeRadiusX.clear();
  t.nodeRadiusY.clear();
  const bool ownSupports = g.nodeRadiusX.size() == g.nodeCount() && g.nodeRadiusY.size() == g.nodeCount();
  for (size_t d : keep)
    t.depths.push_back(g.depths[d]);
  for (size_t d : keep)
    for (size_t v = 0; v < g.nv(); ++v)
      for (size_t h = 0; h < g.nh(); ++h)
      {
        const size_t n = g.nodeIndex(h, v, d);
        t.psfs.push_back(g.psfs[n]);
        t.scaleX.push_back(g.scaleX[n]);
        t.scaleY.push_back(g.scaleY[n]);
        t.energyKept.push_back(g.energyKept[n]);
        if (ownSupports)
        {
          t.nodeRadiusX.push_back(g.nodeRadiusX[n]);
          t.nodeRadiusY.push_back(g.nodeRadiusY[n]);
        }
      }
  return t;
}

// One mode's error against the accumulation ground truth.
struct TruthRow
{
  int size = 0;
  std::string mode;
  double maxErr = 0, rmsErr = 0;
  double edgeRms = 0, edgeShare = 0; // at occlusion edges, and the share of pixels there
};

struct Row
{
  std::string scene;
  int size = 0;
  std::string method, mode, knob;
  double medianS = 0, speedup = 0, maxErr = 0, rmsErr = 0, bound = -1;
  double peakRssMB = 0, rowMB = 0;
  size_t nodes = 0;
  std::string windows; // PSF windows used, px: width range x height range
};

// Memory of one row of the table: the kernel's resident high-water mark
// (VmHWM), reset when the row starts (Linux 4.0 on: writing 5 to
// /proc/self/clear_refs), so each row reports its own peak rather than the
// largest of the rows before it. Where the reset is refused the process's
// maximum is all there is, and the table says so.
class MemoryWatch
{
public:
  void start()
  {
    returnFreedMemory(); // what earlier rows freed goes back, so it is not counted here
    std::ofstream f("/proc/self/clear_refs");
    f << "5" << std::flush;
    mResettable = static_cast<bool>(f);
    mStartMB = statusMB("VmRSS:");
  }
  bool resettable() const { return mResettable; }
  // The peak resident size since start() (MB).
  double peakMB() const
  {
    if (mResettable)
    {
      const double hwm = statusMB("VmHWM:");
      if (hwm > 0)
        return hwm;
    }
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss / 1024.0;
  }
  // What the row added on top of what was resident when it started (MB).
  double rowMB() const { return std::max(0.0, peakMB() - mStartMB); }

private:
  static double statusMB(const char* key)
  {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
      if (line.rfind(key, 0) == 0)
        return std::atof(line.c_str() + std::strlen(key)) / 1024.0; // kB
    return 0;
  }
  bool mResettable = false;
  double mStartMB = 0;
};

// Max and RMS error relative to the reference image's peak, over the pixels
// of `mask` in every channel (an empty mask: every pixel).
void maskedErrors(const PlanarImage& a, const PlanarImage& ref, const std::vector<char>& mask, double& maxErr,
  double& rms)
{
  double peak = 0, sq = 0;
  size_t n = 0;
  maxErr = 0;
  for (float v : ref.data)
    peak = std::max(peak, static_cast<double>(v));
  for (int ch = 0; ch < a.channels; ++ch)
    for (size_t i = 0; i < a.planeSize(); ++i)
      if (mask.empty() || mask[i])
      {
        const double e = std::abs(static_cast<double>(a.channel(ch)[i]) - ref.channel(ch)[i]);
        maxErr = std::max(maxErr, e);
        sq += e * e;
        ++n;
      }
  maxErr /= peak > 0 ? peak : 1;
  rms = n ? std::sqrt(sq / n) / (peak > 0 ? peak : 1) : 0;
}

// The pixels at least `margin` from the image border: there the PSF methods
// clamp colour while the ground truth sees past the frame.
std::vector<char> interiorMask(int width, int height, int margin)
{
  std::vector<char> m(static_cast<size_t>(width) * height, 0);
  for (int r = margin; r < height - margin; ++r)
    std::fill(m.begin() + static_cast<size_t>(r) * width + margin, m.begin() + static_cast<size_t>(r) * width + width - margin, 1);
  return m;
}

// Occlusion edges: pixels within `radius` of a depth step across which the
// blur disks differ by at least a pixel (pupil x vergence step >= the pixel's
// angle), inside the same margin as interiorMask. There the modes differ
// most from one another (what each assumes about hidden and visible light).
std::vector<char> occlusionEdges(const PlanarImage& depth, int radius, double minStepD, int margin)
{
  const int W = depth.width, H = depth.height;
  std::vector<float> lo(static_cast<size_t>(W) * H), hi(lo.size());
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c)
    {
      const float d = depth.at(0, r, c);
      lo[static_cast<size_t>(r) * W + c] = hi[static_cast<size_t>(r) * W + c] = std::isinf(d) ? 0.0f : 1.0f / d;
    }
  // Separable running minimum and maximum of the vergence over the window.
  auto pass = [&](bool rows) {
    std::vector<float> l2(lo.size()), h2(hi.size());
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c)
      {
        float mn = INFINITY, mx = -INFINITY;
        for (int k = -radius; k <= radius; ++k)
        {
          const int rr = rows ? r : std::clamp(r + k, 0, H - 1), cc = rows ? std::clamp(c + k, 0, W - 1) : c;
          const size_t i = static_cast<size_t>(rr) * W + cc;
          mn = std::min(mn, lo[i]);
          mx = std::max(mx, hi[i]);
        }
        l2[static_cast<size_t>(r) * W + c] = mn;
        h2[static_cast<size_t>(r) * W + c] = mx;
      }
    lo.swap(l2);
    hi.swap(h2);
  };
  pass(true);
  pass(false);
  std::vector<char> edge(lo.size(), 0);
  for (int r = margin; r < H - margin; ++r)
    for (int c = margin; c < W - margin; ++c)
    {
      const size_t i = static_cast<size_t>(r) * W + c;
      edge[i] = hi[i] - lo[i] >= minStepD;
    }
  return edge;
}

// The Pareto picture: error against time on log axes, time in
// milliseconds; one colour per method and mode, one marker shape per image
// size, each series named in the legend (VTK charts).
void plot(const std::vector<Row>& rows, const std::string& path, const std::string& commandLine)
{
  vtkNew<vtkContextView> view;
  view->GetRenderWindow()->SetOffScreenRendering(1);
  view->GetRenderWindow()->SetSize(1000, 640);
  view->GetRenderer()->SetBackground(1, 1, 1);
  vtkNew<vtkChartXY> chart;
  view->GetScene()->AddItem(chart);
  chart->SetShowLegend(true);
  chart->GetLegend()->GetLabelProperties()->SetFontSize(12);
  chart->SetTitle("error against time: each point one method, mode and knob; lower left is better");
  chart->GetTitleProperties()->SetFontSize(15);
  vtkAxis* x = chart->GetAxis(vtkAxis::BOTTOM);
  vtkAxis* y = chart->GetAxis(vtkAxis::LEFT);
  x->SetTitle("median time (ms)");
  y->SetTitle("max error / brightest colour (exact: 1e-8)");
  for (vtkAxis* a : { x, y })
  {
    a->SetLogScale(true);
    a->GetTitleProperties()->SetFontSize(13);
    a->GetLabelProperties()->SetFontSize(12);
  }
  std::map<std::string, int> colourOf;
  std::map<int, int> markerOf;
  const int markers[] = { vtkPlotPoints::CIRCLE, vtkPlotPoints::SQUARE, vtkPlotPoints::DIAMOND, vtkPlotPoints::CROSS,
    vtkPlotPoints::PLUS };
  std::map<std::pair<std::string, int>, std::vector<const Row*>> series;
  for (const Row& r : rows)
  {
    if (std::isnan(r.maxErr))
      continue; // the invariant reference: a time, not a point of the trade
    const std::string name = r.method + " " + r.mode;
    colourOf.emplace(name, static_cast<int>(colourOf.size()));
    markerOf.emplace(r.size, static_cast<int>(markerOf.size()));
    series[{ name, r.size }].push_back(&r);
  }
  const double colors[][3] = { { 0.1, 0.3, 0.8 }, { 0.85, 0.3, 0.1 }, { 0.1, 0.6, 0.2 }, { 0.6, 0.1, 0.6 },
    { 0.4, 0.4, 0.4 }, { 0.9, 0.6, 0.0 }, { 0.0, 0.6, 0.7 }, { 0.5, 0.3, 0.0 } };
  std::vector<vtkSmartPointer<vtkTable>> keep;
  for (const auto& [key, pts] : series)
  {
    const std::string label = key.first + ", " + std::to_string(key.second) + " px";
    auto table = vtkSmartPointer<vtkTable>::New();
    vtkNew<vtkFloatArray> tx, ty;
    tx->SetName("time_ms");
    ty->SetName(label.c_str());
    table->AddColumn(tx);
    table->AddColumn(ty);
    table->SetNumberOfRows(static_cast<vtkIdType>(pts.size()));
    for (size_t i = 0; i < pts.size(); ++i)
    {
      table->SetValue(static_cast<vtkIdType>(i), 0, 1000 * std::max(1e-6, pts[i]->medianS));
      table->SetValue(static_cast<vtkIdType>(i), 1, std::max(1e-8, pts[i]->maxErr));
    }
    auto* p = vtkPlotPoints::SafeDownCast(chart->AddPlot(vtkChart::POINTS));
    p->SetInputData(table, 0, 1);
    const double* c = colors[colourOf[key.first] % 8];
    p->SetColor(static_cast<unsigned char>(255 * c[0]), static_cast<unsigned char>(255 * c[1]),
      static_cast<unsigned char>(255 * c[2]), 255);
    p->SetMarkerStyle(markers[markerOf[key.second] % 5]);
    p->SetMarkerSize(9);
    p->SetWidth(2.0);
    keep.push_back(table);
  }
  view->GetRenderWindow()->Render();
  writeImageFile(path, captureWindow(view->GetRenderWindow()), { "R", "G", "B" }, { { "Software", "lenssim " LENSSIM_VERSION },
    { "lenssim:command_line", commandLine } });
}
} // namespace

void addBenchCommand(CLI::App& app, int& exitCode, const std::string& commandLine)
{
  auto c = std::make_shared<BenchCli>();
  CLI::App* cmd = app.add_subcommand("bench",
    "Measure the speed/accuracy trade: every method and mode over sizes and knobs (PSF energy threshold eps,\n"
    "low-rank K, depth planes used, tile transform size, threads, pruning off) on a scene; a table (median time,\n"
    "speed-up and max/RMS error against direct, nodes used, PSF windows used, peak memory of each entry) as\n"
    "CSV, a picture of error against time, and each mode against an occlusion-correct ground truth\n"
    "(accumulation over the pupil; overall and at occlusion edges).\n"
    "--quick takes about 20 s; the default sizes a few minutes.");
  cmd->add_option("--lens", c->lens, "LENS (default builtin:progressive)");
  cmd->add_option("--scene", c->scene, "scene (default builtin:optometry)");
  CLI::Option* sizesOpt =
    cmd->add_option("--sizes", c->sizes, "square image sizes, comma list (default 256,512,1024; --quick 256,512)");
  cmd->add_flag("--quick", c->quick,
    "256 and 512 (unless --sizes says otherwise), at most 3 repetitions and 64 pupil points");
  CLI::Option* repsOpt =
    cmd->add_option("--repetitions", c->repetitions, "timed runs per entry, the median is reported (default 5)")
      ->check(wholeNumberIn(1, 1000));
  cmd->add_option("--out", c->out, "output folder for bench.csv and pareto.png (default ./lenssim-bench)");
  cmd->add_flag("!--no-ground-truth", c->groundTruth,
    "skip the occlusion-correct ground truth (accumulation over the pupil, the eye alone, geometric optics)");
  CLI::Option* samplesOpt = cmd->add_option("--samples", c->samples, "ground truth: pupil points (default 128; --quick 64)")
    ->check(wholeNumberIn(1, 100000));
  cmd->add_option("--pupil-mm", c->pupilMm,
       "ground truth: pupil diameter (default 4 mm; larger pupils blur more and stress occlusion edges)")
    ->check(numberIn(0.5, 12.0));
  cmd->add_option("--focus-m", c->focusM, "ground truth: the distance the eye is focused at (default 1 m)")
    ->check(numberIn(0.1, 1000.0));
  cmd->callback([c, &exitCode, commandLine, sizesOpt, repsOpt, samplesOpt]() {
    namespace fs = std::filesystem;
    std::vector<int> sizes;
    if (c->quick)
    {
      // --quick chooses what the user did not.
      if (!sizesOpt->count())
        c->sizes = "256,512";
      if (!repsOpt->count())
        c->repetitions = 3;
      if (!samplesOpt->count())
        c->samples = 64;
    }
    for (double v : parseAxisList(c->sizes, "--sizes"))
    {
      if (v < 32 || v > 4096)
        throw LensError("--sizes: each size 32 to 4096 pixels");
      sizes.push_back(static_cast<int>(v));
    }
    HeadlessDisplay display;
    std::vector<Row> rows;
    bool peakIsPerRow = false;
    std::vector<TruthRow> truth;
    const std::string staged = stagingFolderFor(c->out);
    fs::create_directories(staged);
    for (int size : sizes)
    {
      SimulatorOptions so;
      // The blur engines and their ground truth (pupil-sampled renders) see
      // the scene undistorted: colour and depth over the same directions.
      so.distortion = false;
      so.scene.scene = c->scene;
      so.lens = c->lens;
      so.width = so.height = size;
      Simulator sim(so, nullptr);
      const SimulatorFrame& f = sim.renderFrame();
      const PlanarImage color = f.original, depth = f.depth;
      const DisplayGeometry disp = sim.display();
      struct Config
      {
        BlurMethod method;
        BlurMode mode;
        int rank;
        double eps;
        bool prune = true;
        int fftSize = 0;   // tile transform size (0 = chosen)
        int threads = 0;   // 0 = all cores
        int planeStep = 1; // use every planeStep-th depth plane (and the last)
        double tolerance = 0; // adaptive
      };
      std::vector<Config> configs;
      for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
      {
        configs.push_back({ BlurMethod::Direct, mode, 0, 1e-4 });
        configs.push_back({ BlurMethod::FFT, mode, 0, 1e-4 });
      }
      configs.push_back({ BlurMethod::FFT, BlurMode::Gather, 0, 1e-4, false }); // what pruning saves
      configs.push_back({ BlurMethod::FFT, BlurMode::Gather, 0, 0.0 });
      configs.push_back({ BlurMethod::FFT, BlurMode::Gather, 0, 1e-2 });
      // Tile size, threads and the number of depth planes used.
      for (int n : { 128, 256, 512 })
        configs.push_back({ BlurMethod::FFT, BlurMode::Gather, 0, 1e-4, true, n });
      configs.push_back({ BlurMethod::FFT, BlurMode::Gather, 0, 1e-4, true, 0, 1 });
      configs.push_back({ BlurMethod::FFT, BlurMode::Gather, 0, 1e-4, true, 0, 0, 2 });
      for (int K : { 2, 4, 8, 16 })
        configs.push_back({ BlurMethod::LowRank, BlurMode::Gather, K, 1e-4 });
      // Adaptive at three tolerances, with the PSF threshold a tolerance
      // chooses (psfEpsForTolerance), gather and scatter.
      for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter })
        for (double T : { 1e-4, 1e-3, 1e-2 })
          configs.push_back({ BlurMethod::Adaptive, mode, 0, psfEpsForTolerance(T), true, 0, 0, 1, T });
      std::map<std::pair<int, int>, PlanarImage> reference; // (mode, eps*1e6) -> direct output
      std::map<int, double> directTime;
      for (const Config& cf : configs)
      {
        MemoryWatch memory;
        memory.start();
        auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(*sim.lens(), disp, { cf.eps, PSFScale::Local }));
        if (cf.planeStep > 1)
          grid = std::make_shared<PixelPSFGrid>(thinPlanes(*grid, cf.planeStep));
        if (cf.fftSize && cf.fftSize < std::max(grid->width, grid->height) + 8)
          continue; // a transform that cannot hold the support
        if (cf.fftSize && cf.fftSize > 2 * size)
          continue;
        BlurOptions bo;
        bo.method = cf.method;
        bo.mode = cf.mode;
        bo.rank = cf.rank;
        bo.prune = cf.prune;
        bo.fftSize = cf.fftSize;
        bo.tolerance = cf.tolerance;
        DepthDependentConvolution engine(grid, disp, bo);
        BlurStats stats;
        PlanarImage out = engine.apply(color, depth, &stats, cf.threads); // warm: spectra, plans
        const int reps = cf.method == BlurMethod::Direct ? std::max(1, c->repetitions / 2) : c->repetitions;
        std::vector<double> times;
        for (int i = 0; i < reps; ++i)
        {
          engine.recycle(std::move(out)); // as a frame loop does (apply, render, view)
          const auto t0 = std::chrono::steady_clock::now();
          out = engine.apply(color, depth, &stats, cf.threads);
          times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(times.begin(), times.end());
        Row r;
        r.scene = c->scene;
        r.size = size;
        r.method = blurMethodName(cf.method);
        r.mode = blurModeName(cf.mode);
        std::ostringstream knob;
        knob << "eps=" << cf.eps;
        if (cf.method == BlurMethod::LowRank)
          knob << " K=" << cf.rank;
        if (cf.method == BlurMethod::Adaptive)
          knob << " T=" << cf.tolerance;
        if (!cf.prune)
          knob << " unpruned";
        if (cf.fftSize)
          knob << " N=" << cf.fftSize;
        if (cf.threads)
          knob << " threads=" << cf.threads;
        if (cf.planeStep > 1)
          knob << " planes/" << cf.planeStep;
        r.knob = knob.str();
        r.medianS = times[times.size() / 2];
        r.nodes = stats.nodesUsed;
        r.peakRssMB = memory.peakMB();
        r.rowMB = memory.rowMB();
        peakIsPerRow = memory.resettable();
        r.windows = supportRangeText(stats);
        const int modeKey = static_cast<int>(cf.mode);
        if (cf.method == BlurMethod::Direct)
        {
          reference[{ modeKey, 100 }] = out;
          directTime[modeKey] = r.medianS;
        }
        // Errors against direct in the same mode at the default eps.
        auto it = reference.find({ modeKey, 100 });
        if (it != reference.end())
          maskedErrors(out, it->second, {}, r.maxErr, r.rmsErr);
        r.speedup = directTime.count(modeKey) ? directTime[modeKey] / r.medianS : 0;
        if (cf.method == BlurMethod::LowRank)
          r.bound = stats.lowRankErrorBound;
        if (cf.method == BlurMethod::Adaptive)
          r.bound = stats.adaptiveErrorBound;
        rows.push_back(r);
        std::cerr << "bench: " << size << " " << r.method << " " << r.mode << " " << r.knob << ": "
                  << r.medianS * 1000 << " ms\n";
      }
      {
        // The reference the speed goals are stated against: one spatially
        // invariant FFT convolution of the same frame with the grid's widest
        // PSF (InvariantConvolution.h).
        const auto grid = makePixelPSFs(*sim.lens(), disp, { 1e-4, PSFScale::Local });
        const size_t node = widestNode(grid);
        const InvariantConvolution inv(size, size, grid.psf(node, 0), grid.width, grid.height);
        PlanarImage out = inv.apply(color); // warm: plans
        std::vector<double> times;
        for (int i = 0; i < c->repetitions; ++i)
        {
          const auto t0 = std::chrono::steady_clock::now();
          out = inv.apply(color);
          times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(times.begin(), times.end());
        Row r;
        r.scene = c->scene;
        r.size = size;
        r.method = "invariant";
        r.mode = "-";
        r.knob = "widest PSF";
        r.medianS = times[times.size() / 2];
        r.speedup = directTime.count(0) ? directTime[0] / r.medianS : 0;
        r.maxErr = r.rmsErr = NAN; // not the same blur: no error
        r.windows = std::to_string(grid.width) + " x " + std::to_string(grid.height);
        rows.push_back(r);
        std::cerr << "bench: " << size << " invariant reference: " << r.medianS * 1000 << " ms\n";
      }
    }
    // Ground truth for defocus with occlusion: the eye alone focused at
    // --focus-m, accumulation over the pupil against each mode with geometric
    // PSFs of the same optics.
    if (c->groundTruth)
    {
      for (int size : sizes)
      {
        GroundTruthOptions go;
        go.samples = c->samples;
        go.focusM = c->focusM;
        go.pupilMm = c->pupilMm;
        SimulatorOptions so;
        // The blur engines and their ground truth (pupil-sampled renders) see
        // the scene undistorted: colour and depth over the same directions.
        so.distortion = false;
        so.scene.scene = c->scene;
        so.width = so.height = size;
        const double pixelArcmin = 2 * std::tan(so.fovH * M_PI / 360) / size * 180 * 60 / M_PI;
        so.lensModel = std::make_shared<const LensModel>(
          generateLens(eyeLensForGroundTruth(go, 3.5, std::max(0.25, pixelArcmin / 2))));
        Simulator sim(so, nullptr);
        const SimulatorFrame& f = sim.renderFrame();
        const PlanarImage color = f.original, depth = f.depth;
        const PlanarImage gt = renderGroundTruth(sim, go);
        writeColorImage((fs::path(staged) / ("groundtruth-" + std::to_string(size) + ".png")).string(), gt);
        auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(*so.lensModel, sim.display(), { 1e-4, PSFScale::Local }));
        const int margin = grid->radiusX() + 1;
        const std::vector<char> interior = interiorMask(size, size, margin);
        const std::vector<char> edges =
          occlusionEdges(depth, grid->radiusX(), sim.display().pixelTangent() / (go.pupilMm * 1e-3), margin);
        const double edgeShare =
          static_cast<double>(std::count(edges.begin(), edges.end(), 1)) / (static_cast<double>(size) * size);
        for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
        {
          BlurOptions bo;
          bo.method = BlurMethod::FFT;
          bo.mode = mode;
          const PlanarImage out = DepthDependentConvolution(grid, sim.display(), bo).apply(color, depth);
          TruthRow t;
          t.size = size;
          t.mode = blurModeName(mode);
          double edgeMax = 0;
          maskedErrors(out, gt, interior, t.maxErr, t.rmsErr);
          maskedErrors(out, gt, edges, edgeMax, t.edgeRms);
          t.edgeShare = edgeShare;
          truth.push_back(t);
          // Where they differ: |mode - truth|, 10x, as a picture.
          PlanarImage diff(out.width, out.height, 3);
          for (size_t i = 0; i < diff.data.size(); ++i)
            diff.data[i] = std::min(1.0f, 10.0f * std::abs(out.data[i] - gt.data[i]));
          writeColorImage((fs::path(staged) / ("truth-diff-" + t.mode + "-" + std::to_string(size) + ".png")).string(), diff);
          std::cerr << "bench: ground truth " << size << " " << t.mode << ": max " << t.maxErr << " rms " << t.rmsErr
                    << " at occlusion edges " << t.edgeRms << "\n";
        }
      }
    }
    auto orEmpty = [](double v) {
      std::ostringstream o;
      if (!std::isnan(v))
        o << v;
      return o.str();
    };
    std::ostringstream csv, table;
    csv << "scene,size_px,method,mode,knobs,median_time_s,speedup_vs_direct,max_error_rel_peak,rms_error_rel_peak,"
           "error_bound_rel_max_colour,nodes_used,psf_windows_px,peak_memory_MB,row_memory_MB\n";
    table << std::left << std::setw(6) << "size" << std::setw(11) << "method" << std::setw(9) << "mode"
          << std::setw(16) << "knobs" << std::right << std::setw(12) << "median ms" << std::setw(10) << "speed-up"
          << std::setw(12) << "max err" << std::setw(12) << "rms err" << std::setw(16) << "windows px" << std::setw(9)
          << "peak MB" << std::setw(8) << "row MB" << "\n";
    for (const Row& r : rows)
    {
      csv << r.scene << "," << r.size << "," << r.method << "," << r.mode << "," << r.knob << "," << r.medianS
          << "," << r.speedup << "," << orEmpty(r.maxErr) << "," << orEmpty(r.rmsErr) << "," << (r.bound >= 0 ? std::to_string(r.bound) : "")
          << "," << r.nodes << "," << r.windows << "," << r.peakRssMB << "," << r.rowMB << "\n";
      std::ostringstream errs; // the invariant reference is another blur: no error
      if (std::isnan(r.maxErr))
        errs << std::setw(12) << "-" << std::setw(12) << "-";
      else
        errs << std::scientific << std::setprecision(1) << std::setw(12) << r.maxErr << std::setw(12) << r.rmsErr;
      table << std::left << std::setw(6) << r.size << std::setw(11) << r.method << std::setw(9) << r.mode
            << std::setw(16) << r.knob << std::right << std::fixed << std::setprecision(2) << std::setw(12)
            << r.medianS * 1000 << std::setw(10) << std::setprecision(1) << r.speedup << errs.str() << std::fixed
            << std::setw(16) << r.windows << std::setprecision(0) << std::setw(9) << r.peakRssMB << std::setw(8)
            << r.rowMB << "\n";
    }
    std::ofstream(fs::path(staged) / "bench.csv") << csv.str();
    if (!truth.empty())
    {
      std::ostringstream tcsv;
      tcsv << "size_px,mode,pupil_mm,focus_m,max_error_rel_peak,rms_error_rel_peak,edge_rms_error_rel_peak,"
              "edge_pixel_share\n";
      table << "\nagainst the ground truth (the eye alone, " << c->pupilMm << " mm pupil, focused at " << c->focusM
            << " m, " << c->samples << " pupil points, geometric PSFs every 1/8 D; errors away from the border; "
            << "edges: pixels near a depth step whose blur disks differ by a pixel or more):\n";
      for (const TruthRow& t : truth)
      {
        tcsv << t.size << "," << t.mode << "," << c->pupilMm << "," << c->focusM << "," << t.maxErr << "," << t.rmsErr
             << "," << t.edgeRms << "," << t.edgeShare << "\n";
        table << std::left << std::setw(6) << t.size << std::setw(9) << t.mode << std::right << std::scientific
              << std::setprecision(2) << " max " << t.maxErr << "  rms " << t.rmsErr << "  rms at edges "
              << t.edgeRms << std::fixed << std::setprecision(1) << " (" << 100 * t.edgeShare << "% of pixels)\n";
      }
      std::ofstream(fs::path(staged) / "ground-truth.csv") << tcsv.str();
    }
    plot(rows, (fs::path(staged) / "pareto.png").string(), commandLine);
    replaceFolder(staged, c->out);
    std::cout << table.str() << "bench: wrote " << c->out << "/bench.csv and pareto.png (errors relative to the "
              << "direct result's peak, same mode; "
              << (peakIsPerRow ? "peak MB: resident high-water mark during the entry, row MB: what the entry added"
                               : "peak MB: the process's maximum so far (this kernel cannot reset it per entry)")
              << ")\n";
    exitCode = 0;
  });
}
} // namespace lenssim
