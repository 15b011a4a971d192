// Adaptive (AdaptiveConvolution.cxx): its measured error never beyond its
// stated bound (random PSFs, random and built-in scenes, every way a tile
// runs: its own basis, box bases, kept sums, colour axes, flat and spatial
// tiles), the tolerance it must meet, and the choices that make it cheaper
// than exact fft (fewer terms where they may be fewer, the cheapest axes'
// plan, bases charged after the first frame, coarse boxes on a pan).
#include "AdaptiveConvolution.h"
#include "ConvolutionCases.h"
#include "DepthDependentConvolution.h"
#include "LensError.h"
#include "ReferenceBlur.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <string>
#include <utility>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

using namespace lenssim;
using namespace lenssim::test;

// adaptive against the blur of the uncropped PSFs (direct at eps 0): the
// measured error never exceeds the bound the frame states, and that bound
// never exceeds the tolerance. Proven for gather (a pixel's kernel is a
// convex mix of its tile's nodes) and scatter (a pixel receives each node's
// light once); measured for layered.
TEST(AdaptiveConvolution, AdaptiveStaysWithinItsStatedBoundAndTheTolerance)
{
  std::mt19937 rng(41);
  bool approximated = false;
  for (int trial = 0; trial < 3; ++trial)
  {
    const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
    const DisplayGeometry d{ 96, 72, 5 }; // 3 arcmin pixels: PSFs of a few to 15 px
    const PlanarImage color = randomImage(rng, 96, 72, 3, 0, 3);
    const PlanarImage depth = randomDepth(rng, 96, 72);
    const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
    {
      BlurOptions exact;
      exact.method = BlurMethod::Direct;
      exact.mode = mode;
      const PlanarImage ref = DepthDependentConvolution(uncropped, d, exact).apply(color, depth);
      for (double T : { 1e-3, 1e-2, 5e-2 })
      {
        const auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
        BlurOptions o;
        o.method = BlurMethod::Adaptive;
        o.mode = mode;
        o.tolerance = T;
        BlurStats s;
        const PlanarImage out = DepthDependentConvolution(grid, d, o).apply(color, depth, &s);
        const double err = maxDifference(out, ref) / maxAbs(color);
        EXPECT_EQ(s.method, BlurMethod::Adaptive);
        EXPECT_LE(s.adaptiveErrorBound, T) << blurModeName(mode) << " T " << T;
        EXPECT_GE(s.adaptiveErrorBound, psfCropErrorBound(grid->eps));
        EXPECT_LE(err, s.adaptiveErrorBound) << blurModeName(mode) << " T " << T << " trial " << trial;
        EXPECT_GE(s.adaptiveTransformShare, 0.0); // 0: every tile in space
        EXPECT_LE(s.adaptiveTransformShare, 1.0);
        if (s.adaptiveBasisTiles > 0 && s.adaptiveTransformShare < 0.75)
          approximated = true;

      }
    }
  }
  // Not vacuous: some frames ran on fewer terms than nodes.
  EXPECT_TRUE(approximated);
}

// Random PSFs (no two alike, no low-rank structure) on a grid with its own
// crop: the bound holds against direct on the same grid, and where the
// nodes do not compress the tiles run exact.
TEST(AdaptiveConvolution, AdaptiveOnRandomPSFsHoldsItsBound)
{
  std::mt19937 rng(43);
  for (int trial = 0; trial < 3; ++trial)
  {
    Case k = randomCase(rng, 80, 60, 40, 3, 3, 2, 11, 9, trial == 0 ? 1 : 3, DepthAxis::VergenceD);
    const PlanarImage color = randomImage(rng, 80, 60, 3, 0, 2);
    const PlanarImage depth = randomDepth(rng, 80, 60);
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter })
    {
      BlurOptions exact;
      exact.method = BlurMethod::Direct;
      exact.mode = mode;
      const PlanarImage ref = DepthDependentConvolution(k.grid, k.display, exact).apply(color, depth);
      for (double T : { 1e-4, 0.05, 0.3 })
      {
        BlurOptions o;
        o.method = BlurMethod::Adaptive;
        o.mode = mode;
        o.tolerance = T;
        BlurStats s;
        const PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth, &s);
        // fft on adaptive's tiles: each method picks its own transform size
        // (DepthDependentConvolution's constructor), so the tiles are
        // compared at the same one.
        BlurOptions fftOptions = exact;
        fftOptions.method = BlurMethod::FFT;
        fftOptions.fftSize = s.fftSize;
        const PlanarImage viaFFT = DepthDependentConvolution(k.grid, k.display, fftOptions).apply(color, depth);
        EXPECT_LE(maxDifference(out, ref) / maxAbs(color), s.adaptiveErrorBound) << blurModeName(mode) << " T " << T;
        EXPECT_LE(s.adaptiveErrorBound, T);
        if (s.adaptiveBasisTiles == 0 && s.adaptiveSpatialTiles == 0)
        {
          // Every tile exact: fft's very result.
          EXPECT_EQ(out.data, viaFFT.data) << blurModeName(mode) << " T " << T;
          EXPECT_DOUBLE_EQ(s.adaptiveTransformShare, 1.0);
        }
        else if (s.adaptiveBasisTiles == 0)
        {
          // Exact tiles, some convolved in space: fft's result to float rounding.
          EXPECT_LE(maxDifference(out, viaFFT) / maxAbs(color), 1e-5) << blurModeName(mode) << " T " << T;
          EXPECT_LT(s.adaptiveTransformShare, 1.0);
        }
      }
    }
  }
}

