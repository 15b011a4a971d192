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
// Sets up glibc's malloc as the program's first step (lenssim's main, the
// benchmarks'):
// - freed memory stays in the process for reuse: every frame frees and
//   allocates the same large buffers (its weights, images, the tiles' work
//   arrays), and glibc handed blocks beyond 128 KB back to the system when
//   freed, so each reuse faulted in fresh zeroed pages (an exact fft frame
//   at 1024 x 1024 took 144 ms instead of 61 here: Benchmarks.md). Blocks up
//   to 32 MB come from the heap, which gives its top back beyond 1 GB free.
// - the heap on 2 MB pages: one run touches a few hundred MB of fresh memory
//   (the frame's pictures, the warp plan, the PSF spectra, Mesa's
//   framebuffers), and each first touch of a 4 KB page is a fault, dear on
//   a virtual machine. The heap reserves 768 MB of address space ahead
//   (nothing resident until used; no reserve under strict overcommit,
//   where address space counts as memory) with transparent huge pages asked for
//   over it (madvise; Debian's kernels default to that mode). It serves the
//   main thread, which allocates most of a frame's large blocks; worker
//   threads keep their own arenas. Benchmarks.md, "The allocator".
//   glibc's own `glibc.malloc.hugetlb` tunable would do it too, but it is
//   read only when a process starts.
void setUpAllocator();
// The calling thread's malloc arena on 2 MB pages too, once per thread,
// after setUpAllocator (before it, and on the main thread, nothing): what
// glibc's `glibc.malloc.hugetlb` tunable does for every arena, which it
// reads only when a process starts. A worker thread's arena grows while a
// moving camera's frames keep making bases and spectra that stay (they come
// between the tiles' work arrays, which then land on untouched memory),
// each 4 KB page a fault of about 10 us on a virtual machine: the first
// frames of render's pan at 1024 x 1024 blurred 19 instead of 24 ms with
// the tunable (Benchmarks.md, "The allocator"). The engine calls it from
// every thread that runs its parallel loops.
void adviseThreadHeap();
// Whether the mapping that holds `p` has huge pages asked for (the "hg" of
// its VmFlags in /proc/self/smaps).
bool hasHugePageAdvice(const void* p);
// Whether `p` lies in the heap's mapping with huge pages asked for (the
// "hg" of its VmFlags in /proc/self/smaps).
bool onHugePageHeap(const void* p);
// Gives freed memory back to the system now (`lenssim bench` resets its
// memory peak per row, so that each row counts its own), and reserves the
// heap's huge-page address space again.
void returnFreedMemory();
} // namespace lenssim
