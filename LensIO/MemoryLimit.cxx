#include "MemoryLimit.h"

#include "LensError.h"

#include <atomic>
#include <cmath>
#include <malloc.h>
#include <unistd.h>

namespace lenssim
{
namespace
{
size_t physicalBytes()
{
  const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGESIZE);
  return pages > 0 && size > 0 ? static_cast<size_t>(pages) * static_cast<size_t>(size) : (size_t(8) << 30);
}

std::atomic<size_t>& limit()
{
  static std::atomic<size_t> l{ static_cast<size_t>(physicalBytes() * 0.8) };
  return l;
}
} // namespace

size_t memoryLimitBytes()
{
  return limit().load();
}

void setMemoryLimitBytes(size_t bytes)
{
  limit().store(bytes);
}

void checkMemory(double bytes, const std::string& what)
{
  const double l = static_cast<double>(memoryLimitBytes());
  if (bytes > l)
  {
    throw LensError(what + " needs about " + std::to_string(static_cast<long long>(std::ceil(bytes / 1048576.0))) +
      " MB, more than the limit of " + std::to_string(static_cast<long long>(l / 1048576.0)) +
      " MB (--max-memory MB sets it)");
  }
}
void keepFreedMemoryInProcess()
{
#ifdef M_MMAP_THRESHOLD
  mallopt(M_MMAP_THRESHOLD, 32 << 20); // glibc's largest
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}
} // namespace lenssim