TEST(AdaptiveConvolution, AdaptiveNeedsAToleranceAboveTheCropBound)
{
  std::mt19937 rng(47);
  Case k = randomCase(rng, 40, 30, 30, 2, 2, 2, 9, 9, 1, DepthAxis::VergenceD);
  k.grid->eps = 1e-3; // crop bound 3e-3
  BlurOptions o;
  o.method = BlurMethod::Adaptive;
  try
  {
    DepthDependentConvolution(k.grid, k.display, o);
    ADD_FAILURE() << "no tolerance accepted";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("needs --tolerance"), std::string::npos) << e.what();
  }
  o.tolerance = 2e-3;
  try
  {
    DepthDependentConvolution(k.grid, k.display, o);
    ADD_FAILURE() << "a tolerance below the crop bound accepted";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("crop bound"), std::string::npos) << e.what();
  }
  for (double bad : { -1.0, static_cast<double>(NAN), static_cast<double>(INFINITY) })
  {
    o.tolerance = bad;
    EXPECT_THROW(DepthDependentConvolution(k.grid, k.display, o), LensError) << bad;
  }
  // auto with a tolerance is adaptive; without one, exact.
  BlurOptions a;
  a.tolerance = 1e-2;
  EXPECT_EQ(DepthDependentConvolution(k.grid, k.display, a).resolvedMethod(), BlurMethod::Adaptive);
  a.tolerance = 0;
  EXPECT_NE(DepthDependentConvolution(k.grid, k.display, a).resolvedMethod(), BlurMethod::Adaptive);
  EXPECT_THROW(checkToleranceOptions("adaptive", false), LensError);
  EXPECT_THROW(checkToleranceOptions("fft", true), LensError);
  EXPECT_NO_THROW(checkToleranceOptions("auto", true));
  EXPECT_EQ(parseBlurMethod("adaptive"), BlurMethod::Adaptive);
}

// The gather bound follows the colours a tile gathers: a flat or gently
// varying image takes fewer terms than a high-contrast one at the same
// tolerance, and still stays within the bound it states.
TEST(AdaptiveConvolution, AdaptiveTakesFewerTermsWhereTheImageIsFlat)
{
  std::mt19937 rng(53);
  const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
  const DisplayGeometry d{ 96, 72, 5 };
  const PlanarImage depth = randomDepth(rng, 96, 72);
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  const double T = 5e-2;
  const auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
  PlanarImage contrast = randomImage(rng, 96, 72, 3, 0, 1), gentle(96, 72, 3);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 72; ++r)
      for (int x = 0; x < 96; ++x)
        gentle.at(c, r, x) = static_cast<float>(0.8 + 0.02 * std::sin(0.05 * x + c) + 0.01 * r / 72.0);
  double shares[2] = { 0, 0 };
  int i = 0;
  for (const PlanarImage* img : { &contrast, &gentle })
  {
    const PlanarImage ref = directBlur(uncropped, d, *img, depth);
    BlurOptions o;
    o.method = BlurMethod::Adaptive;
    o.tolerance = T;
    o.spatialTiles = false; // the bases alone: the share of transforms is theirs
    BlurStats s;
    const PlanarImage out = DepthDependentConvolution(grid, d, o).apply(*img, depth, &s);
    EXPECT_LE(maxDifference(out, ref) / maxAbs(*img), s.adaptiveErrorBound) << i;
    EXPECT_LE(s.adaptiveErrorBound, T);
    shares[i++] = s.adaptiveTransformShare;
  }
  EXPECT_LT(shares[1], shares[0]) << shares[0] << " " << shares[1];
  // Measured at T = 5e-2: 0.38 for the gentle image, 0.87 for the random one
  // (at 1e-2 both run exact since exact gather splits its passes: a basis
  // must then save a third of a cheaper exact tile).
  EXPECT_LT(shares[1], 0.6) << shares[0] << " " << shares[1]; // measured: 0.72, and 1 (every tile exact) for the random image
}

// Adaptive gather convolves a tile in space where that costs less than its
// transforms (small PSFs): the same sum as exact over the same window, so
// it agrees with direct to float rounding. Random, asymmetric PSFs (a
// flipped or shifted kernel, a row factor on the wrong node, a run that
// stops short all show as errors of the colours' order), depths on every
// plane and beyond, one and three PSF channels, tiles wider than 64 pixels
// and narrower than 16 (every remainder loop of the correlation).
TEST(AdaptiveConvolution, AdaptiveSpatialTilesAgreeWithDirect)
{
  std::mt19937 rng(909);
  size_t spatialTiles = 0;
  for (int trial = 0; trial < 4; ++trial)
  {
    const int W = trial < 2 ? 150 : 61, H = 50 + 7 * trial;
    Case k = randomCase(rng, W, H, 40, 2 + trial % 2, 2 + trial / 2, 3, 5 + 2 * (trial % 2), 3 + 2 * (trial / 2),
      trial == 3 ? 3 : 1, trial % 2 ? DepthAxis::VergenceD : DepthAxis::DistanceM);
    const PlanarImage color = randomImage(rng, W, H, 3);
    const PlanarImage depth = randomDepth(rng, W, H);
    BlurOptions o;
    o.method = BlurMethod::Direct;
    const PlanarImage ref = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth);
    o.method = BlurMethod::Adaptive;
    o.tolerance = 1e-4; // random PSFs do not compress: no tile on a basis
    o.spatialTransformPointCost = 2.0; // dearer transforms: tiles in space
    BlurStats s;
    const PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth, &s);
    EXPECT_EQ(s.adaptiveBasisTiles, 0u) << "trial " << trial;
    EXPECT_LT(maxDifference(out, ref), 1e-5 * maxAbs(color)) << "trial " << trial;
    spatialTiles += s.adaptiveSpatialTiles;
    EXPECT_GT(s.adaptiveSpatialTiles, 0u) << "trial " << trial;
    EXPECT_LT(s.adaptiveTransformShare, 1.0) << "trial " << trial;
  }
  EXPECT_GT(spatialTiles, 4u);
}

// Spatial tiles on a lens's pixel PSFs, each group on its own window (the
// largest own support of its nodes, smaller than the tile's where the
// group is sharper): within the stated bound of the blur of the uncropped
// PSFs, on random scenes.
TEST(AdaptiveConvolution, AdaptiveSpatialTilesOnOwnWindowsHoldTheBound)
{
  std::mt19937 rng(911);
  size_t spatialTiles = 0;
  for (int trial = 0; trial < 2; ++trial)
  {
    const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
    const DisplayGeometry d{ 200, 150, 30 }; // 9 arcmin pixels: PSFs of a few pixels; tiles of about 70 x 50
    const PlanarImage color = randomImage(rng, 200, 150, 3, 0, 2);
    const PlanarImage depth = randomDepth(rng, 200, 150);
    const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
    const PlanarImage ref = directBlur(uncropped, d, color, depth);
    const double T = 1e-3;
    const auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
    BlurOptions o;
    o.method = BlurMethod::Adaptive;
    o.tolerance = T;
    o.spatialTransformPointCost = 2.0; // dearer transforms: tiles in space
    BlurStats s;
    const PlanarImage out = DepthDependentConvolution(grid, d, o).apply(color, depth, &s);
    EXPECT_LE(maxDifference(out, ref) / maxAbs(color), s.adaptiveErrorBound) << "trial " << trial;
    EXPECT_LE(s.adaptiveErrorBound, T);
    spatialTiles += s.adaptiveSpatialTiles;
  }
  EXPECT_GT(spatialTiles, 0u);
}

