// The engine (DepthDependentConvolution.h: options, the method choice,
// regions, threads, recycled outputs, bad inputs) against the independent
// brute-force reference (ReferenceBlur.h) and closed-form cases. Each
// method's own tests are in its file's mirror: TestFFTConvolution.cxx,
// TestAdaptiveConvolution.cxx.
#include "ConvolutionMethods.h"
#include "ConvolutionCases.h"
#include "DepthDependentConvolution.h"
#include "LensError.h"
#include "ReferenceBlur.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <tbb/parallel_for.h>

#include <atomic>
#include <thread>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

using namespace lenssim;
using namespace lenssim::test;

// A thread's transform buffers come back to it (the same block for the
// same size, or one at most twice as large), up to its count and bytes;
// an empty buffer takes nothing. On a fresh thread, so that no earlier
// test's buffers are kept.
TEST(DepthDependentConvolution, TransformBuffersComeBackToTheirThread)
{
  std::thread([] {
    float* first = nullptr;
    float* second = nullptr;
    {
      FFTWBuffer<float> a(1000);
      ASSERT_NE(a.p, nullptr);
      first = a.p;
      a.p[999] = 1.0f; // the whole block is writable
    }
    {
      FFTWBuffer<float> b(1000);
      EXPECT_EQ(b.p, first) << "the same size takes the block given back";
      FFTWBuffer<float> c(1000);
      EXPECT_NE(c.p, first) << "a block in use is not handed out twice";
      second = c.p;
    }
    {
      FFTWBuffer<float> small(600);
      EXPECT_TRUE(small.p == first || small.p == second) << "at most twice the size asked for serves";
      FFTWBuffer<float> tiny(100);
      EXPECT_TRUE(tiny.p != first && tiny.p != second) << "not a block more than twice as large";
    }
    FFTWBuffer<float> none(0);
    EXPECT_EQ(none.p, nullptr);
    // Beyond 16 MB kept, a block goes back to the allocator: beside the
    // small blocks above (two of 4000 bytes, one of 400), only one of three
    // 8 MB blocks given back fits.
    const size_t small = TransformBufferPool::keptBytes();
    EXPECT_EQ(small, 2 * 4000u + 400u);
    {
      std::vector<std::unique_ptr<FFTWBuffer<float>>> held;
      for (int i = 0; i < 3; ++i)
        held.push_back(std::make_unique<FFTWBuffer<float>>(size_t(2) << 20));
      EXPECT_EQ(TransformBufferPool::keptBytes(), small) << "blocks in use are not kept";
    }
    EXPECT_LE(TransformBufferPool::keptBytes(), size_t(16) << 20);
    EXPECT_EQ(TransformBufferPool::keptBytes(), small + (size_t(8) << 20)) << "the cap counts every kept block";
  }).join();
}

TEST(DepthDependentConvolution, AgreesWithBruteForceReference)
{
  std::mt19937 rng(1234);
  int cases = 0;
  for (DepthAxis axis : { DepthAxis::DistanceM, DepthAxis::VergenceD })
  {
    for (int trial = 0; trial < 4; ++trial)
    {
      const int W = 23 + trial * 5, H = 17 + trial * 3;
      const int nh = 1 + trial % 3, nv = 1 + (trial + 1) % 3, nd = 1 + (trial + 2) % 3;
      const int sw = 3 + 2 * (trial % 3), sh = 5 + 2 * ((trial + 1) % 2);
      const int channels = trial == 3 ? 3 : 1;
      Case k = randomCase(rng, W, H, 30 + 10 * trial, nh, nv, nd, sw, sh, channels, axis);
      PlanarImage color = randomImage(rng, W, H, 3);
      PlanarImage depth = randomDepth(rng, W, H);
      const reference::Image rdepth = refImage(depth, 0);
      for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter })
      {
        std::vector<reference::Image> expected;
        for (int c = 0; c < 3; ++c)
          expected.push_back(reference::blur(refChannel(k, channels == 3 ? c : 0), refImage(color, c), rdepth,
            k.display.fovHDeg, mode == BlurMode::Scatter));
        for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT, BlurMethod::Auto })
        {
          BlurOptions o;
          o.method = method;
          o.mode = mode;
          DepthDependentConvolution engine(k.grid, k.display, o);
          BlurStats stats;
          PlanarImage out = engine.apply(color, depth, &stats);
          ASSERT_EQ(out.channels, 3);
          const double peak = maxAbs(color);
          double worst = 0;
          for (int c = 0; c < 3; ++c)
            for (size_t i = 0; i < out.planeSize(); ++i)
              worst = std::max(worst, std::abs(out.channel(c)[i] - expected[c].px[i]));
          EXPECT_LT(worst, 1e-5 * peak) << depthAxisName(axis) << " trial " << trial << " "
                                        << blurModeName(mode) << " " << blurMethodName(method);
          EXPECT_GT(stats.clampedDepthShare, 0.0); // the random depths go beyond the planes
          ++cases;
        }
      }
    }
  }
  EXPECT_EQ(cases, 48);
}

