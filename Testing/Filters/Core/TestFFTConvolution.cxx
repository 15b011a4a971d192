// The tiled engine (FFTConvolution.cxx): exact fft's split transforms, its
// pruning and per-tile supports, against direct and the brute-force
// reference.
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

// Model only what the scene requires: pruning the nodes with zero weight is
// exact (within 1e-6 of the peak), and the energy threshold's error stays
// within the bound the tool states (2 eps max|colour|) on random scenes.
TEST(FFTConvolution, PruningIsExactAndTheEpsBoundHolds)
{
  std::mt19937 rng(21);
  for (int trial = 0; trial < 3; ++trial)
  {
    Case k = randomCase(rng, 70, 50, 50, 3, 3, 3, 11, 9, 1, DepthAxis::VergenceD);
    PlanarImage color = randomImage(rng, 70, 50, 3, 0, 4);
    PlanarImage depth = randomDepth(rng, 70, 50);
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
    {
      BlurOptions pruned, full;
      pruned.method = full.method = BlurMethod::FFT;
      pruned.mode = full.mode = mode;
      full.prune = false;
      BlurStats ps, fs;
      const PlanarImage a = DepthDependentConvolution(k.grid, k.display, pruned).apply(color, depth, &ps);
      const PlanarImage b = DepthDependentConvolution(k.grid, k.display, full).apply(color, depth, &fs);
      const double peak = maxAbs(b);
      for (size_t i = 0; i < a.data.size(); ++i)
        ASSERT_NEAR(a.data[i], b.data[i], 1e-6 * peak) << blurModeName(mode);
      EXPECT_LE(ps.nodesUsed, fs.nodesUsed);
    }
  }
  // eps: build pixel PSFs from a lens with wide, faint-tailed PSFs at eps = 0
  // and eps > 0 and compare the blurs.
  LensModel lens = test::gaussianLens(3, 3, 2, 41);
  for (auto& p : lens.psfs)
  {
    for (float& v : p.data)
      v += 2e-5f;
    checkAndNormalisePSF(p, "tail");
  }
  const DisplayGeometry d{ 80, 60, 4 }; // 3 arcmin pixels: the 61 arcmin PSFs span about 20
  PlanarImage color = randomImage(rng, 80, 60, 1, 0, 3);
  PlanarImage depth = randomDepth(rng, 80, 60);
  auto exact = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  const PlanarImage ref = DepthDependentConvolution(exact, d, {}).apply(color, depth);
  for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT })
  for (double eps : { 1e-3, 1e-2, 5e-2 })
  {
    // Direct also crops each pixel to the own supports of its nodes.
    BlurOptions o;
    o.method = method;
    auto cropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { eps, PSFScale::Local }));
    EXPECT_LT(cropped->width, exact->width) << eps << ": supports " << cropped->width << " and " << exact->width
                                            << " px, pixel PSF scale " << exact->scaleX[0];
    const PlanarImage out = DepthDependentConvolution(cropped, d, o).apply(color, depth);
    double err = 0;
    for (size_t i = 0; i < out.data.size(); ++i)
      err = std::max(err, static_cast<double>(std::abs(out.data[i] - ref.data[i])));
    EXPECT_LE(err, psfCropErrorBound(eps) * maxAbs(color)) << eps << " " << blurMethodName(method);
    EXPECT_GT(err, 0.0) << eps; // the crop changed something: the bound is not vacuous here
  }
}

// fft convolves each tile over the own supports of the nodes that weigh
// there, on a transform just large enough: sharp tiles get small windows and
// small transforms, and the result stays within the stated bound of the
// uncropped blur (and equal to the unpruned one at eps = 0).
TEST(FFTConvolution, EachTilesSupportComesFromTheEnergyThreshold)
{
  const LensModel lens = sharpToBlurryLens();
  const DisplayGeometry d{ 200, 90, 5 }; // 1.5 arcmin pixels = the PSF pitch
  std::mt19937 rng(5);
  PlanarImage color = randomImage(rng, d.width, d.height, 3, 0, 2);
  PlanarImage depth = randomDepth(rng, d.width, d.height);
  auto exact = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
  {
    BlurOptions o;
    o.mode = mode;
    o.method = BlurMethod::Direct;
    // The reference: the direct method on the whole common support (no own
    // supports) of the exact grid.
    auto common = std::make_shared<PixelPSFGrid>(*exact);
    common->nodeRadiusX.clear();
    common->nodeRadiusY.clear();
    const PlanarImage ref = DepthDependentConvolution(common, d, o).apply(color, depth);
    const double peak = maxAbs(ref);
    o.method = BlurMethod::FFT;
    {
      // eps = 0: the own supports drop only zeros; pruned (per-tile windows)
      // and unpruned (every node, so the common window) agree.
      BlurStats ps, fs;
      const PlanarImage a = DepthDependentConvolution(exact, d, o).apply(color, depth, &ps);
      BlurOptions full = o;
      full.prune = false;
      const PlanarImage b = DepthDependentConvolution(exact, d, full).apply(color, depth, &fs);
      for (size_t i = 0; i < a.data.size(); ++i)
      {
        ASSERT_NEAR(a.data[i], b.data[i], 1e-6 * peak) << blurModeName(mode) << " pruned vs unpruned";
        ASSERT_NEAR(a.data[i], ref.data[i], 1e-5 * peak) << blurModeName(mode) << " fft vs direct";
      }
      EXPECT_LT(ps.supportWidthPx[0], ps.supportWidthPx[1]) << blurModeName(mode);
      EXPECT_EQ(fs.supportWidthPx[0], exact->width) << "unpruned tiles use the common support";
    }
    for (double eps : { 1e-3, 1e-2 })
    {
      auto cropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { eps, PSFScale::Local }));
      BlurStats st;
      const PlanarImage out = DepthDependentConvolution(cropped, d, o).apply(color, depth, &st);
      double err = 0;
      for (size_t i = 0; i < out.data.size(); ++i)
        err = std::max(err, static_cast<double>(std::abs(out.data[i] - ref.data[i])));
      EXPECT_LE(err, psfCropErrorBound(eps) * maxAbs(color)) << eps << " " << blurModeName(mode);
      // The sharp left of the field is convolved over a few pixels (gather;
      // scatter's tiles also take in the sources of the next cell whose light
      // may reach them), the blurry right over up to the common support, on
      // smaller and larger transforms.
      if (mode == BlurMode::Gather)
        EXPECT_LE(st.supportWidthPx[0], 5) << eps;
      EXPECT_LT(2 * st.supportWidthPx[0], st.supportWidthPx[1]) << eps << " " << blurModeName(mode);
      EXPECT_LE(st.supportWidthPx[1], cropped->width) << eps << " " << blurModeName(mode);
      EXPECT_LT(st.fftSizeMin, st.fftSize) << eps << " " << blurModeName(mode);
    }
  }
}

