#include "MemoryLimit.h"

#include "LensError.h"

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <malloc.h>
#include <string>
#include <sys/mman.h>
#include <utility>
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
namespace
{
constexpr size_t kHeapReserve = size_t(768) << 20;

// A mapping's first line in /proc/self/maps and smaps, "lo-hi perms ...":
// its address range. False for smaps' field lines ("Size: ...").
bool mappingRange(const std::string& line, uintptr_t& lo, uintptr_t& hi)
{
  unsigned long long a = 0, b = 0;
  char dash = 0;
  if (std::sscanf(line.c_str(), "%llx%c%llx", &a, &dash, &b) != 3 || dash != '-')
    return false;
  lo = static_cast<uintptr_t>(a);
  hi = static_cast<uintptr_t>(b);
  return true;
}

bool isHeapLine(const std::string& line)
{
  return line.size() > 6 && line.compare(line.size() - 6, 6, "[heap]") == 0;
}

// Whether a maps line names no file (anonymous memory: a heap of malloc's).
bool isAnonymousLine(const std::string& line)
{
  std::istringstream fields(line);
  std::string f;
  int n = 0;
  while (fields >> f)
    ++n;
  return n == 5;
}

std::atomic<bool>& threadHeapAdvice()
{
  static std::atomic<bool> on{ false };
  return on;
}

// glibc's arenas other than the main one live in heaps it maps HEAP_MAX_SIZE
// long and aligned to it (twice the largest mmap threshold: 64 MB on 64-bit),
// so a block's heap starts at its address rounded down (glibc's heap_for_ptr).
constexpr uintptr_t kArenaHeapBytes = uintptr_t(64) << 20;

// Whether the mapping holding address a (the main heap's only, with
// heapOnly) has huge pages asked for: the "hg" of its VmFlags in
// /proc/self/smaps.
bool hugePageAdvice(uintptr_t a, bool heapOnly)
{
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool holds = false;
  uintptr_t lo = 0, hi = 0;
  while (std::getline(smaps, line))
  {
    if (mappingRange(line, lo, hi))
      holds = a >= lo && a < hi && (!heapOnly || isHeapLine(line));
    else if (holds && line.rfind("VmFlags:", 0) == 0)
      return (line + " ").find(" hg ") != std::string::npos;
  }
  return false;
}

// The main heap's mapping ([heap] in /proc/self/maps), or {0, 0}.
std::pair<uintptr_t, uintptr_t> heapMapping()
{
  std::ifstream maps("/proc/self/maps");
  std::string line;
  uintptr_t lo = 0, hi = 0;
  while (std::getline(maps, line))
    if (isHeapLine(line) && mappingRange(line, lo, hi))
      return { lo, hi };
  return { 0, 0 };
}

// Grows the heap's mapping by kHeapReserve of address space (nothing is
// touched, so nothing becomes resident) and asks for huge pages over all of
// it: every block served from it later faults in 2 MB at a time.
void reserveHugePageHeap()
{
#if defined(M_TOP_PAD) && defined(MADV_HUGEPAGE)
  // A block larger than the heap's free top makes malloc extend the heap by
  // it plus the top pad; freed, it stays as the heap's top (below the trim
  // threshold). volatile: the compiler may not drop the pair.
  void* volatile block = std::malloc(size_t(16) << 20);
  std::free(block);
  const auto heap = heapMapping();
  if (heap.second > heap.first)
    madvise(reinterpret_cast<void*>(heap.first), heap.second - heap.first, MADV_HUGEPAGE);
#endif
}
} // namespace

void setUpAllocator()
{
#ifdef M_MMAP_THRESHOLD
  mallopt(M_MMAP_THRESHOLD, 32 << 20); // glibc's largest
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // The main thread's heap on huge pages. The worker threads keep arenas of
  // their own (on 4 KB pages): with one arena for all (M_ARENA_MAX 1), the
  // blur's tiles waited on its lock (a steady 1024 x 1024 frame's blur
  // 0.045 -> 0.057 s), and most of a frame's large blocks come from the main
  // thread anyway.
  // Where the kernel accounts every byte of address space (strict
  // overcommit, vm.overcommit_memory = 2, as on some clusters) a reserve
  // would count as memory taken, once per process: there the heap is
  // advised as it is, without one.
  int overcommit = 0;
  std::ifstream("/proc/sys/vm/overcommit_memory") >> overcommit;
  if (overcommit != 2)
    mallopt(M_TOP_PAD, static_cast<int>(kHeapReserve));
  reserveHugePageHeap();
  threadHeapAdvice() = true;
#endif
}

void adviseThreadHeap()
{
#ifdef MADV_HUGEPAGE
  thread_local bool done = false;
  if (done || !threadHeapAdvice().load(std::memory_order_relaxed))
    return;
  done = true;
  // A block beyond the thread cache's sizes (1032 bytes) comes from this
  // thread's arena, not from a block another thread freed into its cache.
  void* volatile block = std::malloc(4096);
  const auto a = reinterpret_cast<uintptr_t>(static_cast<void*>(block));
  std::free(block);
  const uintptr_t base = a & ~(kArenaHeapBytes - 1), end = base + kArenaHeapBytes;
  // Advised only where that range is anonymous memory, mapped without a gap
  // and not the main heap (which has its advice): where it can be an
  // arena's heap. /proc/self/maps lists the mappings by address.
  std::ifstream maps("/proc/self/maps");
  std::string line;
  uintptr_t lo = 0, hi = 0, covered = base;
  while (covered < end && std::getline(maps, line))
  {
    if (!mappingRange(line, lo, hi) || hi <= covered)
      continue;
    if (lo > covered || isHeapLine(line) || !isAnonymousLine(line))
      return;
    covered = hi;
  }
  if (covered >= end)
    madvise(reinterpret_cast<void*>(base), kArenaHeapBytes, MADV_HUGEPAGE);
#endif
}

bool hasHugePageAdvice(const void* p)
{
  return hugePageAdvice(reinterpret_cast<uintptr_t>(p), false);
}

bool onHugePageHeap(const void* p)
{
  return hugePageAdvice(reinterpret_cast<uintptr_t>(p), true);
}

void returnFreedMemory()
{
  malloc_trim(0);
  // The trim gave the heap's top back, huge-page advice included: reserve it again.
  reserveHugePageHeap();
}
} // namespace lenssim