TEST(DepthDependentConvolution, SingleBrightPixelDrawsThePSFInPlace)
{
  std::mt19937 rng(7);
  Case k = randomCase(rng, 31, 25, 20, 1, 1, 1, 7, 5, 1, DepthAxis::DistanceM);
  // An L-shaped PSF: its orientation cannot be mistaken.
  PlanarImage& p = k.grid->psfs[0];
  std::fill(p.data.begin(), p.data.end(), 0.0f);
  p.at(0, 0, 6) = 0.5f;  // top right: light lands up and right of the source
  p.at(0, 2, 3) = 0.25f; // centre
  p.at(0, 4, 0) = 0.25f; // bottom left
  PlanarImage color(31, 25, 1);
  color.at(0, 12, 15) = 1.0f;
  PlanarImage depth(31, 25, 1);
  std::fill(depth.data.begin(), depth.data.end(), 1.0f);
  for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT })
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
    {
      BlurOptions o;
      o.method = method;
      o.mode = mode;
      PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth);
      EXPECT_NEAR(out.at(0, 12 - 2, 15 + 3), 0.5, 1e-6) << blurMethodName(method) << blurModeName(mode);
      EXPECT_NEAR(out.at(0, 12, 15), 0.25, 1e-6);
      EXPECT_NEAR(out.at(0, 12 + 2, 15 - 3), 0.25, 1e-6);
      double total = 0;
      for (float v : out.data)
        total += v;
      EXPECT_NEAR(total, 1.0, 1e-5);
    }
}

// Gather and layered keep a constant image constant (borders clamp). Scatter
// does not where PSF sizes vary (it conserves each source's energy instead);
// with identical PSFs it does (IdenticalPSFsEqualOneOrdinaryConvolution).
TEST(DepthDependentConvolution, ConstantImageStaysConstant)
{
  std::mt19937 rng(99);
  Case k = randomCase(rng, 40, 30, 50, 3, 2, 3, 9, 7, 3, DepthAxis::VergenceD);
  PlanarImage color(40, 30, 3);
  std::fill(color.data.begin(), color.data.end(), 0.7f);
  PlanarImage depth = randomDepth(rng, 40, 30);
  for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT })
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Layered })
    {
      BlurOptions o;
      o.method = method;
      o.mode = mode;
      PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth);
      for (float v : out.data)
        ASSERT_NEAR(v, 0.7, 1e-5) << blurMethodName(method) << " " << blurModeName(mode);
    }
}

