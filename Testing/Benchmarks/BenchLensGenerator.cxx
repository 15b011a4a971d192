// Google Benchmark: generating lens models (the goal: the default
// progressive grid, about 9 x 9 x 7 PSFs, in under 10 s on this machine).
// Run by hand: build/Testing/Benchmarks/BenchLensGenerator --benchmark_repetitions=5
#include "LensGenerator.h"

#include <benchmark/benchmark.h>

using namespace lenssim;

static void generate(benchmark::State& state, LensPreset preset, bool rgb)
{
  LensGeneratorOptions o;
  o.preset = preset;
  if (rgb)
    o.wavelengthsNm = { 610, 550, 465 };
  size_t nodes = 0;
  for (auto _ : state)
  {
    LensModel m = generateLens(o);
    nodes = m.nodeCount();
    benchmark::DoNotOptimize(m.psfs.data());
  }
  state.counters["nodes"] = static_cast<double>(nodes);
}
BENCHMARK_CAPTURE(generate, progressive_default, LensPreset::Progressive, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(generate, progressive_rgb, LensPreset::Progressive, true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(generate, paper, LensPreset::Paper, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(generate, single_vision, LensPreset::SingleVision, false)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