// Adaptive gather gives a tile whose colours are flat enough no convolution:
// every pixel the window's mid colour times the middle of its nodes' PSF
// sums. Its error is within halfRange max |PSF|_1 + |mid| (spread of the
// sums) / 2, the bound it reports. The left part is stripes of two colours
// a little apart, wider than the PSFs: there the blur is either colour, the
// flat value their middle, so the error is half their difference, at the
// bound (the low or high colour instead of the middle would be twice it);
// the right part is random (exact tiles). Against exact fft on the same
// cropped PSFs (each tile's window, what a flat tile's bound is of) the
// frame stays within its bound less the crop's (tiles in space, on their
// groups' own windows, differ from fft by a part of the crop, here 2e-5,
// far below the flat tiles' bound), against direct on the uncropped PSFs
// within its whole bound.
TEST(AdaptiveConvolution, AdaptiveFlatTilesHoldTheirBound)
{
  std::mt19937 rng(913);
  const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
  const int W = 280, H = 150;
  const DisplayGeometry d{ W, H, 42 }; // 9 arcmin pixels, as above
  PlanarImage color = randomImage(rng, W, H, 3, 0, 1);
  const double step = 6e-4; // the stripes' difference: half of it is 3e-4 of the max
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < H; ++r)
      for (int x = 0; x < 170; ++x)
        color.at(c, r, x) = static_cast<float>(0.3 + 0.2 * c + ((x / 12) % 2 ? step : 0.0));
  color.at(0, 0, W - 1) = 1.0f; // the max colour, whatever the random part drew
  const PlanarImage depth = randomDepth(rng, W, H);
  const double T = 1e-3;
  const auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  BlurOptions exact;
  exact.method = BlurMethod::FFT;
  const PlanarImage ref = DepthDependentConvolution(grid, d, exact).apply(color, depth);
  exact.method = BlurMethod::Direct;
  const PlanarImage refUncropped = DepthDependentConvolution(uncropped, d, exact).apply(color, depth);
  BlurOptions o;
  o.method = BlurMethod::Adaptive;
  o.tolerance = T;
  BlurStats s;
  const PlanarImage out = DepthDependentConvolution(grid, d, o).apply(color, depth, &s);
  ASSERT_GT(s.adaptiveFlatTiles, 0u);
  EXPECT_LT(s.adaptiveFlatTiles, s.tiles);
  const double crop = psfCropErrorBound(grid->eps);
  // The flat tiles' bound, at least half the stripes' step: they set it.
  EXPECT_GE(s.adaptiveErrorBound - crop - kRoundingMargin, 0.5 * step);
  EXPECT_LE(maxDifference(out, ref), s.adaptiveErrorBound - crop);
  // The flat tiles' error reaches most of their bound: the test sees a
  // wrong mid colour (twice the bound), and the bound is not loose.
  EXPECT_GE(maxDifference(out, ref), 0.8 * 0.5 * step);
  EXPECT_LE(maxDifference(out, refUncropped), s.adaptiveErrorBound);
  EXPECT_LE(s.adaptiveErrorBound, T);
  // Off: no tile flat, and the result within a tighter bound.
  o.flatTiles = false;
  BlurStats off;
  const PlanarImage noFlat = DepthDependentConvolution(grid, d, o).apply(color, depth, &off);
  EXPECT_EQ(off.adaptiveFlatTiles, 0u);
  EXPECT_LE(maxDifference(noFlat, refUncropped), off.adaptiveErrorBound);
  // Flat tiles run no transforms: with no tile in space, the share of fft's
  // kernel transforms falls where they are allowed.
  o.spatialTiles = false;
  BlurStats transformsOnly, withFlat;
  DepthDependentConvolution(grid, d, o).apply(color, depth, &transformsOnly);
  o.flatTiles = true;
  DepthDependentConvolution(grid, d, o).apply(color, depth, &withFlat);
  ASSERT_GT(withFlat.adaptiveFlatTiles, 0u);
  EXPECT_LT(withFlat.adaptiveTransformShare, transformsOnly.adaptiveTransformShare);
}

