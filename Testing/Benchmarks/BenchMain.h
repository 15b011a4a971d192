#pragma once
// The benchmarks' main: the allocator set up as lenssim's main does (freed
// frame buffers stay in the process, the heap on huge pages), so that a row
// measures what lenssim would, not a page fault per 4 KB of every fresh
// buffer (on this virtual machine a plan made per frame read 134 ms at 1024
// without it, 84 with it, as in lenssim).
#include "MemoryLimit.h"

#include <benchmark/benchmark.h>

namespace lenssim
{
inline int runBenchmarks(int argc, char** argv)
{
  setUpAllocator();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv))
    return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
} // namespace lenssim
