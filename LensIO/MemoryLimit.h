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
} // namespace lenssim
