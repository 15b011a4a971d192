// The engine at the extremes (issue: robust under bad input, numerically
// stable at the extremes), each with its tolerance.
#include "DepthDependentConvolution.h"
#include "LensError.h"
#include "ReferenceBlur.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace lenssim;

namespace
{
std::shared_ptr<PixelPSFGrid> uniformGrid(const std::vector<PlanarImage>& psfs, std::vector<double> depths,
  DepthAxis axis = DepthAxis::DistanceM)
{
  auto g = std::make_shared<PixelPSFGrid>();
  g->hAnglesDeg = { 0 };
  g->vAnglesDeg = { 0 };
  g->depths = std::move(depths);
  g->depthAxis = axis;
  g->width = psfs[0].width;
  g->height = psfs[0].height;
  g->channels = psfs[0].channels;
  g->psfs = psfs;
  g->scaleX.assign(psfs.size(), 1);
  g->scaleY.assign(psfs.size(), 1);
  g->energyKept.assign(psfs.size(), 1);
  return g;
}

PlanarImage delta(int size)
{
  PlanarImage p(size, size, 1);
  p.at(0, size / 2, size / 2) = 1.0f;
  return p;
}

PlanarImage disk(int size, double radius)
{
  PlanarImage p(size, size, 1);
  double s = 0;
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c)
      if (std::hypot(r - size / 2, c - size / 2) <= radius)
        s += p.at(0, r, c) = 1.0f;
  for (float& v : p.data)
    v = static_cast<float>(v / s);
  return p;
}

PlanarImage constant(int W, int H, int C, float v)
{
  PlanarImage p(W, H, C);
  std::fill(p.data.begin(), p.data.end(), v);
  return p;
}

const BlurMethod kExact[] = { BlurMethod::Direct, BlurMethod::FFT };
const BlurMode kModes[] = { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered };
} // namespace

TEST(Extremes, DeltaPSFsReturnTheInput)
{
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(0, 1);
  PlanarImage color(37, 23, 3);
  for (float& v : color.data)
    v = u(rng);
  for (int size : { 1, 3, 9 })
  {
    auto g = uniformGrid({ delta(size), delta(size) }, { 1.0, 2.0 });
    PlanarImage depth = constant(37, 23, 1, 1.5f);
    for (BlurMethod m : kExact)
      for (BlurMode mode : kModes)
      {
        BlurOptions o;
        o.method = m;
        o.mode = mode;
        const PlanarImage out = DepthDependentConvolution(g, { 37, 23, 30 }, o).apply(color, depth);
        for (size_t i = 0; i < out.data.size(); ++i)
          ASSERT_NEAR(out.data[i], color.data[i], 1e-6) << size << " " << blurMethodName(m) << " " << blurModeName(mode);
      }
  }
}

TEST(Extremes, OneByOneByOneGridOneByOneImageAndImagesSmallerThanThePSF)
{
  auto g = uniformGrid({ disk(15, 6) }, { 1.0 });
  for (auto [W, H] : { std::pair{ 1, 1 }, { 3, 2 }, { 7, 15 } })
  {
    PlanarImage color(W, H, 1);
    for (size_t i = 0; i < color.data.size(); ++i)
      color.data[i] = static_cast<float>(i % 3);
    PlanarImage depth = constant(W, H, 1, INFINITY);
    reference::Grid rg{ { 0 }, { 0 }, { 1.0 }, false, 15, 15, { std::vector<double>(g->psfs[0].data.begin(), g->psfs[0].data.end()) } };
    reference::Image rc{ W, H, std::vector<double>(color.data.begin(), color.data.end()) };
    reference::Image rd{ W, H, std::vector<double>(depth.data.begin(), depth.data.end()) };
    const reference::Image expected = reference::blur(rg, rc, rd, 40, false);
    for (BlurMethod m : kExact)
    {
      BlurOptions o;
      o.method = m;
      const PlanarImage out = DepthDependentConvolution(g, { W, H, 40 }, o).apply(color, depth);
      for (size_t i = 0; i < out.data.size(); ++i)
        ASSERT_NEAR(out.data[i], expected.px[i], 1e-5) << W << "x" << H << " " << blurMethodName(m);
    }
  }
}

TEST(Extremes, A255PixelPSFAgreesWithTheReference)
{
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(0, 1);
  PlanarImage big(255, 255, 1);
  double s = 0;
  for (float& v : big.data)
    s += v = static_cast<float>(u(rng) * u(rng));
  for (float& v : big.data)
    v = static_cast<float>(v / s);
  auto g = uniformGrid({ big, disk(255, 100) }, { 1.0, 3.0 });
  const int W = 24, H = 18;
  PlanarImage color(W, H, 1), depth(W, H, 1);
  for (int i = 0; i < W * H; ++i)
  {
    color.data[i] = static_cast<float>(u(rng));
    depth.data[i] = static_cast<float>(0.5 + 3 * u(rng));
  }
  reference::Grid rg{ { 0 }, { 0 }, { 1.0, 3.0 }, false, 255, 255, {} };
  for (const auto& p : g->psfs)
    rg.psf.emplace_back(p.data.begin(), p.data.end());
  const reference::Image expected = reference::blur(rg, { W, H, std::vector<double>(color.data.begin(), color.data.end()) },
    { W, H, std::vector<double>(depth.data.begin(), depth.data.end()) }, 30, false);
  for (BlurMethod m : kExact)
  {
    BlurOptions o;
    o.method = m;
    const PlanarImage out = DepthDependentConvolution(g, { W, H, 30 }, o).apply(color, depth);
    for (size_t i = 0; i < out.data.size(); ++i)
      ASSERT_NEAR(out.data[i], expected.px[i], 1e-5) << blurMethodName(m);
  }
}

