#pragma once
// The memory a run may use, so that sizes that would not fit are refused up
// front with the estimate and the limit (`--max-memory`), never killed by
// the operating system halfway. Default: 80% of the machine's physical memory.
#include <cstddef>
#include <string>

namespace lenssim
{
size_t memoryLimitBytes();
void setMemoryLimitBytes(size_t bytes);
// Throws LensError "<what> needs about N MB, more than the limit of M MB
// (--max-memory)" when `bytes` exceeds the limit.
void checkMemory(double bytes, const std::string& what);
// Keeps freed memory in the process for reuse (the program's first step:
// lenssim's main, the benchmarks'). Every frame allocates and frees the same
// large buffers (its weights, images, the tiles' work arrays); glibc hands
// blocks beyond 128 KB back to the system when they are freed, and each
// reuse then faults in fresh zeroed pages, which costs most in a virtual
// machine: an exact fft frame at 1024 x 1024 took 144 ms instead of 61 here
// (Benchmarks.md). Blocks up to 32 MB now come from the heap, and the heap
// gives its top back beyond 1 GB free only.
void keepFreedMemoryInProcess();
} // namespace lenssim
