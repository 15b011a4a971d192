// The engine against the independent brute-force reference (ReferenceBlur.h)
// and against closed-form cases.
#include "ConvolutionMethods.h"
#include "DepthDependentConvolution.h"
#include "LensError.h"
#include "ReferenceBlur.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <thread>

using namespace lenssim;

namespace
{
struct Case
{
  std::shared_ptr<PixelPSFGrid> grid;
  reference::Grid ref;
  DisplayGeometry display;
};

// A random grid of asymmetric random PSFs (odd support sw x sh) over the
// field of a W x H display.
Case randomCase(std::mt19937& rng, int W, int H, double fov, int nh, int nv, int nd, int sw, int sh,
  int channels, DepthAxis axis)
{
  std::uniform_real_distribution<double> u(0, 1);
  Case k;
  k.display = { W, H, fov };
  auto g = std::make_shared<PixelPSFGrid>();
  const double half = fov / 2;
  auto axisOf = [&](int n, double lo, double hi) {
    std::vector<double> a;
    for (int i = 0; i < n; ++i)
      a.push_back(n == 1 ? (lo + hi) / 2 : lo + (hi - lo) * (i + 0.3 * u(rng)) / (n - 0.7));
    return a;
  };
  g->hAnglesDeg = axisOf(nh, -half * 0.8, half * 0.8);
  g->vAnglesDeg = axisOf(nv, -half * 0.6, half * 0.6);
  g->depthAxis = axis;
  g->depths = axis == DepthAxis::DistanceM ? axisOf(nd, 0.5, 4.0) : axisOf(nd, 0.2, 2.5);
  g->width = sw;
  g->height = sh;
  g->channels = channels;
  const size_t n = static_cast<size_t>(nh) * nv * nd;
  g->psfs.resize(n);
  g->scaleX.assign(n, 1);
  g->scaleY.assign(n, 1);
  g->energyKept.assign(n, 1);
  k.ref.h = g->hAnglesDeg;
  k.ref.v = g->vAnglesDeg;
  k.ref.d = g->depths;
  k.ref.vergence = axis == DepthAxis::VergenceD;
  k.ref.w = sw;
  k.ref.hgt = sh;
  for (size_t node = 0; node < n; ++node)
  {
    PlanarImage p(sw, sh, channels);
    for (int c = 0; c < channels; ++c)
    {
      double s = 0;
      for (int i = 0; i < sw * sh; ++i)
        s += p.channel(c)[i] = static_cast<float>(std::pow(u(rng), 3));
      for (int i = 0; i < sw * sh; ++i)
        p.channel(c)[i] = static_cast<float>(p.channel(c)[i] / s);
    }
    g->psfs[node] = p;
  }
  k.grid = g;
  return k;
}

reference::Grid refChannel(const Case& k, int c)
{
  reference::Grid r = k.ref;
  for (const auto& p : k.grid->psfs)
    r.psf.emplace_back(p.channel(c), p.channel(c) + p.planeSize());
  return r;
}

PlanarImage randomImage(std::mt19937& rng, int W, int H, int C, double lo = 0, double hi = 1)
{
  std::uniform_real_distribution<double> u(lo, hi);
  PlanarImage img(W, H, C);
  for (float& v : img.data)
    v = static_cast<float>(u(rng));
  return img;
}

PlanarImage randomDepth(std::mt19937& rng, int W, int H)
{
  std::uniform_real_distribution<double> u(0, 1);
  PlanarImage d(W, H, 1);
  for (float& v : d.data)
  {
    const double x = u(rng);
    // Beyond both ends, on planes, between, and infinity.
    v = x < 0.05 ? INFINITY : static_cast<float>(0.1 + 6 * u(rng));
  }
  return d;
}

reference::Image refImage(const PlanarImage& img, int c)
{
  reference::Image r{ img.width, img.height, {} };
  for (size_t i = 0; i < img.planeSize(); ++i)
    r.px.push_back(img.channel(c)[i]);
  return r;
}

double maxAbs(const PlanarImage& img)
{
  double m = 0;
  for (float v : img.data)
    m = std::max(m, static_cast<double>(std::abs(v)));
  return m;
}

// The reference a method is held to: direct (gather) on `grid`.
PlanarImage directBlur(const std::shared_ptr<PixelPSFGrid>& grid, const DisplayGeometry& d, const PlanarImage& color,
  const PlanarImage& depth)
{
  BlurOptions exact;
  exact.method = BlurMethod::Direct;
  return DepthDependentConvolution(grid, d, exact).apply(color, depth);
}
} // namespace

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

