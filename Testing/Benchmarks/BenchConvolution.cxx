// Google Benchmark: the convolution engine's methods side by side in one run
// (issue figures are ratios within one run). Not a test: run by hand,
//   build/Testing/Benchmarks/BenchConvolution --benchmark_repetitions=5
// RGB float images throughout.
#include "DepthDependentConvolution.h"
#include "InvariantConvolution.h"
#include "LensGenerator.h"
#include "ColorImage.h"
#include "LensSource.h"
#include "BenchMain.h"

#include <benchmark/benchmark.h>
#include <fftw3.h>

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <map>
#include <memory>
#include <random>

using namespace lenssim;

namespace
{
// A grid of pixel PSFs of size S x S (odd): defocus-like disks whose radius
// varies over the grid, so no two nodes are alike.
std::shared_ptr<PixelPSFGrid> diskGrid(int nh, int nv, int nd, int S, double fov)
{
  auto g = std::make_shared<PixelPSFGrid>();
  for (int i = 0; i < nh; ++i)
    g->hAnglesDeg.push_back(nh == 1 ? 0 : -fov / 2 + fov * i / (nh - 1));
  for (int i = 0; i < nv; ++i)
    g->vAnglesDeg.push_back(nv == 1 ? 0 : -fov / 2 + fov * i / (nv - 1));
  g->depthAxis = DepthAxis::VergenceD;
  for (int i = 0; i < nd; ++i)
    g->depths.push_back(i * 3.5 / std::max(1, nd - 1));
  g->width = g->height = S;
  g->channels = 1;
  const size_t n = static_cast<size_t>(nh) * nv * nd;
  g->scaleX.assign(n, 1);
  g->scaleY.assign(n, 1);
  g->energyKept.assign(n, 1);
  for (size_t k = 0; k < n; ++k)
  {
    PlanarImage p(S, S, 1);
    const double R = (S / 2) * (0.35 + 0.65 * ((k * 7919) % 13) / 12.0);
    double sum = 0;
    for (int r = 0; r < S; ++r)
      for (int c = 0; c < S; ++c)
      {
        const double d = std::hypot(r - S / 2, c - S / 2);
        const double v = d <= R ? 1.0 + 0.2 * std::cos(d) : 0.0;
        p.at(0, r, c) = static_cast<float>(v);
        sum += v;
      }
    for (float& v : p.data)
      v = static_cast<float>(v / sum);
    g->psfs.push_back(p);
  }
  return g;
}

PlanarImage randomColor(int W, int H)
{
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0, 1);
  PlanarImage img(W, H, 3);
  for (float& v : img.data)
    v = u(rng);
  return img;
}

// Depth ramping from `nearM` at the left edge to `farM` at the right.
PlanarImage rampDepth(int W, int H, double nearM, double farM)
{
  PlanarImage d(W, H, 1);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c)
      d.at(0, r, c) = static_cast<float>(nearM + (farM - nearM) * c / (W - 1.0));
  return d;
}

struct Setup
{
  std::shared_ptr<PixelPSFGrid> grid;
  DisplayGeometry display;
  PlanarImage color, depth;
};

