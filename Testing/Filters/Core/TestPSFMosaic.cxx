#include "PSFMosaic.h"

#include <gtest/gtest.h>

using namespace lenssim;

namespace
{
std::shared_ptr<PixelPSFGrid> grid()
{
  auto g = std::make_shared<PixelPSFGrid>();
  g->hAnglesDeg = { -10, 10 };
  g->vAnglesDeg = { -5, 5 };
  g->depths = { 1, 2 };
  g->width = g->height = 3;
  g->channels = 1;
  for (int n = 0; n < 8; ++n)
  {
    PlanarImage p(3, 3, 1);
    p.data[n % 9] = 1.0f; // each node a delta at its own place
    g->psfs.push_back(p);
  }
  return g;
}
} // namespace

TEST(PSFMosaic, PlaneLaidOutByAngleTopIsUp)
{
  auto g = grid();
  const PlanarImage m = psfPlaneMosaic(*g, 1, 2);
  EXPECT_EQ(m.width, 2 * 5 + 2);
  EXPECT_EQ(m.height, 2 * 5 + 2);
  // Node (h=0, v=1, d=1) = index 6 -> sample 6 (row 2, col 0) lit; its cell
  // is the top-left one (v = 5 deg is up).
  EXPECT_FLOAT_EQ(m.at(0, 2 + 2, 2 + 0), 1.0f);
  // Node (h=1, v=0, d=1) = index 5 -> sample 5 (row 1, col 2); bottom-right cell.
  EXPECT_FLOAT_EQ(m.at(0, 2 + 5 + 1, 2 + 5 + 2), 1.0f);
}

TEST(PSFMosaic, InterpolatedPSFIsTheTrilinearMix)
{
  auto g = grid();
  // The centre of a display spanning +-10 deg horizontally: h = 0, v = 0,
  // depth 1.5 m: every node weighs 1/8.
  DisplayGeometry d{ 100, 50, 2 * 10.0 * 100 / 99.0 };
  const PlanarImage p = interpolatedPSF(*g, d, 49, 24, 1.5f);
  double sum = 0;
  for (float v : p.data)
    sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_GT(p.data[0], 0.1f);
  EXPECT_GT(p.data[7], 0.1f);
}

TEST(PSFMosaic, InterpolationNodesNameTheCellCornersAndWeighToOne)
{
  // A 3 x 3 x 3 grid; a pixel whose direction and distance are known: its
  // angles from the display's own tangents, its depth between two planes.
  auto g = std::make_shared<PixelPSFGrid>();
  g->hAnglesDeg = { -20, 0, 20 };
  g->vAnglesDeg = { -20, 0, 20 };
  g->depths = { 0.5, 1, 4 };
  g->width = g->height = 3;
  g->channels = 1;
  for (int n = 0; n < 27; ++n)
  {
    PlanarImage p(3, 3, 1);
    p.data[n % 9] = 1.0f;
    g->psfs.push_back(p);
  }
  const DisplayGeometry d{ 200, 150, 60 };
  const int col = 150, row = 40; // right of centre and above it
  const double h = std::atan(d.xTangent(col)) * 180 / M_PI, v = std::atan(d.yTangent(row)) * 180 / M_PI;
  ASSERT_GT(h, 0);
  ASSERT_LT(h, 20);
  ASSERT_GT(v, 0);
  ASSERT_LT(v, 20);
  const float dist = 2.5f; // between the planes at 1 m and 4 m
  const auto nodes = interpolationNodes(*g, d, col, row, dist);
  double sum = 0;
  const double th = h / 20, tv = v / 20, td = (2.5 - 1) / (4 - 1);
  for (const InterpolationNode& n : nodes)
  {
    sum += n.weight;
    EXPECT_TRUE(n.h == 1 || n.h == 2);
    EXPECT_TRUE(n.v == 1 || n.v == 2);
    EXPECT_TRUE(n.d == 1 || n.d == 2);
    EXPECT_EQ(n.node, g->nodeIndex(n.h, n.v, n.d));
    const double expected = (n.h == 2 ? th : 1 - th) * (n.v == 2 ? tv : 1 - tv) * (n.d == 2 ? td : 1 - td);
    EXPECT_NEAR(n.weight, expected, 1e-6);
  }
  EXPECT_NEAR(sum, 1.0, 1e-9);
  // What the panel shows is what the gather mixes.
  const PlanarImage p = interpolatedPSF(*g, d, col, row, dist);
  PlanarImage mix(3, 3, 1);
  for (const InterpolationNode& n : nodes)
    for (size_t i = 0; i < 9; ++i)
      mix.data[i] += static_cast<float>(n.weight) * g->psfs[n.node].data[i];
  for (size_t i = 0; i < 9; ++i)
    EXPECT_NEAR(p.data[i], mix.data[i], 1e-6);
  // Beyond the last plane: the far corner names the last node, with weight 0.
  for (const InterpolationNode& n : interpolationNodes(*g, d, col, row, 100.0f))
    if (n.d != 2)
      EXPECT_EQ(n.weight, 0.0);
}
