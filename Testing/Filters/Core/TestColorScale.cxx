// The colour scale of every map: lightness (CIE L*, computed here from the
// sRGB it returns, not from the OKLab it is built in) rises steadily from
// dark to light, and the ends are viridis's.
#include "ColorScale.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

TEST(ColorScale, LightnessIncreasesMonotonically)
{
  double previous = -1;
  double smallest = 1e9, largest = 0;
  for (int i = 0; i <= 1000; ++i)
  {
    double rgb[3];
    perceptualColor(i / 1000.0, rgb);
    for (double c : rgb)
    {
      EXPECT_GE(c, 0.0);
      EXPECT_LE(c, 1.0);
    }
    const double L = cieLightness(rgb);
    EXPECT_GT(L, previous) << "at t = " << i / 1000.0;
    if (i > 0)
    {
      smallest = std::min(smallest, L - previous);
      largest = std::max(largest, L - previous);
    }
    previous = L;
  }
  // Close to uniform in lightness: no step more than three times another.
  EXPECT_LT(largest, 3 * smallest);
}

TEST(ColorScale, EndsAreViridisAndOutOfRangeClamps)
{
  double lo[3], hi[3], below[3], nan[3];
  perceptualColor(0, lo);
  perceptualColor(1, hi);
  perceptualColor(-3, below);
  perceptualColor(NAN, nan);
  EXPECT_NEAR(lo[0], 0x44 / 255.0, 1e-6);
  EXPECT_NEAR(lo[2], 0x54 / 255.0, 1e-6);
  EXPECT_NEAR(hi[0], 0xfd / 255.0, 1e-6);
  EXPECT_NEAR(hi[1], 0xe7 / 255.0, 1e-6);
  for (int k = 0; k < 3; ++k)
  {
    EXPECT_DOUBLE_EQ(below[k], lo[k]);
    EXPECT_DOUBLE_EQ(nan[k], lo[k]);
  }
  // CIE L* of white and black.
  const double white[3] = { 1, 1, 1 }, black[3] = { 0, 0, 0 };
  EXPECT_NEAR(cieLightness(white), 100.0, 1e-9);
  EXPECT_NEAR(cieLightness(black), 0.0, 1e-9);
}