Setup& setup(const std::string& which, int size)
{
  static std::map<std::string, Setup> cache;
  const std::string key = which + std::to_string(size);
  auto it = cache.find(key);
  if (it != cache.end())
    return it->second;
  Setup s;
  if (which == "grid332")
  {
    // 3 x 3 x 2 grid of 80 x 80 pixel PSFs (81, odd), 40 degree field.
    s.display = { size, size, 40 };
    s.grid = diskGrid(3, 3, 2, 81, 40);
    s.depth = rampDepth(size, size, 0.3, 6.0);
  }
  else if (which == "grid998")
  {
    // 9 x 9 x 8 grid of 80 x 80 PSFs over a 60 degree field, depth ramp
    // 0.3 m (left) to 6 m (right).
    s.display = { size, size, 60 };
    s.grid = diskGrid(9, 9, 8, 81, 60);
    s.depth = rampDepth(size, size, 0.3, 6.0);
  }
  else if (which == "paper")
  {
    s.display = { size, size, 40 };
    const LensModel lens = loadLens("builtin:paper", nullptr);
    s.grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, s.display, {}));
    s.depth = rampDepth(size, size, 0.5, 6.0);
  }
  else if (which == "optometry" || which == "optometry_eps")
  {
    // A frame of the optometry scene rendered by `lenssim render --size
    // NxN --fov-h 60 --no-distortion --out $LENSSIM_BENCH_RENDERS/N`,
    // through the built-in progressive lens; "optometry_eps" prepares the
    // PSFs with adaptive's eps at T = 1e-3 (T / 60), as apply and render do.
    const char* dir = std::getenv("LENSSIM_BENCH_RENDERS");
    if (!dir)
      throw std::runtime_error("optometry: set LENSSIM_BENCH_RENDERS (see BenchConvolution.cxx)");
    const std::string folder = std::string(dir) + "/" + std::to_string(size);
    s.display = { size, size, 60 };
    const LensModel lens = loadLens("builtin:progressive", nullptr);
    PixelPSFOptions po;
    if (which == "optometry_eps")
      po.eps = psfEpsForTolerance(1e-3);
    s.grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, s.display, po));
    s.color = readColorImage(folder + "/original.png");
    s.depth = readDepthImage(folder + "/depth.exr");
    return cache[key] = std::move(s);
  }
  s.color = randomColor(size, size);
  return cache[key] = std::move(s);
}

void run(benchmark::State& state, const std::string& which, BlurMethod method, BlurMode mode = BlurMode::Gather,
  double tolerance = 0, bool spatialTiles = true, bool flatTiles = true)
{
  const int size = static_cast<int>(state.range(0));
  Setup& s = setup(which, size);
  BlurOptions o;
  o.method = method;
  o.mode = mode;
  o.tolerance = tolerance;
  o.spatialTiles = spatialTiles;
  o.flatTiles = flatTiles;
  DepthDependentConvolution engine(s.grid, s.display, o);
  BlurStats stats;
  engine.apply(s.color, s.depth, &stats); // spectra prepared once per lens and display
  for (auto _ : state)
  {
    PlanarImage out = engine.apply(s.color, s.depth);
    benchmark::DoNotOptimize(out.data.data());
    engine.recycle(std::move(out)); // as the frame loops do (apply, render, view)
  }
  const double pixels = static_cast<double>(size) * size;
  state.counters["us_per_pixel"] = benchmark::Counter(pixels, benchmark::Counter::kIsIterationInvariantRate |
      benchmark::Counter::kInvert);
  state.counters["psf_px"] = s.grid->width;
  state.counters["tiles"] = static_cast<double>(stats.tiles);
  state.counters["fft_n"] = stats.fftSize;
  state.counters["nodes"] = static_cast<double>(stats.nodesUsed);
  if (method == BlurMethod::Adaptive)
  {
    // The share of fft's kernel transforms it ran, and the bound it met.
    state.counters["transform_share"] = stats.adaptiveTransformShare;
    state.counters["bound"] = stats.adaptiveErrorBound;
    state.counters["tiles_in_space"] = static_cast<double>(stats.adaptiveSpatialTiles);
    state.counters["tiles_flat"] = static_cast<double>(stats.adaptiveFlatTiles);
    state.counters["tiles_on_colour_axes"] = static_cast<double>(stats.adaptiveAxesTiles);
    state.counters["colour_axes_flat"] = static_cast<double>(stats.adaptiveFlatAxes);
  }
}

// A single image's first frame, as `lenssim apply` of one image waits for
// it: a fresh engine each iteration, so each makes its kernel spectra and
// (adaptive) its tiles' bases again. The FFTW plans stay with the process,
// as the wisdom file keeps them across runs of apply; the memory comes back
// from the engine before (a fresh process would also fault it in).
void firstFrame(benchmark::State& state, const std::string& which, BlurMethod method, double tolerance = 0)
{
  const int size = static_cast<int>(state.range(0));
  Setup& s = setup(which, size);
  BlurOptions o;
  o.method = method;
  o.tolerance = tolerance;
  DepthDependentConvolution(s.grid, s.display, o).apply(s.color, s.depth); // the plans, once
  for (auto _ : state)
  {
    DepthDependentConvolution engine(s.grid, s.display, o);
    PlanarImage out = engine.apply(s.color, s.depth);
    benchmark::DoNotOptimize(out.data.data());
  }
}

