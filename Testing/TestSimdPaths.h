#pragma once
// The SIMD paths a test runs on (SimdKernels.h): those this processor has,
// and the path in use put back when the test ends, whichever way it ends (a
// failed ASSERT returns early, and the tests after it in the same binary
// must not inherit a forced path).
#include "SimdKernels.h"

#include <vector>

namespace lenssim::test
{
inline std::vector<SimdPath> supportedPaths()
{
  std::vector<SimdPath> p;
  for (SimdPath s : { SimdPath::Scalar, SimdPath::AVX2, SimdPath::AVX512 })
    if (simdPathSupported(s))
      p.push_back(s);
  return p;
}

struct RestorePath
{
  SimdPath saved = simdPath();
  ~RestorePath() { setSimdPath(saved); }
};
} // namespace lenssim::test