TEST(DepthDependentConvolution, IdenticalPSFsEqualOneOrdinaryConvolution)
{
  std::mt19937 rng(5);
  Case k = randomCase(rng, 37, 29, 40, 3, 3, 2, 9, 9, 1, DepthAxis::DistanceM);
  for (auto& p : k.grid->psfs)
    p = k.grid->psfs[0];
  PlanarImage color = randomImage(rng, 37, 29, 1);
  PlanarImage depth = randomDepth(rng, 37, 29);
  // Ordinary convolution with clamped borders, written out.
  const PlanarImage& psf = k.grid->psfs[0];
  PlanarImage expected(37, 29, 1);
  for (int r = 0; r < 29; ++r)
    for (int c = 0; c < 37; ++c)
    {
      double s = 0;
      for (int i = 0; i < 9; ++i)
        for (int j = 0; j < 9; ++j)
        {
          const int sr = std::clamp(r - (i - 4), 0, 28), sc = std::clamp(c - (j - 4), 0, 36);
          s += psf.at(0, i, j) * color.at(0, sr, sc);
        }
      expected.at(0, r, c) = static_cast<float>(s);
    }
  for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT, BlurMethod::LowRank })
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter })
    {
      BlurOptions o;
      o.method = method;
      o.mode = mode;
      o.rank = 1; // one basis term holds identical PSFs exactly
      PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth);
      for (size_t i = 0; i < out.data.size(); ++i)
        ASSERT_NEAR(out.data[i], expected.data[i], 1e-5) << blurMethodName(method) << " " << blurModeName(mode);
    }
}

TEST(DepthDependentConvolution, DepthsBeyondTheGridClamp)
{
  std::mt19937 rng(11);
  for (DepthAxis axis : { DepthAxis::DistanceM, DepthAxis::VergenceD })
  {
    Case k = randomCase(rng, 21, 19, 30, 2, 2, 3, 5, 5, 1, axis);
    PlanarImage color = randomImage(rng, 21, 19, 1);
    auto blurAt = [&](float d) {
      PlanarImage depth(21, 19, 1);
      std::fill(depth.data.begin(), depth.data.end(), d);
      BlurOptions o;
      o.method = BlurMethod::Direct;
      BlurStats s;
      PlanarImage out = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth, &s);
      return std::make_pair(out, s);
    };
    const auto& z = k.grid->depths;
    const bool v = axis == DepthAxis::VergenceD;
    // Nearest plane: largest distance coordinate is farthest for metres,
    // nearest for diopters.
    const float nearPlane = static_cast<float>(v ? 1.0 / z.back() : z.front());
    const float farPlane = static_cast<float>(v ? 1.0 / z.front() : z.back());
    auto [nearOut, ns] = blurAt(nearPlane);
    auto [tooNear, ts] = blurAt(nearPlane * 0.25f);
    auto [farOut, fs] = blurAt(farPlane);
    auto [infOut, is] = blurAt(v ? INFINITY : farPlane * 10);
    EXPECT_EQ(ns.clampedDepthShare, 0.0);
    EXPECT_EQ(ts.clampedDepthShare, 1.0);
    for (size_t i = 0; i < nearOut.data.size(); ++i)
    {
      EXPECT_NEAR(nearOut.data[i], tooNear.data[i], 1e-6);
      EXPECT_NEAR(farOut.data[i], infOut.data[i], 1e-6);
    }
  }
}

TEST(DepthDependentConvolution, SameBitsWhateverTheThreads)
{
  std::mt19937 rng(17);
  Case k = randomCase(rng, 120, 90, 50, 4, 3, 3, 15, 13, 3, DepthAxis::VergenceD);
  PlanarImage color = randomImage(rng, 120, 90, 3);
  PlanarImage depth = randomDepth(rng, 120, 90);
  forEveryMethodAndMode(0.2, [&](BlurMethod method, BlurMode mode, const BlurOptions& o) {
    DepthDependentConvolution engine(k.grid, k.display, o);
    const PlanarImage one = engine.apply(color, depth, nullptr, 1);
    const PlanarImage two = engine.apply(color, depth, nullptr, 2);
    const PlanarImage many = engine.apply(color, depth, nullptr, 7);
    EXPECT_EQ(one.data, two.data) << blurMethodName(method) << " " << blurModeName(mode);
    EXPECT_EQ(one.data, many.data) << blurMethodName(method) << " " << blurModeName(mode);
  });
}