// After the first frame, a tile's basis made in this frame (a node set the
// frames before did not have: a moving camera) must save a third of the
// exact cost counting its terms' spectra; a node set met before keeps its
// basis. Frames at two depths whose tiles have different depth planes:
// the second frame, on new node sets, takes fewer bases than a first frame
// there would; a third at the second depth again takes them all, with the
// first frame's very result; every frame within its bound.
TEST(AdaptiveConvolution, AdaptiveChargesABasisMadeAfterTheFirstFrame)
{
  std::mt19937 rng(57);
  const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
  const DisplayGeometry d{ 96, 72, 5 };
  const double T = 5e-2;
  const auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  PlanarImage gentle(96, 72, 3), nearDepth(96, 72, 1), farDepth(96, 72, 1);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 72; ++r)
      for (int x = 0; x < 96; ++x)
        gentle.at(c, r, x) = static_cast<float>(0.8 + 0.02 * std::sin(0.05 * x + c) + 0.01 * r / 72.0);
  for (int r = 0; r < 72; ++r)
    for (int x = 0; x < 96; ++x)
    {
      // Between the first two planes, and between the last two.
      nearDepth.at(0, r, x) = static_cast<float>(grid->depthAxis == DepthAxis::DistanceM
          ? 0.5 * (grid->depths[0] + grid->depths[1]) : 1.0 / (0.5 * (grid->depths[0] + grid->depths[1])));
      farDepth.at(0, r, x) = static_cast<float>(grid->depthAxis == DepthAxis::DistanceM
          ? 0.5 * (grid->depths[1] + grid->depths[2]) : 1.0 / (0.5 * (grid->depths[1] + grid->depths[2])));
    }
  BlurOptions o;
  o.method = BlurMethod::Adaptive;
  o.tolerance = T;
  o.spatialTiles = false;
  o.flatTiles = false; // the gentle image is flat within T - T / 20
  o.boxBases = false;  // node sets (the box bases' own test follows)
  o.keptSums = false;  // with kept sums the gentle image's tiles need a term or two, which pay even for
                       // spectra made in the frame (their own test follows)
  BlurStats fresh, first, second, third;
  const PlanarImage freshFar = DepthDependentConvolution(grid, d, o).apply(gentle, farDepth, &fresh);
  DepthDependentConvolution engine(grid, d, o);
  engine.apply(gentle, nearDepth, &first);
  const PlanarImage secondFar = engine.apply(gentle, farDepth, &second);
  const PlanarImage thirdFar = engine.apply(gentle, farDepth, &third);
  ASSERT_GT(fresh.adaptiveBasisTiles, 0u);
  ASSERT_GT(first.adaptiveBasisTiles, 0u);
  EXPECT_LT(second.adaptiveBasisTiles, fresh.adaptiveBasisTiles);
  EXPECT_EQ(third.adaptiveBasisTiles, fresh.adaptiveBasisTiles);
  EXPECT_EQ(thirdFar.data, freshFar.data);
  const PlanarImage ref = directBlur(uncropped, d, gentle, farDepth);
  for (const auto* p : { &secondFar, &thirdFar })
    EXPECT_LE(maxDifference(*p, ref) / maxAbs(gentle), third.adaptiveErrorBound);
}

// A gather tile inside one angular cell takes the basis of the PSFs its
// pixels mix (the box of their weights, AdaptiveConvolution.cxx's boxBasis), not
// of its nodes: on a smooth lens and a scene of surfaces, at the same
// tolerance, the box bases run fewer transforms than the node bases, and
// both stay within the bound they state against direct on the uncropped
// PSFs. On random depths (every tile spans its depth cells) the box bases
// hold the bound too.
TEST(AdaptiveConvolution, AdaptiveBoxBasesTakeFewerTermsThanNodeBases)
{
  std::mt19937 rng(59);
  const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
  const int W = 192, H = 144;
  const DisplayGeometry d{ W, H, 10 }; // 3 arcmin pixels, as above
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  const PlanarImage color = randomImage(rng, W, H, 3, 0, 1);
  for (const bool surfaces : { true, false })
  {
    const PlanarImage depth = surfaces ? surfaceDepth(*uncropped, W, H) : randomDepth(rng, W, H);
    const PlanarImage ref = directBlur(uncropped, d, color, depth);
    for (double T : { 1e-3, 1e-2 })
    {
      const auto grid =
        std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
      double share[2] = { 0, 0 };
      size_t basisTiles[2] = { 0, 0 };
      for (const bool box : { false, true })
      {
        BlurOptions o = basesOnly(T);
        o.boxBases = box;
        const BlurStats s = withinBound(grid, d, o, color, depth, ref,
          "box " + std::to_string(box) + " surfaces " + std::to_string(surfaces) + " T " + std::to_string(T));
        share[box] = s.adaptiveTransformShare;
        basisTiles[box] = s.adaptiveBasisTiles;
      }
      if (surfaces)
      {
        EXPECT_GT(basisTiles[1], 0u) << T;
        EXPECT_LT(share[1], 0.8 * share[0]) << "T " << T << ": node bases " << share[0] << ", box bases " << share[1];
      }
    }
  }
}

// Kept sums: where a tile's colours are bright and vary little, the |mid|
// |sum R| part of the bound dominates, and coefficients that keep each
// PSF's sum (residuals summing to zero) need fewer terms; the frame stays
// within its stated bound against direct either way, on surfaces and on
// random depths, with node and box bases.
TEST(AdaptiveConvolution, AdaptiveKeptSumsTakeFewerTermsOnBrightTiles)
{
  std::mt19937 rng(71);
  const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
  const int W = 192, H = 144;
  const DisplayGeometry d{ W, H, 10 };
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  const PlanarImage color = randomImage(rng, W, H, 3, 0.6, 1.0); // bright, a range of 0.4
  for (const bool surfaces : { true, false })
  {
    const PlanarImage depth = surfaces ? surfaceDepth(*uncropped, W, H) : randomDepth(rng, W, H);
    const PlanarImage ref = directBlur(uncropped, d, color, depth);
    for (const bool box : { false, true })
    {
      const double T = 1e-2;
      const auto grid =
        std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
      double share[2] = { 0, 0 };
      for (const bool kept : { false, true })
      {
        BlurOptions o = basesOnly(T);
        o.boxBases = box;
        o.keptSums = kept;
        const BlurStats s = withinBound(grid, d, o, color, depth, ref,
          "kept " + std::to_string(kept) + " box " + std::to_string(box) + " surfaces " + std::to_string(surfaces));
        share[kept] = s.adaptiveTransformShare;
      }
      // Measured: node bases 1.0 -> 0.87 (surfaces) and 0.63 (random
      // depths), box bases 0.25 -> 0.21 and 0.26 -> 0.25.
      EXPECT_LT(share[1], (box ? 0.99 : 0.9) * share[0])
        << "box " << box << " surfaces " << surfaces << ": plain " << share[0] << ", kept sums " << share[1];
    }
  }
}

