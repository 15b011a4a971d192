// The engine's weights (ConvolutionWeights.h): clamped trilinear weights on
// each axis, their expansion into the 8 (at most) nodes of a pixel, and what
// a frame reports about clamping, planes and depth bands.
#include "ConvolutionWeights.h"
#include "SimdKernels.h"

#include "TestLenses.h"
#include "TestSimdPaths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <random>
#include <thread>
#include <tuple>

using namespace lenssim;

TEST(ConvolutionWeights, AxisWeightsInterpolateAndClamp)
{
  const std::vector<double> nodes{ -10, 0, 20 };
  bool clamped = true;
  AxisWeight a = axisWeight(nodes, 5, &clamped);
  EXPECT_EQ(a.i0, 1);
  EXPECT_FLOAT_EQ(a.t, 0.25f);
  EXPECT_FALSE(clamped);
  a = axisWeight(nodes, -30, &clamped);
  EXPECT_EQ(a.i0, 0);
  EXPECT_EQ(a.t, 0.0f);
  EXPECT_TRUE(clamped);
  a = axisWeight(nodes, 25, &clamped); // beyond the last: all on it
  EXPECT_EQ(a.i0, 2);
  EXPECT_EQ(a.t, 0.0f);
  EXPECT_TRUE(clamped);
  a = axisWeight(nodes, NAN, &clamped); // NaN: on the first node, not counted as clamped
  EXPECT_EQ(a.i0, 0);
  EXPECT_EQ(a.t, 0.0f);
  EXPECT_FALSE(clamped);
  a = axisWeight({ 3.0 }, 3.0, &clamped); // one node: weight one, clamped only off it
  EXPECT_EQ(a.i0, 0);
  EXPECT_FALSE(clamped);
  axisWeight({ 3.0 }, 4.0, &clamped);
  EXPECT_TRUE(clamped);
  // Eight bytes a pixel: every pass over the frame's depth weights reads them.
  static_assert(sizeof(AxisWeight) == 8, "AxisWeight is read per pixel by every method");
  EXPECT_DOUBLE_EQ(depthCoordinate(DepthAxis::VergenceD, 0.5f), 2.0);
  EXPECT_DOUBLE_EQ(depthCoordinate(DepthAxis::VergenceD, INFINITY), 0.0);
}

TEST(ConvolutionWeights, EachPixelsWeightsSumToOneOverItsNodes)
{
  // The PSFs' contents do not matter here, only the grid's axes.
  LensModel lens = test::gaussianLens(3, 2, 2, 5);
  PixelPSFGrid g;
  g.hAnglesDeg = lens.hAnglesDeg;
  g.vAnglesDeg = lens.vAnglesDeg;
  g.depths = lens.depths; // 0.5 and 1.5 m
  g.psfs.resize(lens.nodeCount());
  const DisplayGeometry display{ 40, 30, 60 };
  PlanarImage depth(40, 30, 1);
  for (int r = 0; r < 30; ++r)
    for (int c = 0; c < 40; ++c)
      depth.at(0, r, c) = c < 10 ? 0.3f : (c < 30 ? 1.0f : INFINITY);
  const FrameWeights fw = frameWeights(g, display, depth, 0, 0, true);
  NodeWeights nw;
  for (int r = 0; r < 30; r += 3)
    for (int c = 0; c < 40; c += 3)
    {
      fw.expand(c, r, nw);
      ASSERT_GE(nw.count, 1);
      ASSERT_LE(nw.count, 8);
      double sum = 0;
      for (int k = 0; k < nw.count; ++k)
      {
        EXPECT_GT(nw.weight[k], 0.0f);
        EXPECT_LT(static_cast<size_t>(nw.node[k]), g.nodeCount());
        sum += nw.weight[k];
      }
      EXPECT_NEAR(sum, 1.0, 1e-6) << r << "," << c;
    }
  // 60 degrees across a grid of +-20 degrees: the outer columns clamp; a
  // third of the pixels is nearer than the first plane or at infinity.
  EXPECT_GT(fw.angleClamped, 0u);
  EXPECT_EQ(fw.depthClamped, static_cast<size_t>(30 * (10 + 10)));
  EXPECT_EQ(fw.planeUsed, (std::vector<char>{ 1, 1 }));
  // Bands: 0 nearer than the first plane, 1 between, 2 beyond the last.
  EXPECT_EQ(fw.band[0], 0);
  EXPECT_EQ(fw.band[20], 1);
  EXPECT_EQ(fw.band[35], 2);
  // A region's weights are the whole frame's at the same display pixels.
  const PlanarImage sub = [&] {
    PlanarImage s(10, 5, 1);
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 10; ++c)
        s.at(0, r, c) = depth.at(0, 12 + r, 25 + c);
    return s;
  }();
  const FrameWeights part = frameWeights(g, display, sub, 25, 12, false);
  NodeWeights a, b;
  part.expand(3, 2, a);
  fw.expand(28, 14, b);
  ASSERT_EQ(a.count, b.count);
  for (int k = 0; k < a.count; ++k)
  {
    EXPECT_EQ(a.node[k], b.node[k]);
    EXPECT_FLOAT_EQ(a.weight[k], b.weight[k]);
  }
  EXPECT_TRUE(part.band.empty()); // bands only when asked (layered)
}

