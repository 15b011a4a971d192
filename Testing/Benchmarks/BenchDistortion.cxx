// Google Benchmark: the progressive surface solve, and the distortion warp
// per frame at 512 and 1024 through the default progressive lens, beside the
// same warp without a lens (a plain resample: the reference in the same run),
// and the warp of a scene's frame (warpScene: through the built-in lens's
// one deviation, and through an --rgb lens's three).
// Run by hand: build/Testing/Benchmarks/BenchDistortion --benchmark_repetitions=3
#include "DistortionWarp.h"
#include "LensSource.h"
#include "BenchMain.h"

#include <benchmark/benchmark.h>

#include <memory>

using namespace lenssim;

static void solveSurface(benchmark::State& state, ProgressiveStyle style)
{
  ProgressiveParams p;
  p.style = style;
  for (auto _ : state)
  {
    ProgressiveDesign d(p);
    benchmark::DoNotOptimize(d.surface().at(0, 0));
  }
  state.counters["nodes"] = static_cast<double>(ProgressiveDesign(p).surface().size()) * ProgressiveDesign(p).surface().size();
}
BENCHMARK_CAPTURE(solveSurface, soft, ProgressiveStyle::Soft)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(solveSurface, hard, ProgressiveStyle::Hard)->Unit(benchmark::kMillisecond);

static void warp(benchmark::State& state, bool lens)
{
  static const ProgressiveDesign design{ ProgressiveParams{} };
  LensDeviation::Options o;
  o.fittingCrossYMm = 4.0;
  o.design = lens ? &design : nullptr;
  const LensDeviation dev(o);
  const int n = static_cast<int>(state.range(0));
  const DisplayGeometry out{ n, n, 60.0 };
  const DisplayGeometry in{ n + n / 8, n + n / 8, requiredInputFov(dev, out) };
  PlanarImage colour(in.width, in.height, 3), depth(in.width, in.height, 1);
  for (size_t i = 0; i < colour.data.size(); ++i)
    colour.data[i] = static_cast<float>(i % 17) / 16.0f;
  for (size_t i = 0; i < depth.data.size(); ++i)
    depth.data[i] = 0.4f + static_cast<float>(i % 7);
  PlanarImage c2, d2;
  // What a frame costs once the per-pixel plan is kept (the lens moves with
  // the head), and what making the plan costs on top (the first frame).
  const WarpPlan plan = makeWarpPlan({ &dev }, in, out);
  for (auto _ : state)
  {
    if (state.range(1))
      warpToEyeDirections(colour, depth, in, { &dev }, out, c2, d2);
    else
      warpToEyeDirections(plan, colour, depth, c2, d2);
    benchmark::DoNotOptimize(c2.data.data());
  }
}
// Args: size, and 1 to make the plan every frame (0: kept).
BENCHMARK_CAPTURE(warp, progressive, true)->Args({ 512, 0 })->Args({ 1024, 0 })->Args({ 512, 1 })->Args({ 1024, 1 })
  ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(warp, no_lens, false)->Args({ 512, 0 })->Args({ 1024, 0 })->Unit(benchmark::kMillisecond);

// The frame `lenssim render` and `view` warp: the built-in progressive lens
// has one deviation for every colour channel (one_deviation: each sample's
// place serves the three channels); a lens made with --rgb has one per
// channel (rgb: 610, 550 and 465 nm through a dispersive material), so each
// channel finds its own place and samples apart. The depth is a scene's,
// planes at a few distances with edges between them (a depth changing at
// every pixel, as above, is the worst case of the depth fixed point, not a
// scene's).
static void warpScene(benchmark::State& state, bool rgb)
{
  static const ProgressiveDesign design{ ProgressiveParams{} };
  std::vector<LensDeviation> devs;
  for (double wl : { 610.0, 550.0, 465.0 })
  {
    if (!rgb && wl != 550.0)
      continue;
    LensDeviation::Options o;
    o.fittingCrossYMm = 4.0;
    o.design = &design;
    o.scale = dispersionScale(1.6, 42, wl);
    devs.emplace_back(o);
  }
  std::vector<const DeviationModel*> perChannel;
  for (const auto& d : devs)
    perChannel.push_back(&d);
  const int n = static_cast<int>(state.range(0));
  const DisplayGeometry out{ n, n, 60.0 };
  const DisplayGeometry in = marginGeometry(out, requiredMarginPx(perChannel, out));
  PlanarImage colour(in.width, in.height, 3), depth(in.width, in.height, 1);
  for (size_t i = 0; i < colour.data.size(); ++i)
    colour.data[i] = static_cast<float>(i % 17) / 16.0f;
  for (int r = 0; r < in.height; ++r)
    for (int c = 0; c < in.width; ++c)
      depth.at(0, r, c) = r < in.height / 3 ? 5.0f : (c < in.width / 2 ? 0.7f : 0.4f + 0.1f * r / in.height);
  const WarpPlan plan = makeWarpPlan(perChannel, in, out);
  PlanarImage c2, d2;
  for (auto _ : state)
  {
    warpToEyeDirections(plan, colour, depth, c2, d2);
    benchmark::DoNotOptimize(c2.data.data());
  }
}
BENCHMARK_CAPTURE(warpScene, one_deviation, false)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(warpScene, rgb, true)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);

// The plan a single image's warp makes first (`lenssim apply`, and the first
// frame of `render` and `view`): through the built-in progressive lens's
// stored deviation map, as apply reads it, on an input of the output's
// geometry.
static void warpPlanStored(benchmark::State& state)
{
  static const LensModel lens = loadLens("builtin:progressive", nullptr);
  const StoredDeviation d = storedDeviation(lens, 3);
  const int n = static_cast<int>(state.range(0));
  const DisplayGeometry display{ n, n, 60.0 };
  for (auto _ : state)
  {
    const WarpPlan plan = makeWarpPlan(d.perChannel, display, display);
    benchmark::DoNotOptimize(plan.exit.data());
  }
}
BENCHMARK(warpPlanStored)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);


int main(int argc, char** argv)
{
  return runBenchmarks(argc, argv); // BenchMain.h: the allocator as lenssim's
}

