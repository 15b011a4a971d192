#include "DisplayGeometry.h"
#include "LensError.h"

#include <gtest/gtest.h>

using namespace lenssim;

TEST(DisplayGeometry, PixelTangentsFollowTheConvention)
{
  DisplayGeometry d{ 4, 2, 90.0 };
  // p = 2 tan(45 deg) / 4 = 0.5
  EXPECT_NEAR(d.pixelTangent(), 0.5, 1e-15);
  EXPECT_NEAR(d.xTangent(0), -0.75, 1e-15); // (0 + 0.5 - 2) * 0.5
  EXPECT_NEAR(d.xTangent(3), 0.75, 1e-15);
  EXPECT_NEAR(d.yTangent(0), 0.25, 1e-15); // row 0 is the top: y up
  EXPECT_NEAR(d.yTangent(1), -0.25, 1e-15);
}

TEST(DisplayGeometry, OutOfRangeIsAnError)
{
  EXPECT_THROW(validateDisplay({ 0, 1, 40 }), LensError);
  EXPECT_THROW(validateDisplay({ 100, 1, 0 }), LensError);
  EXPECT_THROW(validateDisplay({ 100, 1, 180 }), LensError);
  EXPECT_THROW(validateDisplay({ 100000, 1, 40 }), LensError);
  EXPECT_NO_THROW(validateDisplay({ 100, 100, 179.9 }));
}
