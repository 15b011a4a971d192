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

TEST(DisplayGeometry, ACalibratedDisplayShowsTheWearersAngles)
{
  // 300 mm wide at 500 mm: 2 atan(150 / 500).
  EXPECT_NEAR(calibratedFovHDeg(300, 500), 2 * std::atan(0.3) * 180 / M_PI, 1e-12);
  EXPECT_NEAR(viewingDistanceMm(300, calibratedFovHDeg(300, 500)), 500, 1e-9);
  // The pixel at the centre: its angle from the width in pixels.
  const DisplayGeometry d{ 1920, 1080, calibratedFovHDeg(527, 600) };
  const double pixelMm = 527.0 / 1920;
  EXPECT_NEAR(std::atan(d.pixelTangent()), std::atan(pixelMm / 600), 1e-12);
}