// An output handed back (recycle) becomes a later frame's storage unzeroed:
// every method must write every sample. Filled with NaN first, a sample left
// unwritten shows; so does one written from the old values. Outputs of
// another size and a region (the VTK filter's padded extents) too.
TEST(DepthDependentConvolution, ARecycledOutputGivesTheSameBits)
{
  std::mt19937 rng(23);
  Case k = randomCase(rng, 120, 90, 50, 4, 3, 3, 15, 13, 3, DepthAxis::VergenceD);
  const PlanarImage color = randomImage(rng, 120, 90, 3);
  const PlanarImage depth = randomDepth(rng, 120, 90);
  PlanarImage regionColor(70, 50, 3), regionDepth(70, 50, 1);
  for (int ch = 0; ch < 3; ++ch)
    for (int r = 0; r < 50; ++r)
      for (int c = 0; c < 70; ++c)
      {
        regionColor.at(ch, r, c) = color.at(ch, 20 + r, 30 + c);
        if (ch == 0)
          regionDepth.at(0, r, c) = depth.at(0, 20 + r, 30 + c);
      }
  forEveryMethodAndMode(0.05, [&](BlurMethod method, BlurMode mode, const BlurOptions& o) {
    DepthDependentConvolution engine(k.grid, k.display, o);
    const PlanarImage fresh = engine.apply(color, depth);
    const PlanarImage freshRegion = engine.applyRegion(regionColor, regionDepth, 30, 20);
    for (int round = 0; round < 2; ++round)
    {
      // Larger than a frame, then a frame's own size.
      PlanarImage spare(round == 0 ? 130 : 120, 90, 3);
      std::fill(spare.data.begin(), spare.data.end(), std::numeric_limits<float>::quiet_NaN());
      engine.recycle(std::move(spare));
      const PlanarImage again = engine.apply(color, depth);
      EXPECT_EQ(fresh.data, again.data) << blurMethodName(method) << " " << blurModeName(mode) << " round " << round;
      PlanarImage spareRegion(120, 90, 3);
      std::fill(spareRegion.data.begin(), spareRegion.data.end(), std::numeric_limits<float>::quiet_NaN());
      engine.recycle(std::move(spareRegion));
      const PlanarImage region = engine.applyRegion(regionColor, regionDepth, 30, 20);
      EXPECT_EQ(freshRegion.data, region.data) << blurMethodName(method) << " " << blurModeName(mode) << " region";
      // The output just made, handed back and blurred into.
      engine.recycle(PlanarImage(again));
      EXPECT_EQ(fresh.data, engine.apply(color, depth).data) << blurMethodName(method) << " " << blurModeName(mode);
    }
  });
}

TEST(DepthDependentConvolution, LayeredKeepsASharpForegroundOutOfTheBlurredBackground)
{
  Occlusion scene(false); // sharp square in front of a blurred background
  for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT })
  {
    const PlanarImage gather = scene.blur(BlurMode::Gather, method);
    const PlanarImage layered = scene.blur(BlurMode::Layered, method);
    // Two pixels outside the square's edge: gather smears the square into
    // the background, layered does not.
    EXPECT_GT(gather.at(0, 32, 41), 0.2);
    EXPECT_LT(layered.at(0, 32, 41), 1e-5);
    // The square itself stays sharp in both.
    EXPECT_NEAR(layered.at(0, 32, 32), 1.0, 1e-5);
    EXPECT_NEAR(layered.at(0, 32, 39), 1.0, 1e-5);
  }
}

TEST(DepthDependentConvolution, LayeredSpreadsABlurredForegroundOverWhatLiesBehind)
{
  Occlusion scene(true); // blurred square in front of a sharp background
  for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT })
  {
    const PlanarImage gather = scene.blur(BlurMode::Gather, method);
    const PlanarImage layered = scene.blur(BlurMode::Layered, method);
    // Just outside the square the background is sharp (a delta): gather
    // leaves it dark, layered lets the foreground's blur spill over it.
    EXPECT_LT(gather.at(0, 32, 41), 1e-5);
    EXPECT_GT(layered.at(0, 32, 41), 0.2);
    EXPECT_NEAR(layered.at(0, 32, 41), 6.0 / 15.0, 1e-4); // 6 of the 15 box columns cover the square
  }
}