// Weights filled into the last frame's arrays (the engine keeps them) equal
// a fresh frame's: after a frame of another size, with and without bands,
// the counts and planes of the earlier frame gone.
TEST(ConvolutionWeights, WeightsIntoReusedArraysEqualFreshOnes)
{
  LensModel lens = test::gaussianLens(3, 2, 2, 5);
  const GridAxes axes{ lens.hAnglesDeg, lens.vAnglesDeg, lens.depths, lens.depthAxis };
  auto depthMap = [](int W, int H, float near, float far) {
    PlanarImage d(W, H, 1);
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c)
        d.at(0, r, c) = (r + c) % 3 ? near : far;
    return d;
  };
  auto same = [](const FrameWeights& a, const FrameWeights& b) {
    EXPECT_EQ(a.W, b.W);
    EXPECT_EQ(a.H, b.H);
    ASSERT_EQ(a.depth.size(), b.depth.size());
    for (size_t i = 0; i < a.depth.size(); ++i)
    {
      ASSERT_EQ(a.depth[i].i0, b.depth[i].i0) << i;
      ASSERT_EQ(a.depth[i].t, b.depth[i].t) << i;
    }
    EXPECT_EQ(a.band, b.band);
    EXPECT_EQ(a.planeUsed, b.planeUsed);
    EXPECT_EQ(a.angleClamped, b.angleClamped);
    EXPECT_EQ(a.depthClamped, b.depthClamped);
    EXPECT_EQ(a.badDepths, b.badDepths);
    EXPECT_EQ(a.col.size(), b.col.size());
    EXPECT_EQ(a.row.size(), b.row.size());
  };
  FrameWeights reused;
  // Clamped everywhere first (nearer than the first plane, 60 degrees wide), then
  // inside the grid; a larger frame with bands, then a smaller one without;
  // one with bad depths (0: counted, and the count not kept for the next).
  const std::vector<std::tuple<int, int, float, float, bool, double>> frames = {
    { 40, 30, 0.2f, 0.3f, true, 60 }, { 40, 30, 0.0f, 1.2f, true, 20 }, { 40, 30, 0.7f, 1.2f, true, 20 },
    { 25, 17, 0.9f, 1.4f, false, 20 }, { 40, 30, 0.6f, INFINITY, true, 60 } };
  for (const auto& [W, H, near, far, bands, fov] : frames)
  {
    const DisplayGeometry display{ W, H, fov };
    const PlanarImage depth = depthMap(W, H, near, far);
    frameWeightsInto(reused, axes, display, depth, 0, 0, bands);
    same(reused, frameWeights(axes, display, depth, 0, 0, bands));
    EXPECT_EQ(reused.badDepths, near == 0.0f ? static_cast<size_t>(std::count(depth.data.begin(), depth.data.end(), 0.0f)) : 0u);
  }
}