// The reference: one spatially invariant convolution of the same RGB image
// with one PSF of the same support, by whole-image FFT (FFTW r2c/c2r).
void invariantFFT(benchmark::State& state, const std::string& which)
{
  const int size = static_cast<int>(state.range(0));
  Setup& s = setup(which, size);
  // The reference of the speed goals (InvariantConvolution.h): the same RGB
  // frame, one PSF of the grid's support, the spectrum made beforehand.
  const InvariantConvolution inv(size, size, s.grid->psf(widestNode(*s.grid), 0), s.grid->width, s.grid->height);
  PlanarImage out;
  for (auto _ : state)
  {
    out = inv.apply(s.color);
    benchmark::DoNotOptimize(out.data.data());
  }
  state.counters["fft_n"] = inv.transformSide();
}
} // namespace

BENCHMARK_CAPTURE(run, grid332_direct, std::string("grid332"), BlurMethod::Direct)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(run, grid332_fft, std::string("grid332"), BlurMethod::FFT)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(invariantFFT, grid332_invariant, std::string("grid332"))->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, grid332_adaptive_1e-3, std::string("grid332"), BlurMethod::Adaptive, BlurMode::Gather, 1e-3)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, grid332_adaptive_1e-2, std::string("grid332"), BlurMethod::Adaptive, BlurMode::Gather, 1e-2)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, grid998_direct, std::string("grid998"), BlurMethod::Direct)->Arg(1024)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(run, grid998_fft, std::string("grid998"), BlurMethod::FFT)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(invariantFFT, grid998_invariant, std::string("grid998"))->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, grid998_adaptive_1e-3, std::string("grid998"), BlurMethod::Adaptive, BlurMode::Gather, 1e-3)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, grid998_adaptive_1e-2, std::string("grid998"), BlurMethod::Adaptive, BlurMode::Gather, 1e-2)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, paper_direct, std::string("paper"), BlurMethod::Direct)->Arg(1024)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(run, paper_fft, std::string("paper"), BlurMethod::FFT)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(invariantFFT, paper_invariant, std::string("paper"))->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, paper_adaptive_1e-3, std::string("paper"), BlurMethod::Adaptive, BlurMode::Gather, 1e-3)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, paper_adaptive_1e-2, std::string("paper"), BlurMethod::Adaptive, BlurMode::Gather, 1e-2)->Arg(1024)->Unit(benchmark::kMillisecond);

// The optometry scene (needs LENSSIM_BENCH_RENDERS; run with
// --benchmark_filter=optometry): exact fft against adaptive at T = 1e-3 on
// the PSFs that T prepares; adaptive without its flat tiles, and on its
// bases alone (neither flat nor spatial tiles).
BENCHMARK_CAPTURE(run, optometry_fft, std::string("optometry"), BlurMethod::FFT)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, optometry_eps_adaptive_1e-3, std::string("optometry_eps"), BlurMethod::Adaptive, BlurMode::Gather, 1e-3)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, optometry_eps_adaptive_1e-3_no_flat, std::string("optometry_eps"), BlurMethod::Adaptive, BlurMode::Gather, 1e-3, true, false)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, optometry_eps_adaptive_1e-3_bases_only, std::string("optometry_eps"), BlurMethod::Adaptive, BlurMode::Gather, 1e-3, false, false)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(invariantFFT, optometry_invariant, std::string("optometry"))->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(firstFrame, optometry_fft, std::string("optometry"), BlurMethod::FFT)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(firstFrame, optometry_eps_adaptive_1e-3, std::string("optometry_eps"), BlurMethod::Adaptive, 1e-3)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv)
{
  return runBenchmarks(argc, argv); // BenchMain.h: the allocator as lenssim's
}