TEST(DepthDependentConvolution, LowRankErrorFallsWithKAndStaysWithinItsBound)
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

namespace
{
// Calls f(method, mode, options) for every method in every mode; adaptive
// with `tolerance`.
template <typename F>
void forEveryMethodAndMode(double tolerance, F f)
{
  for (BlurMethod method : { BlurMethod::Direct, BlurMethod::FFT, BlurMethod::LowRank, BlurMethod::Adaptive })
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
    {
      BlurOptions o;
      o.method = method;
      o.mode = mode;
      o.tolerance = method == BlurMethod::Adaptive ? tolerance : 0.0;
      f(method, mode, o);
    }
}
} // namespace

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

namespace
{
// Two planes: a bright square on a dark background, at different depths.
struct Occlusion
{
  std::shared_ptr<PixelPSFGrid> grid;
  DisplayGeometry display{ 64, 64, 30 };
  PlanarImage color{ 64, 64, 1 }, depth{ 64, 64, 1 };
  Occlusion(bool blurredForeground)
  {
    grid = std::make_shared<PixelPSFGrid>();
    grid->hAnglesDeg = { 0 };
    grid->vAnglesDeg = { 0 };
    grid->depthAxis = DepthAxis::DistanceM;
    grid->depths = { 1.0, 5.0 };
    grid->width = grid->height = 15;
    grid->channels = 1;
    PlanarImage delta(15, 15, 1), box(15, 15, 1);
    delta.at(0, 7, 7) = 1;
    for (float& v : box.data)
      v = 1.0f / 225;
    grid->psfs = blurredForeground ? std::vector<PlanarImage>{ box, delta } : std::vector<PlanarImage>{ delta, box };
    for (int r = 0; r < 64; ++r)
      for (int c = 0; c < 64; ++c)
      {
        const bool square = r >= 24 && r < 40 && c >= 24 && c < 40;
        color.at(0, r, c) = square ? 1.0f : 0.0f;
        depth.at(0, r, c) = square ? 1.0f : 5.0f; // the square is the foreground
      }
  }
  PlanarImage blur(BlurMode mode, BlurMethod method) const
  {
    BlurOptions o;
    o.mode = mode;
    o.method = method;
    return DepthDependentConvolution(grid, display, o).apply(color, depth);
  }
};
} // namespace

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

// Model only what the scene requires: pruning the nodes with zero weight is
// exact (within 1e-6 of the peak), and the energy threshold's error stays
// within the bound the tool states (2 eps max|colour|) on random scenes.
TEST(DepthDependentConvolution, PruningIsExactAndTheEpsBoundHolds)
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

namespace
{
// A lens whose blur varies strongly across a small field: nearly a point on
// the left, 5 samples wide on the right, so the own supports of the nodes
// (and the tiles' supports) differ by an order of magnitude.
LensModel sharpToBlurryLens()
{
  LensModel lens = test::gaussianLens(3, 2, 2, 41);
  lens.hAnglesDeg = { -1.5, 0.0, 1.5 };
  lens.vAnglesDeg = { -0.8, 0.8 };
  for (size_t node = 0; node < lens.nodeCount(); ++node)
  {
    const size_t h = node % 3, d = node / 6;
    const double s = (h == 0 ? 0.4 : h == 1 ? 1.5 : 5.0) * (d == 0 ? 1.0 : 1.3);
    lens.psfs[node] = test::gaussianPSF(41, 41, s, 0.8 * s, 0, 0);
    checkAndNormalisePSF(lens.psfs[node], "test");
  }
  return lens;
}
} // namespace