// Colour axes: with one PSF for every colour channel, a tile of few hues
// runs on the principal axes of its colours, whose minor axes have little
// range and take fewer terms. A scene of two hues in linear light (a mix of
// two colours per pixel, a little noise on top) runs fewer transforms with
// the axes than without, every frame within the bound it states against
// direct (the axes' bounds weighted by |A(j, c)| on every channel), on
// surfaces and random depths, node and box bases; a scene of three
// independent random channels holds the bound whether its tiles take the
// axes or not; and a three-channel lens never takes them.
TEST(AdaptiveConvolution, AdaptiveColourAxesTakeFewerTransformsOnFewHues)
{
  std::mt19937 rng(83);
  std::uniform_real_distribution<double> u(0, 1);
  const int W = 192, H = 144;
  const DisplayGeometry d{ W, H, 10 };
  auto lensOf = [&](int channels) { return gaussianGridLens(rng, channels); };
  const LensModel lens = lensOf(1);
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  // Two hues: a pixel mixes a warm and a cool colour, noise of 1e-3.
  PlanarImage twoHues(W, H, 3);
  const float warm[3] = { 0.9f, 0.6f, 0.3f }, cool[3] = { 0.1f, 0.2f, 0.5f };
  for (size_t p = 0; p < twoHues.planeSize(); ++p)
  {
    const float s = static_cast<float>(u(rng));
    for (int c = 0; c < 3; ++c)
      twoHues.channel(c)[p] = warm[c] + s * (cool[c] - warm[c]) + static_cast<float>(1e-3 * (u(rng) - 0.5));
  }
  const PlanarImage threeChannels = randomImage(rng, W, H, 3, 0, 1);
  for (const bool surfaces : { true, false })
  {
    const PlanarImage depth = surfaces ? surfaceDepth(*uncropped, W, H) : randomDepth(rng, W, H);
    const PlanarImage refTwo = directBlur(uncropped, d, twoHues, depth);
    const PlanarImage refThree = directBlur(uncropped, d, threeChannels, depth);
    for (double T : { 1e-3, 1e-2 })
    {
      const auto grid =
        std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
      for (const bool box : { false, true })
      {
        const std::string what =
          "T " + std::to_string(T) + " box " + std::to_string(box) + " surfaces " + std::to_string(surfaces);
        double share[2] = { 0, 0 };
        for (const bool axes : { false, true })
        {
          BlurOptions o = basesOnly(T);
          o.boxBases = box;
          o.colorAxes = axes;
          const BlurStats s = withinBound(grid, d, o, twoHues, depth, refTwo, what + " axes " + std::to_string(axes));
          share[axes] = s.adaptiveTransformShare;
          if (axes)
            EXPECT_GT(s.adaptiveAxesTiles, 0u) << what;
          else
            EXPECT_EQ(s.adaptiveAxesTiles, 0u) << what;
          withinBound(
            grid, d, o, threeChannels, depth, refThree, what + " three channels, axes " + std::to_string(axes));
        }
        // Measured: 0.39 to 0.62 of the transforms without the axes.
        EXPECT_LT(share[1], 0.8 * share[0]) << what << ": without the axes " << share[0] << ", with " << share[1];
      }
    }
  }
  // A lens with a PSF per colour channel: the channels blur differently, no axes.
  const LensModel chromatic = lensOf(3);
  const auto grid3 =
    std::make_shared<PixelPSFGrid>(makePixelPSFs(chromatic, d, { psfEpsForTolerance(1e-2), PSFScale::Local }));
  BlurStats s3;
  DepthDependentConvolution(grid3, d, basesOnly(1e-2)).apply(twoHues, surfaceDepth(*grid3, W, H), &s3);
  EXPECT_GT(s3.adaptiveBasisTiles, 0u);
  EXPECT_EQ(s3.adaptiveAxesTiles, 0u);
}

// The axes' least cost (BlurOptions::axesLeastCost) only spares the turn of
// blocks whose axes lose: on scenes where the axes win on some tiles and
// lose on others (two hues, three independent channels, the two side by
// side; with flat tiles and spatial tiles on too) the frame is the same bit
// for bit, and so are its counts, with and without it; it rules some tiles
// out where the channels are independent. A least cost that overstated the
// axes' ranges (3 standard deviations instead of 1) sends two-hue tiles
// back to their channels and fails the comparison.
TEST(AdaptiveConvolution, TheAxesLeastCostDecidesAsTheAxesDo)
{
  std::mt19937 rng(91);
  std::uniform_real_distribution<double> u(0, 1);
  const int W = 192, H = 144;
  const DisplayGeometry d{ W, H, 10 };
  const LensModel lens = gaussianGridLens(rng, 1);
  PlanarImage twoHues(W, H, 3), mixed(W, H, 3);
  const float warm[3] = { 0.9f, 0.6f, 0.3f }, cool[3] = { 0.1f, 0.2f, 0.5f };
  const PlanarImage threeChannels = randomImage(rng, W, H, 3, 0, 1);
  for (int r = 0; r < H; ++r)
    for (int x = 0; x < W; ++x)
    {
      const float t = static_cast<float>(u(rng));
      for (int c = 0; c < 3; ++c)
      {
        const float hue = warm[c] + t * (cool[c] - warm[c]) + static_cast<float>(1e-3 * (u(rng) - 0.5));
        twoHues.at(c, r, x) = hue;
        mixed.at(c, r, x) = x < W / 2 ? hue : threeChannels.at(c, r, x);
      }
    }
  size_t ruledOut = 0, onAxes = 0;
  for (double T : { 1e-3, 1e-2 })
  {
    const auto grid =
      std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
    const PlanarImage depth = surfaceDepth(*grid, W, H);
    for (const bool all : { false, true })
      for (const PlanarImage* color : std::initializer_list<const PlanarImage*>{ &twoHues, &threeChannels, &mixed })
      {
        BlurOptions o = basesOnly(T);
        o.flatTiles = o.spatialTiles = all;
        BlurStats with, without;
        const PlanarImage a = DepthDependentConvolution(grid, d, o).apply(*color, depth, &with);
        o.axesLeastCost = false;
        const PlanarImage b = DepthDependentConvolution(grid, d, o).apply(*color, depth, &without);
        const std::string what = "T " + std::to_string(T) + (all ? " flat and spatial tiles" : " bases only") +
          (color == &twoHues ? ", two hues" : color == &mixed ? ", mixed" : ", three channels");
        EXPECT_TRUE(a.data == b.data) << what;
        EXPECT_EQ(with.adaptiveAxesTiles, without.adaptiveAxesTiles) << what;
        EXPECT_EQ(with.adaptiveFlatAxes, without.adaptiveFlatAxes) << what;
        EXPECT_EQ(with.adaptiveTransformShare, without.adaptiveTransformShare) << what;
        EXPECT_EQ(without.adaptiveAxesRuledOut, 0u) << what;
        if (color == &threeChannels)
          EXPECT_GT(with.adaptiveAxesRuledOut, 0u) << what;
        ruledOut += with.adaptiveAxesRuledOut;
        onAxes += with.adaptiveAxesTiles;
      }
  }
  EXPECT_GT(onAxes, 0u);
  EXPECT_GT(ruledOut, 0u);
}