TEST(DepthDependentConvolution, BadInputsAreErrors)
{
  std::mt19937 rng(1);
  Case k = randomCase(rng, 10, 8, 30, 1, 1, 2, 3, 3, 1, DepthAxis::DistanceM);
  DepthDependentConvolution engine(k.grid, k.display, {});
  PlanarImage color(10, 8, 3);
  PlanarImage depth(10, 8, 1);
  std::fill(depth.data.begin(), depth.data.end(), 1.0f);
  depth.at(0, 3, 4) = NAN;
  try
  {
    engine.apply(color, depth);
    FAIL();
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("row 3, col 4"), std::string::npos) << e.what();
  }
  depth.at(0, 3, 4) = 0.0f;
  EXPECT_THROW(engine.apply(color, depth), LensError);
  depth.at(0, 3, 4) = -1.0f;
  EXPECT_THROW(engine.apply(color, depth), LensError);
  PlanarImage small(9, 8, 1);
  EXPECT_THROW(engine.apply(color, small), LensError);
  EXPECT_THROW(parseBlurMethod("fast"), LensError);
  EXPECT_THROW(parseBlurMode("over"), LensError);
}

// validateDepth counts each row's bad depths without a branch and searches
// only a row that has one: every bad value, anywhere in a row (the vector
// loop's body and its remainder), is found and named by its first pixel.
TEST(DepthDependentConvolution, ValidateDepthNamesTheFirstBadPixelOfEveryKind)
{
  const int W = 37, H = 5;
  PlanarImage depth(W, H, 1);
  std::fill(depth.data.begin(), depth.data.end(), 2.0f);
  depth.at(0, 1, 3) = INFINITY; // optical infinity is a depth
  depth.at(0, 2, 5) = 1e-30f;
  EXPECT_NO_THROW(validateDepth(depth, W, H, "d.exr"));
  for (float bad : { NAN, -NAN, 0.0f, -0.0f, -1.0f, -INFINITY })
    for (int c : { 0, 1, 15, 16, 31, 32, 35, 36 })
    {
      PlanarImage d = depth;
      d.at(0, 4, c) = bad;
      if (c + 1 < W)
        d.at(0, 4, W - 1) = -5.0f; // a later one in the same row is not the one named
      try
      {
        validateDepth(d, W, H, "d.exr");
        ADD_FAILURE() << bad << " at column " << c << " passed";
      }
      catch (const LensError& e)
      {
        const std::string want = "d.exr: depth at pixel (row 4, col " + std::to_string(c) + ")";
        EXPECT_EQ(std::string(e.what()).rfind(want, 0), 0u) << e.what();
      }
    }
}

TEST(DepthDependentConvolution, ZDepthConvertsAlongTheRay)
{
  DisplayGeometry d{ 4, 2, 90 };
  PlanarImage z(4, 2, 1);
  std::fill(z.data.begin(), z.data.end(), 2.0f);
  zDepthToDistance(z, d);
  // Pixel (0, 0): xt = -0.75, yt = 0.25.
  EXPECT_NEAR(z.at(0, 0, 0), 2.0 * std::sqrt(1 + 0.5625 + 0.0625), 1e-6);
}

