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

TEST(DepthBuffer, BandSharesSumToOneAndCountTheDepthMap)
{
  // Diopter planes 0 (infinity), 1, 2, 3 D: distances inf, 1, 0.5, 0.333 m.
  const std::vector<double> diopters{ 0.0, 1.0, 2.0, 3.0 };
  PlanarImage depth(40, 25, 1);
  for (size_t i = 0; i < depth.planeSize(); ++i)
  {
    const int k = static_cast<int>(i % 10);
    depth.data[i] = k == 0 ? INFINITY : k == 1 ? NAN : 0.2f + 0.45f * k; // 1.1 to 4.25 m, and nearer
  }
  const std::vector<double> shares = depthBandShares(depth, diopters, true);
  ASSERT_EQ(shares.size(), 5u);
  double sum = 0;
  for (double s : shares)
    sum += s;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  // Brute force, counted here from the distances: nearer than 1/3 m, 1/3 to
  // 1/2, 1/2 to 1, 1 m to infinity (which also holds infinity and NaN).
  double count[5] = { 0, 0, 0, 0, 0 };
  for (float d : depth.data)
  {
    const double m = std::isnan(d) ? INFINITY : d;
    count[m < 1.0 / 3 ? 0 : m < 0.5 ? 1 : m < 1 ? 2 : 3] += 1;
  }
  for (int b = 0; b < 5; ++b)
    EXPECT_NEAR(shares[b], count[b] / depth.planeSize(), 1e-12) << b;
  EXPECT_EQ(shares[4], 0.0); // nothing lies beyond an infinite last plane
  // The overlay finds the same shares with its bands (the view takes them
  // from it), to the bit.
  std::vector<double> fromOverlay;
  depthBandOverlay(depth, PlanarImage(), diopters, true, &fromOverlay);
  EXPECT_EQ(fromOverlay, shares);
}

TEST(DepthBuffer, BandOverlayKeepsTheSceneAndDrawsBorders)
{
  const std::vector<double> metres{ 1.0, 5.0 };
  PlanarImage depth(6, 4, 1), scene(6, 4, 3);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 6; ++c)
    {
      depth.at(0, r, c) = c < 3 ? 0.5f : 2.0f; // band 0 left, band 1 right
      for (int k = 0; k < 3; ++k)
        scene.at(k, r, c) = r < 2 ? 1.0f : 0.2f; // light top, dark bottom
    }
  const PlanarImage o = depthBandOverlay(depth, scene, metres, false);
  double b0[3], b1[3];
  depthBandColor(0, 3, b0);
  depthBandColor(1, 3, b1);
  // Inside a band: its colour times the scene's lightness (0.3 + 0.7 L).
  for (int k = 0; k < 3; ++k)
  {
    EXPECT_NEAR(o.at(k, 0, 0), b0[k] * 1.0, 1e-6);
    EXPECT_NEAR(o.at(k, 3, 0), b0[k] * (0.3 + 0.7 * 0.2), 1e-6);
    EXPECT_NEAR(o.at(k, 0, 5), b1[k], 1e-6);
  }
  // The border between the bands is dark.
  EXPECT_LT(o.at(0, 1, 2) + o.at(1, 1, 2) + o.at(2, 1, 2), 0.3);
}