// The colour axes' plan is the cheapest combination of the axes' options
// that fits the budget on every channel: against every combination tried,
// on random options (flat, terms, nodes; bounds that need not fall as costs
// rise) and random rotations, with budgets that fit nothing, some and all.
TEST(AdaptiveConvolution, TheAxesPlanIsTheCheapestThatFits)
{
  std::mt19937 rng(97);
  std::uniform_real_distribution<double> u(0, 1);
  int found = 0, none = 0;
  for (int trial = 0; trial < 3000; ++trial)
  {
    std::array<std::vector<AxisOption>, 3> options;
    for (int j = 0; j < 3; ++j)
    {
      const int n = 1 + static_cast<int>(u(rng) * 8);
      for (int i = 0; i < n; ++i)
        options[j].push_back({ std::floor(u(rng) * 10), u(rng) < 0.1 ? 0.0 : u(rng), i, u(rng) < 0.5 });
    }
    // A random rotation (Gram-Schmidt on random rows); every seventh trial
    // the identity, whose zeros leave a channel to one axis.
    double A[3][3];
    for (int j = 0; j < 3; ++j)
    {
      for (int c = 0; c < 3; ++c)
        A[j][c] = u(rng) - 0.5;
      for (int i = 0; i < j; ++i)
      {
        const double dot = A[j][0] * A[i][0] + A[j][1] * A[i][1] + A[j][2] * A[i][2];
        for (int c = 0; c < 3; ++c)
          A[j][c] -= dot * A[i][c];
      }
      const double norm = std::sqrt(A[j][0] * A[j][0] + A[j][1] * A[j][1] + A[j][2] * A[j][2]);
      for (int c = 0; c < 3; ++c)
        A[j][c] /= norm;
    }
    double absA[3][3];
    for (int j = 0; j < 3; ++j)
      for (int c = 0; c < 3; ++c)
        absA[j][c] = trial % 7 == 0 ? (j == c ? 1.0 : 0.0) : std::abs(A[j][c]);
    const double budget = u(rng) * 1.5;
    auto fits = [&](size_t a, size_t b, size_t c) {
      const size_t pick[3] = { a, b, c };
      for (int ch = 0; ch < 3; ++ch)
      {
        double e = 0;
        for (int j = 0; j < 3; ++j)
          e += absA[j][ch] * options[j][pick[j]].bound;
        if (e > budget)
          return false;
      }
      return true;
    };
    double cheapest = INFINITY;
    for (size_t a = 0; a < options[0].size(); ++a)
      for (size_t b = 0; b < options[1].size(); ++b)
        for (size_t c = 0; c < options[2].size(); ++c)
          if (fits(a, b, c))
            cheapest = std::min(cheapest, options[0][a].cost + options[1][b].cost + options[2][c].cost);
    const std::vector<size_t> plan = cheapestAxesPlan(options, absA, budget);
    if (!std::isfinite(cheapest))
    {
      EXPECT_TRUE(plan.empty()) << "trial " << trial;
      ++none;
      continue;
    }
    ASSERT_EQ(plan.size(), 3u) << "trial " << trial;
    EXPECT_TRUE(fits(plan[0], plan[1], plan[2])) << "trial " << trial;
    EXPECT_EQ(options[0][plan[0]].cost + options[1][plan[1]].cost + options[2][plan[2]].cost, cheapest)
      << "trial " << trial;
    ++found;
  }
  // Both kinds of case were met.
  EXPECT_GT(found, 1000);
  EXPECT_GT(none, 100);
}

// Flat colour axes: on a tile of two colours and their blends the colours
// vary along the first principal axis only, so the other two are constant
// and take no transform (FlatAxis); with noise of 3e-3 (a flat axis's bound
// about 1.7e-3, beyond the whole budget at T = 1e-3, however the plan shares
// it: at 1e-3 a minor axis may take most of it) they are flat at T = 1e-2
// only. Every frame within its bound against direct, with fewer
// transforms than the same tiles without flat axes (flatTiles off), and a
// scene of three independent channels has no flat axis.
TEST(AdaptiveConvolution, AdaptiveFlatColourAxesTakeNoTransform)
{
  std::mt19937 rng(89);
  std::uniform_real_distribution<double> u(0, 1);
  const int W = 192, H = 144;
  const DisplayGeometry d{ W, H, 10 };
  const LensModel lens = gaussianGridLens(rng, 1);
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  const float warm[3] = { 0.9f, 0.6f, 0.3f }, cool[3] = { 0.1f, 0.2f, 0.5f };
  auto twoColours = [&](double noise) {
    PlanarImage im(W, H, 3);
    for (size_t p = 0; p < im.planeSize(); ++p)
    {
      // Blocks of one blend with sharp edges between them, as a rendered
      // scene's objects are.
      const int x = static_cast<int>(p % W) / 12, y = static_cast<int>(p / W) / 12;
      const float s = static_cast<float>((x * 7 + y * 13) % 5) / 4.0f;
      for (int c = 0; c < 3; ++c)
        im.channel(c)[p] = warm[c] + s * (cool[c] - warm[c]) + static_cast<float>(noise * (u(rng) - 0.5));
    }
    return im;
  };
  const PlanarImage clean = twoColours(0.0), noisy = twoColours(3e-3);
  const PlanarImage three = randomImage(rng, W, H, 3, 0, 1);
  const PlanarImage depth = surfaceDepth(*uncropped, W, H);
  const PlanarImage refClean = directBlur(uncropped, d, clean, depth);
  const PlanarImage refNoisy = directBlur(uncropped, d, noisy, depth);
  const PlanarImage refThree = directBlur(uncropped, d, three, depth);
  for (double T : { 1e-3, 1e-2 })
  {
    const auto grid =
      std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
    BlurOptions o = basesOnly(T);
    o.flatTiles = true;
    const std::string what = "T " + std::to_string(T);
    const BlurStats sClean = withinBound(grid, d, o, clean, depth, refClean, what + " two colours");
    const BlurStats sNoisy = withinBound(grid, d, o, noisy, depth, refNoisy, what + " with noise");
    const BlurStats sThree = withinBound(grid, d, o, three, depth, refThree, what + " three channels");
    ASSERT_GT(sClean.adaptiveAxesTiles, 0u) << what << " " << approximationText(sClean);
    // Two constant axes on every axes tile, a flat first axis on none.
    EXPECT_EQ(sClean.adaptiveFlatAxes, 2 * sClean.adaptiveAxesTiles) << what;
    if (T < 5e-3)
      EXPECT_EQ(sNoisy.adaptiveFlatAxes, 0u) << what;
    else
      EXPECT_GT(sNoisy.adaptiveFlatAxes, 0u) << what;
    EXPECT_EQ(sThree.adaptiveFlatAxes, 0u) << what;
    BlurOptions without = o;
    without.flatTiles = false;
    const BlurStats sWithout = withinBound(grid, d, without, clean, depth, refClean, what + " without flat axes");
    EXPECT_EQ(sWithout.adaptiveFlatAxes, 0u) << what;
    EXPECT_LT(sClean.adaptiveTransformShare, sWithout.adaptiveTransformShare) << what;
  }
}