// fft convolves each tile over the own supports of the nodes that weigh
// there, on a transform just large enough: sharp tiles get small windows and
// small transforms, and the result stays within the stated bound of the
// uncropped blur (and equal to the unpruned one at eps = 0).
TEST(DepthDependentConvolution, EachTilesSupportComesFromTheEnergyThreshold)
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

namespace
{
// A smooth lens (the way real PSFs vary: widths and astigmatism changing
// over the field and with depth, three slightly different channels) whose
// nodes are far from identical but close to a few-term family.
LensModel smoothRandomLens(std::mt19937& rng, size_t nh, size_t nv, size_t nd)
{
  std::uniform_real_distribution<double> u(0, 1);
  LensModel lens = test::gaussianLens(nh, nv, nd, 41, 3, DepthAxis::VergenceD);
  for (size_t node = 0; node < lens.nodeCount(); ++node)
  {
    const size_t h = node % nh, v = (node / nh) % nv, dd = node / (nh * nv);
    const double s = 1.0 + 0.5 * h + 0.3 * v + 0.6 * dd + 0.2 * u(rng);
    lens.psfs[node] = test::gaussianPSF(41, 41, s, s * (0.8 + 0.1 * v + 0.1 * u(rng)), 0.3 * u(rng), 0.3 * u(rng), 3);
    checkAndNormalisePSF(lens.psfs[node], "test");
  }
  return lens;
}

// |a - b| at its largest.
double maxDifference(const PlanarImage& a, const PlanarImage& b)
{
  double e = 0;
  for (size_t i = 0; i < a.data.size(); ++i)
    e = std::max(e, static_cast<double>(std::abs(a.data[i] - b.data[i])));
  return e;
}
} // namespace

// adaptive against the blur of the uncropped PSFs (direct at eps 0): the
// measured error never exceeds the bound the frame states, and that bound
// never exceeds the tolerance. Proven for gather (a pixel's kernel is a
// convex mix of its tile's nodes) and scatter (a pixel receives each node's
// light once); measured for layered.
TEST(DepthDependentConvolution, AdaptiveStaysWithinItsStatedBoundAndTheTolerance)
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
TEST(DepthDependentConvolution, AdaptiveOnRandomPSFsHoldsItsBound)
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

TEST(DepthDependentConvolution, AdaptiveNeedsAToleranceAboveTheCropBound)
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
TEST(DepthDependentConvolution, AdaptiveTakesFewerTermsWhereTheImageIsFlat)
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

// Exact fft splits its transforms where a tile's nodes differ only in their
// vertical angle (FFTConvolution.cxx: the row weights between the column and
// row passes, in gather's inverses and in scatter's and layered's forwards).
// Against direct in every mode, on grids with 2 and 3 vertical nodes, so
// that tiles hold such groups, with random PSFs, depths and colours.
TEST(DepthDependentConvolution, SplitTransformsAgreeWithDirectInEveryMode)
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
TEST(DepthDependentConvolution, SplitTransformsSkipRowsWhereAGroupWeighsNothing)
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

// Adaptive gather convolves a tile in space where that costs less than its
// transforms (small PSFs): the same sum as exact over the same window, so
// it agrees with direct to float rounding. Random, asymmetric PSFs (a
// flipped or shifted kernel, a row factor on the wrong node, a run that
// stops short all show as errors of the colours' order), depths on every
// plane and beyond, one and three PSF channels, tiles wider than 64 pixels
// and narrower than 16 (every remainder loop of the correlation).
TEST(DepthDependentConvolution, AdaptiveSpatialTilesAgreeWithDirect)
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
TEST(DepthDependentConvolution, AdaptiveSpatialTilesOnOwnWindowsHoldTheBound)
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
TEST(DepthDependentConvolution, AdaptiveFlatTilesHoldTheirBound)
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
TEST(DepthDependentConvolution, AdaptiveChargesABasisMadeAfterTheFirstFrame)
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