TEST(Extremes, DepthsOnBetweenAndBeyondPlanesOneMillimetreApart)
{
  // Planes 1 mm apart: 1.000 and 1.001 m, a delta and a disk.
  auto g = uniformGrid({ delta(9), disk(9, 4) }, { 1.000, 1.001 });
  PlanarImage color(16, 16, 1);
  color.at(0, 8, 8) = 1.0f;
  const float depths[] = { 0.5f, 1.000f, 1.0005f, 1.001f, 2.0f, INFINITY };
  const double farWeight[] = { 0, 0, 0.5, 1, 1, 1 };
  for (int k = 0; k < 6; ++k)
  {
    PlanarImage depth = constant(16, 16, 1, depths[k]);
    for (BlurMethod m : kExact)
    {
      BlurOptions o;
      o.method = m;
      const PlanarImage out = DepthDependentConvolution(g, { 16, 16, 10 }, o).apply(color, depth);
      const double centre = (1 - farWeight[k]) * 1.0 + farWeight[k] * g->psfs[1].at(0, 4, 4);
      // Float depth (1.0005 is not exact in float): 1e-3 tolerance on the weight.
      EXPECT_NEAR(out.at(0, 8, 8), centre, 1e-3) << depths[k] << " " << blurMethodName(m);
    }
  }
  // Either depth axis at infinity: vergence 0 is the far end.
  auto gv = uniformGrid({ disk(9, 4), delta(9) }, { 0.0, 1.0 }, DepthAxis::VergenceD);
  PlanarImage depth = constant(16, 16, 1, INFINITY);
  const PlanarImage out = DepthDependentConvolution(gv, { 16, 16, 10 }, {}).apply(color, depth);
  EXPECT_NEAR(out.at(0, 8, 8), gv->psfs[0].at(0, 4, 4), 1e-6);
}

TEST(Extremes, HighDynamicRangeFFTMatchesDirectAndStaysNonNegative)
{
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  const int W = 96, H = 80;
  PlanarImage color(W, H, 1), depth(W, H, 1);
  for (int i = 0; i < W * H; ++i)
  {
    color.data[i] = static_cast<float>(std::pow(10.0, -6 + 10 * u(rng))); // 1e-6 to 1e4
    depth.data[i] = static_cast<float>(0.4 + 4 * u(rng));
  }
  auto g = uniformGrid({ disk(21, 9), disk(21, 3), delta(21) }, { 0.5, 1.5, 4.0 });
  BlurOptions od, of;
  od.method = BlurMethod::Direct;
  of.method = BlurMethod::FFT;
  for (BlurMode mode : kModes)
  {
    od.mode = of.mode = mode;
    const PlanarImage d = DepthDependentConvolution(g, { W, H, 30 }, od).apply(color, depth);
    const PlanarImage f = DepthDependentConvolution(g, { W, H, 30 }, of).apply(color, depth);
    double peak = 0;
    for (float v : d.data)
      peak = std::max(peak, static_cast<double>(v));
    for (size_t i = 0; i < d.data.size(); ++i)
    {
      ASSERT_GE(f.data[i], 0.0f) << blurModeName(mode);
      if (d.data[i] > 1e-3 * peak)
        ASSERT_LT(std::abs(f.data[i] - d.data[i]) / d.data[i], 1e-4) << blurModeName(mode) << " at " << i;
    }
  }
}

TEST(Extremes, EvenSizedLensPSFsAndFaintTailsWithEpsZero)
{
  // Lens PSFs 40 x 40 (even) with a long faint tail: the pixel PSFs keep all
  // of it at eps = 0 and the blur of a constant stays constant.
  LensModel lens = test::gaussianLens(2, 2, 2, 40);
  for (auto& p : lens.psfs)
  {
    for (int r = 0; r < 40; ++r)
      for (int c = 0; c < 40; ++c)
        p.at(0, r, c) += 1e-7f * static_cast<float>(1 + (r * 40 + c) % 5);
    checkAndNormalisePSF(p, "tail");
  }
  DisplayGeometry d{ 64, 48, 40 };
  auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(lens, d, { 0.0, PSFScale::Local }));
  for (double kept : grid->energyKept)
    EXPECT_DOUBLE_EQ(kept, 1.0);
  PlanarImage color = constant(64, 48, 1, 0.25f), depth = constant(64, 48, 1, 1.7f);
  for (BlurMethod m : kExact)
  {
    BlurOptions o;
    o.method = m;
    const PlanarImage out = DepthDependentConvolution(grid, d, o).apply(color, depth);
    for (float v : out.data)
      ASSERT_NEAR(v, 0.25, 1e-6);
  }
}