// The frame's per-pixel depth weights are written out for speed (a count of
// nodes instead of a binary search): they must be axisWeight's of
// depthCoordinate's, bit for bit, on both depth axes, for 1, 2, 7 and 70
// planes (past 64, the planes used are found without bits), on depths at
// the nodes, a float step either side of them, between, beyond, at 0 and
// infinity, and NaN (and the bad depths among those counted: NaN, 0 and
// negative ones).
// On every SIMD path (depthWeightsRow: the rows in vectors, the last
// pixels one at a time).
TEST(ConvolutionWeights, FrameDepthWeightsAreAxisWeightsBitwise)
{
  const std::vector<double> h{ -20, 0, 20 }, v{ -10, 10 };
  const test::RestorePath restore;
  for (SimdPath path : test::supportedPaths())
  {
    setSimdPath(path);
    SCOPED_TRACE(simdPathName(path));
    std::mt19937 rng(7);
    for (const DepthAxis axis : { DepthAxis::DistanceM, DepthAxis::VergenceD })
      for (const int n : { 1, 2, 7, 70 })
      {
        std::vector<double> depths;
        for (int k = 0; k < n; ++k)
          depths.push_back(axis == DepthAxis::DistanceM ? 0.4 + 0.37 * k : 0.25 * k);
        // Distances for the chosen depths: each node's distance and its float
        // neighbours, random distances inside and outside the range.
        std::vector<float> samples{ 0.0f, INFINITY, NAN, 1e-6f, 1e6f, -0.0f, -2.0f, -INFINITY, -NAN };
        for (double z : depths)
        {
          const float d = axis == DepthAxis::DistanceM ? static_cast<float>(z)
                                                       : (z == 0 ? INFINITY : static_cast<float>(1.0 / z));
          samples.push_back(d);
          samples.push_back(std::nextafter(d, 0.0f));
          samples.push_back(std::nextafter(d, INFINITY));
        }
        std::uniform_real_distribution<float> u(0.05f, 40.0f);
        const int W = 37, H = 19;
        PlanarImage depth(W, H, 1);
        for (int i = 0; i < W * H; ++i)
          depth.data[i] = i < static_cast<int>(samples.size()) ? samples[i] : u(rng);
        std::shuffle(depth.data.begin(), depth.data.end(), rng);
        const GridAxes axes{ h, v, depths, axis };
        const FrameWeights fw = frameWeights(axes, DisplayGeometry{ W, H, 30 }, depth, 0, 0, true);
        std::vector<char> used(n, 0);
        size_t clamped = 0, bad = 0;
        for (int i = 0; i < W * H; ++i)
        {
          bad += std::isnan(depth.data[i]) || depth.data[i] <= 0.0f; // not a depth: the engine names it
          const double z = depthCoordinate(axis, depth.data[i]);
          bool aClamped = false;
          const AxisWeight a = axisWeight(depths, z, &aClamped);
          const AxisWeight& b = fw.depth[i];
          ASSERT_EQ(a.i0, b.i0) << "n " << n << ", depth " << depth.data[i];
          ASSERT_EQ(std::memcmp(&a.t, &b.t, sizeof a.t), 0) << "n " << n << ", depth " << depth.data[i];
          ASSERT_EQ(fw.band[i], std::upper_bound(depths.begin(), depths.end(), z) - depths.begin());
          used[a.i0] = 1;
          if (a.t > 0)
            used[a.i0 + 1] = 1;
          clamped += aClamped;
        }
        EXPECT_EQ(fw.planeUsed, used) << "n " << n;
        EXPECT_EQ(fw.depthClamped, clamped) << "n " << n;
        EXPECT_EQ(fw.badDepths, bad) << "n " << n;
      }
  }
}

// Work alongside the weights' pass (adaptive's colour ranges) sees every row
// once, in blocks of kWeightBlockRows that start on a block's first row,
// run in parallel or not.
TEST(ConvolutionWeights, WorkAlongsideTheWeightsSeesEveryRowOnce)
{
  LensModel lens = test::gaussianLens(3, 2, 2, 5);
  const GridAxes axes{ lens.hAnglesDeg, lens.vAnglesDeg, lens.depths, lens.depthAxis };
  for (const int H : { 1, 15, 16, 17, 47, 64 })
    for (const bool parallel : { false, true })
    {
      const int W = 9;
      PlanarImage depth(W, H, 1);
      std::fill(depth.data.begin(), depth.data.end(), 1.0f);
      std::vector<int> seen(H, 0);
      std::mutex m;
      const RowBlocksFor inParallel = [](size_t n, const std::function<void(size_t)>& body) {
        std::vector<std::thread> threads;
        for (size_t i = 0; i < n; ++i)
          threads.emplace_back([&body, i] { body(i); });
        for (auto& t : threads)
          t.join();
      };
      FrameWeights fw;
      frameWeightsInto(fw, axes, DisplayGeometry{ W, H, 20 }, depth, 0, 0, false,
        parallel ? inParallel : RowBlocksFor(), [&](int r0, int r1) {
          std::lock_guard<std::mutex> lock(m);
          EXPECT_EQ(r0 % kWeightBlockRows, 0) << r0;
          EXPECT_EQ(r1, std::min(H, r0 + kWeightBlockRows)) << r0;
          for (int r = r0; r < r1; ++r)
            ++seen[r];
        });
      EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), H) << "H " << H << (parallel ? ", in parallel" : "");
    }
}
