#include "LensError.h"
#include "Refraction.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

TEST(Refraction, PowerMatrixOfACylinderActsAcrossItsAxis)
{
  // +2.00 DC x 90: power in the horizontal meridian only.
  glm::dmat2 p = powerMatrix({ 0, 2, 90 });
  EXPECT_NEAR(p[0][0], 2.0, 1e-12);
  EXPECT_NEAR(p[1][1], 0.0, 1e-12);
  EXPECT_NEAR(p[1][0], 0.0, 1e-12);
  glm::dmat2 q = powerMatrix({ -1, 1, 180 });
  EXPECT_NEAR(q[0][0], -1.0, 1e-12);
  EXPECT_NEAR(q[1][1], 0.0, 1e-12);
}

TEST(Refraction, PlusCylinderRoundTrip)
{
  for (double s : { -3.0, 0.0, 1.5 })
    for (double c : { 0.5, 2.0 })
      for (double a : { 10.0, 45.0, 90.0, 135.0, 170.0 })
      {
        const SphereCylinder back = plusCylinder(powerMatrix({ s, c, a }));
        EXPECT_NEAR(back.sphere, s, 1e-9);
        EXPECT_NEAR(back.cylinder, c, 1e-9);
        EXPECT_NEAR(back.axisDeg, a, 1e-7);
      }
  // Minus-cylinder form transposes to plus cylinder.
  const SphereCylinder t = plusCylinder(powerMatrix({ 1, -2, 30 }));
  EXPECT_NEAR(t.sphere, -1, 1e-9);
  EXPECT_NEAR(t.cylinder, 2, 1e-9);
  EXPECT_NEAR(t.axisDeg, 120, 1e-7);
}

TEST(Refraction, TaboAxesMirror)
{
  EXPECT_EQ(taboToWearerAxis(90), 90);
  EXPECT_EQ(taboToWearerAxis(180), 180);
  EXPECT_EQ(taboToWearerAxis(30), 150);
  EXPECT_EQ(taboToWearerAxis(135), 45);
}

TEST(Refraction, ChromaticEyeAndPresbyopia)
{
  // Brief: blue (465 nm) about 0.64 D more myopic, red (610 nm) about 0.29 D less.
  EXPECT_NEAR(chromaticFocusShift(465), 0.64, 0.01);
  EXPECT_NEAR(chromaticFocusShift(610), -0.29, 0.01);
  EXPECT_DOUBLE_EQ(chromaticFocusShift(550), 0.0);
  EXPECT_NEAR(accommodationAmplitude(60), 0.5, 1e-12);
  EXPECT_EQ(accommodationAmplitude(80), 0.0);
  EXPECT_NEAR(accommodationAmplitude(20), 12.5, 1e-12);
}

TEST(Refraction, ParseErrors)
{
  EXPECT_NO_THROW(parseSphereCylinder("-2.5,-0.75,180", "--eye-rx"));
  EXPECT_THROW(parseSphereCylinder("-2.5,-0.75", "--eye-rx"), LensError);
  EXPECT_THROW(parseSphereCylinder("a,b,c", "--eye-rx"), LensError);
  EXPECT_THROW(parseSphereCylinder("1,1,200", "--eye-rx"), LensError);
}
