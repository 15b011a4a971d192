#include "DepthBuffer.h"
#include "LensError.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

TEST(DepthBuffer, InvertsThePerspectiveDepthMapping)
{
  // The OpenGL mapping of view z to window depth, written independently:
  // d = (f / (f - n)) (1 - n / z).
  const ClippingRange clip{ 0.3, 7.0 };
  for (double z : { 0.3, 0.4, 0.7, 1.0, 5.0, 6.9 }) // z = far is d = 1: the background
  {
    const double d = (clip.farM / (clip.farM - clip.nearM)) * (1 - clip.nearM / z);
    EXPECT_NEAR(zBufferToViewZ(d, clip, false), z, 1e-9 * z);
  }
  EXPECT_TRUE(std::isinf(zBufferToViewZ(1.0, clip, false)));
  EXPECT_NEAR(zBufferToViewZ(0.5, clip, true), 0.3 + 0.5 * 6.7, 1e-12);
}

TEST(DepthBuffer, DistanceAlongTheRay)
{
  PlanarImage zb(4, 2, 1);
  const ClippingRange clip{ 1.0, 3.0 };
  const double d = (3.0 / 2.0) * (1 - 1.0 / 2.0); // z = 2
  std::fill(zb.data.begin(), zb.data.end(), static_cast<float>(d));
  zb.at(0, 1, 3) = 1.0f;
  DisplayGeometry disp{ 4, 2, 90 };
  PlanarImage dist = zBufferToDistance(zb, disp, clip, false);
  EXPECT_NEAR(dist.at(0, 0, 0), 2.0 * std::sqrt(1 + 0.75 * 0.75 + 0.25 * 0.25), 1e-5);
  EXPECT_TRUE(std::isinf(dist.at(0, 1, 3)));
  EXPECT_THROW(zBufferToDistance(zb, disp, { 0.0, 1.0 }, false), LensError);
  EXPECT_THROW(zBufferToDistance(zb, disp, { 2.0, 1.0 }, false), LensError);
}

TEST(DepthBuffer, BandsInDistanceOrderForEitherAxis)
{
  const std::vector<double> metres{ 1.0, 5.0 };
  EXPECT_EQ(depthBand(0.5, metres, false), 0);
  EXPECT_EQ(depthBand(2.0, metres, false), 1);
  EXPECT_EQ(depthBand(6.0, metres, false), 2);
  const std::vector<double> diopters{ 0.0, 1.0, 2.0 }; // inf, 1 m, 0.5 m
  EXPECT_EQ(depthBand(0.4, diopters, true), 0);
  EXPECT_EQ(depthBand(0.7, diopters, true), 1);
  EXPECT_EQ(depthBand(3.0, diopters, true), 2);
  EXPECT_EQ(depthBand(INFINITY, diopters, true), 2); // at infinity: on the farthest plane
  double blue[3], red[3], mid[3];
  depthBandColor(0, 4, blue);
  depthBandColor(3, 4, red);
  depthBandColor(1, 4, mid);
  EXPECT_GT(blue[2], blue[0]);
  EXPECT_GT(red[0], red[2]);
  EXPECT_GT(mid[1], 0.5);
}
