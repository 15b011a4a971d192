#include "ImageFile.h"
#include "LensError.h"
#include "MemoryLimit.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <fstream>
#include <thread>
#include <vector>

using namespace lenssim;

TEST(MemoryLimit, RefusesUpFrontWithTheEstimateAndTheLimit)
{
  const size_t saved = memoryLimitBytes();
  EXPECT_GT(saved, size_t(64) << 20); // a real default
  setMemoryLimitBytes(size_t(100) << 20);
  EXPECT_NO_THROW(checkMemory(50.0 * 1048576, "x"));
  try
  {
    checkMemory(300.0 * 1048576, "blurring a frame");
    FAIL();
  }
  catch (const LensError& e)
  {
    const std::string m = e.what();
    EXPECT_NE(m.find("blurring a frame needs about 300 MB, more than the limit of 100 MB"), std::string::npos) << m;
  }
  // Image headers are checked before their pixels are allocated.
  test::TempDir dir;
  PlanarImage img(512, 512, 3);
  writeImageFile(dir.str("big.exr"), img, { "R", "G", "B" });
  setMemoryLimitBytes(size_t(4) << 20); // 512 x 512 x 3 floats, twice, is 6 MB
  EXPECT_THROW(readImageFile(dir.str("big.exr")), LensError);
  setMemoryLimitBytes(saved);
  EXPECT_NO_THROW(readImageFile(dir.str("big.exr")));
}

// The main thread's blocks come from the heap on huge pages, before and
// after the memory was given back (`lenssim bench` does between rows).
// Without the madvise this fails.
// Sanitizer builds replace malloc; there the heap is not malloc's.
TEST(MemoryLimit, TheMainThreadAllocatesFromTheHugePageHeap)
{
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer's malloc has no heap of glibc's";
#endif
  if (std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled").good() == false)
    GTEST_SKIP() << "this kernel has no transparent huge pages";
  setUpAllocator();
  const size_t n = size_t(4) << 20;
  std::vector<float> mine(n);
  EXPECT_TRUE(onHugePageHeap(mine.data()));
  int onTheStack = 0;
  EXPECT_FALSE(onHugePageHeap(&onTheStack));
  mine = {};
  returnFreedMemory();
  std::vector<float> after(n);
  EXPECT_TRUE(onHugePageHeap(after.data()));
}

// A worker thread's arena: advised once the thread asks (adviseThreadHeap),
// so that its blocks lie where huge pages were asked for; the thread's
// block does not come from the main heap. Without the advice this fails.
TEST(MemoryLimit, AWorkerThreadsArenaTakesHugePagesWhenItAsks)
{
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer's malloc has no arenas of glibc's";
#endif
  if (std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled").good() == false)
    GTEST_SKIP() << "this kernel has no transparent huge pages";
  setUpAllocator();
  bool advised = false, mainHeap = true;
  std::thread worker([&] {
    adviseThreadHeap();
    adviseThreadHeap(); // once per thread: again is a no-op
    std::vector<float> block(size_t(1) << 20); // 4 MB: below the mmap threshold, from the arena
    advised = hasHugePageAdvice(block.data());
    mainHeap = onHugePageHeap(block.data());
  });
  worker.join();
  EXPECT_TRUE(advised);
  EXPECT_FALSE(mainHeap);
  // The main thread's own call leaves the main heap as it is (advised).
  adviseThreadHeap();
  std::vector<float> mine(size_t(1) << 20);
  EXPECT_TRUE(hasHugePageAdvice(mine.data()));
  int onTheStack = 0;
  EXPECT_FALSE(hasHugePageAdvice(&onTheStack));
}
