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