// A region of the display (how the VTK filter serves padded update extents)
// gives the whole frame's result at least a PSF radius inside it. Its tiles
// hold other pixels than the whole frame's, so fft may convolve them over
// other windows: equal to rounding at eps = 0, within the crop bound above.
TEST(DepthDependentConvolution, ARegionMatchesTheWholeFrameWithinTheCropBound)
{
  const LensModel lens = sharpToBlurryLens();
  const DisplayGeometry d{ 200, 90, 5 };
  std::mt19937 rng(8);
  const PlanarImage color = randomImage(rng, d.width, d.height, 3, 0, 2);
  // A depth step at column 100: the region left of it sees one plane, the
  // whole frame's tiles across it both.
  PlanarImage depth(d.width, d.height, 1);
  for (int r = 0; r < d.height; ++r)
    for (int c = 0; c < d.width; ++c)
      depth.at(0, r, c) = c < 100 ? 0.5f : 1.5f;
  const int ox = 0, oy = 0, w = 100, h = 90;
  PlanarImage partColor(w, h, 3), partDepth(w, h, 1);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
    {
      for (int ch = 0; ch < 3; ++ch)
        partColor.at(ch, r, c) = color.at(ch, oy + r, ox + c);
      partDepth.at(0, r, c) = depth.at(0, oy + r, ox + c);
    }
  double largest = 0; // the largest difference at eps > 0: the test is not vacuous
  for (double eps : { 0.0, 1e-4, 1e-2 })
  {
    auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { eps, PSFScale::Local }));
    const int rx = grid->radiusX(), ry = grid->radiusY();
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
    {
      BlurOptions o;
      o.mode = mode;
      o.method = BlurMethod::FFT;
      DepthDependentConvolution engine(grid, d, o);
      const PlanarImage whole = engine.apply(color, depth);
      const PlanarImage part = engine.applyRegion(partColor, partDepth, ox, oy);
      double worst = 0;
      for (int ch = 0; ch < 3; ++ch)
        for (int r = ry; r < h - ry; ++r)
          for (int c = rx; c < w - rx; ++c)
            worst = std::max(worst, static_cast<double>(std::abs(part.at(ch, r, c) - whole.at(ch, oy + r, ox + c))));
      if (eps == 0)
        EXPECT_LT(worst, 1e-6 * maxAbs(whole)) << blurModeName(mode);
      else
        EXPECT_LE(worst, psfCropErrorBound(eps) * maxAbs(color)) << eps << " " << blurModeName(mode);
      if (eps > 0)
        largest = std::max(largest, worst);
    }
  }
  EXPECT_GT(largest, 1e-4) << "the region's windows should differ from the whole frame's somewhere";
}

// Progress and abort: the callback runs on the calling thread only, with
// fractions that grow to 1 at the end, about one per tenth; the frame is the
// same with and without it, through TBB and through a plugged-in parallel
// for (as the VTK filter plugs in vtkSMPTools); returning false abandons
// the frame with BlurAborted and skips the items not yet started.
TEST(DepthDependentConvolution, ProgressRunsOnTheCallingThreadAndAbortStops)
{
  std::mt19937 rng(31);
  const int W = 300, H = 200;
  Case k = randomCase(rng, W, H, 40, 3, 3, 2, 9, 9, 1, DepthAxis::DistanceM);
  const PlanarImage color = randomImage(rng, W, H, 3);
  const PlanarImage depth = randomDepth(rng, W, H);
  for (const BlurMethod method : { BlurMethod::FFT, BlurMethod::Direct })
    for (const bool plugged : { false, true })
    {
      BlurOptions o;
      o.method = method;
      o.fftSize = 64; // many tiles
      const PlanarImage plain = DepthDependentConvolution(k.grid, k.display, o).apply(color, depth);
      DepthDependentConvolution engine(k.grid, k.display, o);
      std::atomic<size_t> items{ 0 };
      if (plugged)
        engine.setParallelFor([&](size_t b, size_t e, const std::function<void(size_t)>& body) {
          tbb::parallel_for(b, e, [&](size_t i) {
            ++items;
            body(i);
          });
        });
      const std::thread::id me = std::this_thread::get_id();
      std::vector<double> seen;
      bool otherThread = false;
      engine.setProgressCallback([&](double f) {
        otherThread |= std::this_thread::get_id() != me;
        seen.push_back(f);
        return true;
      });
      const PlanarImage out = engine.apply(color, depth);
      EXPECT_EQ(out.data, plain.data) << blurMethodName(method) << (plugged ? " plugged" : "");
      EXPECT_FALSE(otherThread);
      ASSERT_GE(seen.size(), 2u);
      EXPECT_LE(seen.size(), 30u); // about a tenth at a time, not per item
      EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
      EXPECT_EQ(seen.back(), 1.0);
      // Abort at the first report: the frame is abandoned, and with the
      // plugged-in loop fewer items start than a whole frame runs.
      const size_t whole = items.exchange(0);
      engine.setProgressCallback([](double) { return false; });
      EXPECT_THROW(engine.apply(color, depth), BlurAborted) << blurMethodName(method);
      if (plugged)
        EXPECT_LE(items.load(), whole);
    }
}