namespace
{
// Adaptive on transforms only (no tiles in space, none flat: the share of
// fft's transforms is the bases'), on tiles smaller than the angular cells.
BlurOptions basesOnly(double T)
{
  BlurOptions o;
  o.method = BlurMethod::Adaptive;
  o.tolerance = T;
  o.spatialTiles = false;
  o.flatTiles = false;
  o.fftSize = 64;
  return o;
}

// The frame `o` blurs, against `ref` (direct), within the bound it states,
// and that bound within the tolerance; its stats.
BlurStats withinBound(const std::shared_ptr<PixelPSFGrid>& grid, const DisplayGeometry& d, const BlurOptions& o,
  const PlanarImage& color, const PlanarImage& depth, const PlanarImage& ref, const std::string& what)
{
  BlurStats s;
  const PlanarImage out = DepthDependentConvolution(grid, d, o).apply(color, depth, &s);
  EXPECT_LE(maxDifference(out, ref) / maxAbs(color), s.adaptiveErrorBound) << what;
  EXPECT_LE(s.adaptiveErrorBound, o.tolerance) << what;
  return s;
}

// A scene of surfaces: a slanted floor-like plane (distance growing with the
// row) and, in the middle, a nearer card: tiles on one surface have a narrow
// range of depths, tiles on the card's edge two.
PlanarImage surfaceDepth(const PixelPSFGrid& grid, int W, int H)
{
  PlanarImage depth(W, H, 1);
  const double lo = grid.depths.front(), hi = grid.depths.back();
  for (int r = 0; r < H; ++r)
    for (int x = 0; x < W; ++x)
    {
      const bool card = x > W / 3 && x < 2 * W / 3 && r > H / 3 && r < 2 * H / 3;
      // In the grid's own depth unit, a fraction of its span.
      const double f = card ? 0.1 : 0.35 + 0.5 * r / H;
      const double axis = lo + f * (hi - lo);
      depth.at(0, r, x) = static_cast<float>(grid.depthAxis == DepthAxis::DistanceM ? axis : 1.0 / axis);
    }
  return depth;
}
} // namespace

// A gather tile inside one angular cell takes the basis of the PSFs its
// pixels mix (the box of their weights, FFTConvolution.cxx's boxBasis), not
// of its nodes: on a smooth lens and a scene of surfaces, at the same
// tolerance, the box bases run fewer transforms than the node bases, and
// both stay within the bound they state against direct on the uncropped
// PSFs. On random depths (every tile spans its depth cells) the box bases
// hold the bound too.
TEST(DepthDependentConvolution, AdaptiveBoxBasesTakeFewerTermsThanNodeBases)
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
TEST(DepthDependentConvolution, AdaptiveKeptSumsTakeFewerTermsOnBrightTiles)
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

// A 3 x 3 x 3 grid of elliptical Gaussians (41 px) that widen with h, v and
// depth, a little random, with `channels` PSF channels (the same shape in
// each).
LensModel gaussianGridLens(std::mt19937& rng, int channels)
{
  std::uniform_real_distribution<double> u(0, 1);
  LensModel lens = test::gaussianLens(3, 3, 3, 41, channels, DepthAxis::VergenceD);
  for (size_t node = 0; node < lens.nodeCount(); ++node)
  {
    const size_t h = node % 3, v = (node / 3) % 3, dd = node / 9;
    const double s = 1.0 + 0.5 * h + 0.3 * v + 0.6 * dd + 0.2 * u(rng);
    lens.psfs[node] =
      test::gaussianPSF(41, 41, s, s * (0.8 + 0.1 * v + 0.1 * u(rng)), 0.3 * u(rng), 0.3 * u(rng), channels);
    checkAndNormalisePSF(lens.psfs[node], "test");
  }
  return lens;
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
TEST(DepthDependentConvolution, AdaptiveColourAxesTakeFewerTransformsOnFewHues)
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

// The colour axes' plan is the cheapest combination of the axes' options
// that fits the budget on every channel: against every combination tried,
// on random options (flat, terms, nodes; bounds that need not fall as costs
// rise) and random rotations, with budgets that fit nothing, some and all.
TEST(DepthDependentConvolution, TheAxesPlanIsTheCheapestThatFits)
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
TEST(DepthDependentConvolution, AdaptiveFlatColourAxesTakeNoTransform)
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
TEST(DepthDependentConvolution, AdaptiveBoxBasesAfterTheFirstFrameTakeCoarseSteps)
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