// Exact fft splits its transforms where a tile's nodes differ only in their
// vertical angle (FFTConvolution.cxx: the row weights between the column and
// row passes, in gather's inverses and in scatter's and layered's forwards).
// Against direct in every mode, on grids with 2 and 3 vertical nodes, so
// that tiles hold such groups, with random PSFs, depths and colours.
TEST(FFTConvolution, SplitTransformsAgreeWithDirectInEveryMode)
{
  std::mt19937 rng(808);
  int cases = 0;
  for (int trial = 0; trial < 4; ++trial)
  {
    const int W = 41 + 6 * trial, H = 33 + 4 * trial;
    const int nv = 2 + trial % 2, nh = 2 + (trial / 2) % 2, nd = 2 + trial % 2;
    Case k = randomCase(rng, W, H, 40, nh, nv, nd, 7 + 2 * (trial % 2), 5 + 2 * (trial / 2), trial == 3 ? 3 : 1,
      trial % 2 ? DepthAxis::VergenceD : DepthAxis::DistanceM);
    const PlanarImage color = randomImage(rng, W, H, 3);
    const PlanarImage depth = randomDepth(rng, W, H);
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
    {
      BlurOptions o;
      o.mode = mode;
      o.method = BlurMethod::Direct;
      const PlanarImage ref = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth);
      o.method = BlurMethod::FFT;
      BlurStats stats;
      const PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth, &stats);
      EXPECT_LT(maxDifference(out, ref), 1e-5 * maxAbs(color)) << "trial " << trial << " " << blurModeName(mode);
      EXPECT_GT(stats.tiles, 1u); // several angular cells: tiles inside one, with both vertical nodes
      ++cases;
    }
  }
  EXPECT_EQ(cases, 12);
}

// Exact gather skips a group's row pass on rows where it weighs nothing.
// A floor-like scene, its depth a function of the row that steps across the
// planes (rows on a plane, rows between two, rows beyond the ends), so that
// whole rows of a tile weigh on one plane only: against direct, in gather
// (scatter and layered split their forwards, not their rows' inverses).
TEST(FFTConvolution, SplitTransformsSkipRowsWhereAGroupWeighsNothing)
{
  std::mt19937 rng(810);
  for (int trial = 0; trial < 2; ++trial)
  {
    const int W = 57, H = 71;
    Case k = randomCase(rng, W, H, 40, 2, 2 + trial, 3, 7, 5, trial ? 3 : 1, trial ? DepthAxis::VergenceD
                                                                                     : DepthAxis::DistanceM);
    const PlanarImage color = randomImage(rng, W, H, 3);
    PlanarImage depth(W, H, 1);
    const std::vector<double>& planes = k.grid->depths;
    for (int r = 0; r < H; ++r)
    {
      // Bands of 6 rows: on plane 0, between 0 and 1, on 1, between 1 and 2, on 2, beyond.
      const int band = (r / 6) % 6;
      const double axis = band == 5 ? planes.back() * 1.5
                                    : band % 2 == 0 ? planes[band / 2] : 0.5 * (planes[band / 2] + planes[band / 2 + 1]);
      for (int x = 0; x < W; ++x)
        depth.at(0, r, x) = static_cast<float>(k.grid->depthAxis == DepthAxis::DistanceM ? axis : 1.0 / axis);
    }
    BlurOptions o;
    o.method = BlurMethod::Direct;
    const PlanarImage ref = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth);
    o.method = BlurMethod::FFT;
    BlurStats stats;
    const PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth, &stats);
    EXPECT_LT(maxDifference(out, ref), 1e-5 * maxAbs(color)) << "trial " << trial;
  }
}
