#pragma once
// What the engine's tests share (TestDepthDependentConvolution.cxx and each
// method's own, TestFFTConvolution.cxx and TestAdaptiveConvolution.cxx):
// random grids of random PSFs with their brute-force reference
// (ReferenceBlur.h), random images and depths, test lenses and scenes, and
// the method every other is held to, direct.
#include "DepthDependentConvolution.h"
#include "ReferenceBlur.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <vector>

namespace lenssim::test
{
struct Case
{
  std::shared_ptr<PixelPSFGrid> grid;
  reference::Grid ref;
  DisplayGeometry display;
};

// A random grid of asymmetric random PSFs (odd support sw x sh) over the
// field of a W x H display.
inline Case randomCase(std::mt19937& rng, int W, int H, double fov, int nh, int nv, int nd, int sw, int sh,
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

inline reference::Grid refChannel(const Case& k, int c)
{
  reference::Grid r = k.ref;
  for (const auto& p : k.grid->psfs)
    r.psf.emplace_back(p.channel(c), p.channel(c) + p.planeSize());
  return r;
}

inline PlanarImage randomImage(std::mt19937& rng, int W, int H, int C, double lo = 0, double hi = 1)
{
  std::uniform_real_distribution<double> u(lo, hi);
  PlanarImage img(W, H, C);
  for (float& v : img.data)
    v = static_cast<float>(u(rng));
  return img;
}

inline PlanarImage randomDepth(std::mt19937& rng, int W, int H)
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

inline reference::Image refImage(const PlanarImage& img, int c)
{
  reference::Image r{ img.width, img.height, {} };
  for (size_t i = 0; i < img.planeSize(); ++i)
    r.px.push_back(img.channel(c)[i]);
  return r;
}

inline double maxAbs(const PlanarImage& img)
{
  double m = 0;
  for (float v : img.data)
    m = std::max(m, static_cast<double>(std::abs(v)));
  return m;
}

// The reference a method is held to: direct (gather) on `grid`.
inline PlanarImage directBlur(const std::shared_ptr<PixelPSFGrid>& grid, const DisplayGeometry& d, const PlanarImage& color,
  const PlanarImage& depth)
{
  BlurOptions exact;
  exact.method = BlurMethod::Direct;
  return DepthDependentConvolution(grid, d, exact).apply(color, depth);
}

// Calls f(method, mode, options) for every method in every mode; adaptive
// with `tolerance`.
template <typename F>
inline void forEveryMethodAndMode(double tolerance, F f)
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

// A lens whose blur varies strongly across a small field: nearly a point on
// the left, 5 samples wide on the right, so the own supports of the nodes
// (and the tiles' supports) differ by an order of magnitude.
inline LensModel sharpToBlurryLens()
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

// A smooth lens (the way real PSFs vary: widths and astigmatism changing
// over the field and with depth, three slightly different channels) whose
// nodes are far from identical but close to a few-term family.
inline LensModel smoothRandomLens(std::mt19937& rng, size_t nh, size_t nv, size_t nd)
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
inline double maxDifference(const PlanarImage& a, const PlanarImage& b)
{
  double e = 0;
  for (size_t i = 0; i < a.data.size(); ++i)
    e = std::max(e, static_cast<double>(std::abs(a.data[i] - b.data[i])));
  return e;
}

// Adaptive on transforms only (no tiles in space, none flat: the share of
// fft's transforms is the bases'), on tiles smaller than the angular cells.
inline BlurOptions basesOnly(double T)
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
inline BlurStats withinBound(const std::shared_ptr<PixelPSFGrid>& grid, const DisplayGeometry& d, const BlurOptions& o,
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
inline PlanarImage surfaceDepth(const PixelPSFGrid& grid, int W, int H)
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

// A 3 x 3 x 3 grid of elliptical Gaussians (41 px) that widen with h, v and
// depth, a little random, with `channels` PSF channels (the same shape in
// each).
inline LensModel gaussianGridLens(std::mt19937& rng, int channels)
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
} // namespace lenssim::test
