// Lowrank (LowRankConvolution.cxx): its error falls with the rank and
// never exceeds the bound it states.
#include "ConvolutionMethods.h"
#include "ConvolutionCases.h"
#include "DepthDependentConvolution.h"
#include "LensError.h"
#include "ReferenceBlur.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

using namespace lenssim;
using namespace lenssim::test;

TEST(LowRankConvolution, LowRankErrorFallsWithKAndStaysWithinItsBound)
{
  std::mt19937 rng(3);
  Case k = randomCase(rng, 48, 40, 40, 3, 3, 2, 11, 11, 1, DepthAxis::VergenceD);
  PlanarImage color = randomImage(rng, 48, 40, 1, 0, 2);
  PlanarImage depth = randomDepth(rng, 48, 40);
  BlurOptions exact;
  exact.method = BlurMethod::Direct;
  const PlanarImage ref = DepthDependentConvolution(k.grid, k.display, exact).apply(color, depth);
  // The bound holds at every K; the error itself falls over coarse steps
  // (the maximum need not fall at every single K).
  double previous = INFINITY;
  for (int K : { 1, 4, 12, 18 })
  {
    BlurOptions o;
    o.method = BlurMethod::LowRank;
    o.rank = K;
    DepthDependentConvolution engine(k.grid, k.display, o);
    BlurStats s;
    const PlanarImage out = engine.apply(color, depth, &s);
    double err = 0, sq = 0;
    for (size_t i = 0; i < out.data.size(); ++i)
    {
      const double e = std::abs(out.data[i] - ref.data[i]);
      err = std::max(err, e);
      sq += e * e;
    }
    const double rms = std::sqrt(sq / out.data.size());
    const double bound = s.lowRankErrorBound * maxAbs(color);
    EXPECT_LE(err, bound) << K;
    EXPECT_LT(rms, previous) << K;
    previous = rms;
    if (K == 18)
      EXPECT_LT(err, 1e-4); // all 18 nodes: exact to rounding
  }
}