// After the first frame a box whose fine depth steps no frame has made takes
// the box in quarters of a depth cell (a moving scene's depths move within
// them), made once and kept: every frame within its bound, a repeated frame
// the same bits, and a box made after the first frame charged as a node
// set's basis is.
TEST(AdaptiveConvolution, AdaptiveBoxBasesAfterTheFirstFrameTakeCoarseSteps)
{
  std::mt19937 rng(61);
  const LensModel lens = smoothRandomLens(rng, 3, 3, 3);
  const int W = 192, H = 144;
  const DisplayGeometry d{ W, H, 10 };
  const double T = 1e-2;
  const auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { psfEpsForTolerance(T), PSFScale::Local }));
  const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  const PlanarImage color = randomImage(rng, W, H, 3, 0, 1);
  const PlanarImage still = surfaceDepth(*grid, W, H);
  PlanarImage moved = still; // every depth a little farther: new fine steps, mostly the same quarters
  for (float& v : moved.data)
    v *= 1.01f;
  const BlurOptions o = basesOnly(T);
  BlurStats fresh, again, first, second, third;
  DepthDependentConvolution one(grid, d, o);
  const PlanarImage freshMoved = one.apply(color, moved, &fresh);
  const PlanarImage againMoved = one.apply(color, moved, &again);
  EXPECT_EQ(againMoved.data, freshMoved.data); // the fine boxes kept
  DepthDependentConvolution engine(grid, d, o);
  engine.apply(color, still, &first);
  const PlanarImage secondMoved = engine.apply(color, moved, &second);
  const PlanarImage thirdMoved = engine.apply(color, moved, &third);
  const PlanarImage fourthMoved = engine.apply(color, moved);
  ASSERT_GT(fresh.adaptiveBasisTiles, 0u);
  // Charged in the second frame, kept in the third.
  EXPECT_LT(second.adaptiveBasisTiles, fresh.adaptiveBasisTiles);
  EXPECT_GT(third.adaptiveBasisTiles, second.adaptiveBasisTiles);
  EXPECT_EQ(fourthMoved.data, thirdMoved.data);
  EXPECT_NE(thirdMoved.data, freshMoved.data); // coarse steps, not the fine ones
  const PlanarImage ref = directBlur(uncropped, d, color, moved);
  EXPECT_LE(maxDifference(freshMoved, ref) / maxAbs(color), fresh.adaptiveErrorBound);
  EXPECT_LE(maxDifference(secondMoved, ref) / maxAbs(color), second.adaptiveErrorBound);
  EXPECT_LE(maxDifference(thirdMoved, ref) / maxAbs(color), third.adaptiveErrorBound);
  EXPECT_LE(third.adaptiveErrorBound, T);
}

namespace
{
// A basis's residual bounds recomputed from the basis itself, in plain
// loops: `kernels` are the PSFs it stands for (its nodes, or its box's
// points) as weights over b.nodes; with K = k + 1 terms each kernel's
// projection is sum_l c_l term_l, c_l = sum_i w_i coeff[i n + l], term_l =
// sum_i mix[l nodes + i] node_i, over the window (rx, ry). Returns, per k,
// {largest |R|_1, largest |sum R|, sum of |R|_1, and the same two with
// kept sums}.
std::vector<std::array<double, 5>> residualBounds(const PixelPSFGrid& g,
  const DepthDependentConvolution::Impl::LocalBasis& b, int cp, int rx, int ry,
  const std::vector<std::vector<double>>& kernels)
{
  const int nb = static_cast<int>(b.nodes.size()), n = b.n, w = 2 * rx + 1, h = 2 * ry + 1;
  const int Rx = g.radiusX(), Ry = g.radiusY();
  auto sample = [&](int node, int i) {
    return static_cast<double>(g.psf(static_cast<size_t>(node), cp)[static_cast<size_t>(Ry - ry + i / w) * g.width + (Rx - rx + i % w)]);
  };
  const int S = w * h;
  std::vector<std::vector<double>> terms(n, std::vector<double>(S, 0.0));
  for (int l = 0; l < n; ++l)
    for (int i = 0; i < S; ++i)
      for (int j = 0; j < nb; ++j)
        terms[l][i] += b.mix[cp][static_cast<size_t>(l) * nb + j] * sample(b.nodes[j], i);
  std::vector<std::array<double, 5>> out(n, { 0, 0, 0, 0, 0 });
  for (const auto& weights : kernels)
  {
    std::vector<double> P(S, 0.0);
    for (int i = 0; i < S; ++i)
      for (int j = 0; j < nb; ++j)
        P[i] += weights[j] * sample(b.nodes[j], i);
    std::vector<double> R = P;
    std::vector<double> T(S, 0.0);
    double TS = 0;
    for (int k = 0; k < n; ++k)
    {
      double c = 0;
      for (int j = 0; j < nb; ++j)
        c += weights[j] * b.coeff[cp][static_cast<size_t>(j) * n + k];
      double sk = 0;
      for (int i = 0; i < S; ++i)
      {
        R[i] -= c * terms[k][i];
        sk += terms[k][i];
      }
      for (int i = 0; i < S; ++i)
        T[i] += sk * terms[k][i];
      TS += sk * sk;
      double l1 = 0, sum = 0;
      for (int i = 0; i < S; ++i)
      {
        l1 += std::abs(R[i]);
        sum += R[i];
      }
      const double kc = TS > 0 ? sum / TS : 0.0;
      double kl1 = 0, ksum = 0;
      for (int i = 0; i < S; ++i)
      {
        kl1 += std::abs(R[i] - kc * T[i]);
        ksum += R[i] - kc * T[i];
      }
      out[k] = { std::max(out[k][0], l1), std::max(out[k][1], std::abs(sum)), out[k][2] + l1,
        std::max(out[k][3], kl1), std::max(out[k][4], std::abs(ksum)) };
    }
  }
  return out;
}
} // namespace

// The bounds a basis records for each number of terms (LocalBasis: l1Max,
// sumMax, l1Sum, l1MaxKept, sumMaxKept; what every adaptive tile's bound is
// made of) are those of its residuals, recomputed in plain loops from its
// terms and coefficients: a node basis's over its nodes, a box basis's over
// its box's corners, and no point inside the box has a larger residual
// (multilinear in the box's weights, convex along each). Windows of 63, 15
// and 35 samples: the vector loops' ends too.
TEST(AdaptiveConvolution, BasesRecordTheBoundsOfTheirResiduals)
{
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(0, 1);
  Case k = randomCase(rng, 40, 30, 30, 2, 2, 2, 9, 7, 2, DepthAxis::DistanceM);
  const PixelPSFGrid& g = *k.grid;
  DepthDependentConvolution::Impl I(g, k.display);
  auto expectBounds = [&](const DepthDependentConvolution::Impl::LocalBasis& b, int cp,
                        const std::vector<std::array<double, 5>>& want, const std::string& what) {
    ASSERT_EQ(want.size(), static_cast<size_t>(b.n)) << what;
    for (int kk = 0; kk < b.n; ++kk)
    {
      const double scale = 1e-12 * std::max(1.0, want[0][0]);
      EXPECT_NEAR(b.l1Max[cp][kk], want[kk][0], scale) << what << " K " << kk + 1;
      EXPECT_NEAR(b.sumMax[cp][kk], want[kk][1], scale) << what << " K " << kk + 1;
      EXPECT_NEAR(b.l1Sum[cp][kk], want[kk][2], 8 * scale) << what << " K " << kk + 1;
      EXPECT_NEAR(b.l1MaxKept[cp][kk], want[kk][3], scale) << what << " K " << kk + 1;
      EXPECT_NEAR(b.sumMaxKept[cp][kk], want[kk][4], scale) << what << " K " << kk + 1;
    }
  };
  for (const auto& [rx, ry] : { std::pair{ 4, 3 }, std::pair{ 2, 1 }, std::pair{ 3, 2 } })
  {
    const std::string window = "window " + std::to_string(2 * rx + 1) + " x " + std::to_string(2 * ry + 1);
    // A node basis: its residuals are its nodes'.
    const auto nb = I.localBasis({ 0, 1, 3, 5, 6 }, rx, ry);
    for (int cp = 0; cp < g.channels; ++cp)
    {
      std::vector<std::vector<double>> kernels;
      for (size_t j = 0; j < nb->nodes.size(); ++j)
      {
        kernels.emplace_back(nb->nodes.size(), 0.0);
        kernels.back()[j] = 1;
      }
      expectBounds(*nb, cp, residualBounds(g, *nb, cp, rx, ry, kernels), "node basis, " + window);
    }
    // A box basis of cell (0, 0), depth cell 0: t_h in [10, 40] / 64, t_v in
    // [0, 64] / 64, t_d in [20, 24] / 64. Its residuals are its corners'.
    const std::vector<int> box{ 0, 0, 10, 40, 0, 64, 0, 20, 24 };
    const auto bb = I.boxBasis(box, 2, 2, rx, ry);
    auto weightsAt = [&](double th, double tv, double td) {
      std::vector<double> w(bb->nodes.size(), 0.0);
      for (int c = 0; c < 2; ++c)
        for (int b = 0; b < 2; ++b)
          for (int a = 0; a < 2; ++a)
          {
            const int node = (c * 2 + b) * 2 + a;
            const auto at = std::find(bb->nodes.begin(), bb->nodes.end(), node);
            const double wt = (a ? th : 1 - th) * (b ? tv : 1 - tv) * (c ? td : 1 - td);
            if (at == bb->nodes.end())
            {
              EXPECT_EQ(wt, 0.0) << "a node that weighs in the box is not in its basis";
              continue;
            }
            w[static_cast<size_t>(at - bb->nodes.begin())] += wt;
          }
      return w;
    };
    for (int cp = 0; cp < g.channels; ++cp)
    {
      std::vector<std::vector<double>> corners;
      for (double th : { 10 / 64.0, 40 / 64.0 })
        for (double tv : { 0.0, 1.0 })
          for (double td : { 20 / 64.0, 24 / 64.0 })
            corners.push_back(weightsAt(th, tv, td));
      expectBounds(*bb, cp, residualBounds(g, *bb, cp, rx, ry, corners), "box basis, " + window);
      std::vector<std::vector<double>> inside;
      for (int p = 0; p < 40; ++p)
        inside.push_back(weightsAt((10 + 30 * u(rng)) / 64, u(rng), (20 + 4 * u(rng)) / 64));
      const auto points = residualBounds(g, *bb, cp, rx, ry, inside);
      for (int kk = 0; kk < bb->n; ++kk)
      {
        EXPECT_LE(points[kk][0], bb->l1Max[cp][kk] * (1 + 1e-12) + 1e-15) << window << " K " << kk + 1;
        EXPECT_LE(points[kk][3], bb->l1MaxKept[cp][kk] * (1 + 1e-12) + 1e-15) << window << " K " << kk + 1;
      }
    }
  }
}
