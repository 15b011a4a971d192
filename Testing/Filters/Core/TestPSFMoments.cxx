#include "PSFMoments.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

using namespace lenssim;

TEST(PSFMoments, DeltaAndPairAgainstHandValues)
{
  PlanarImage p(5, 3, 1);
  p.at(0, 1, 2) = 1.0f; // the geometric centre
  PSFMoments m = psfMoments(p, 0);
  EXPECT_DOUBLE_EQ(m.centroidX, 0.0);
  EXPECT_DOUBLE_EQ(m.centroidY, 0.0);
  EXPECT_DOUBLE_EQ(m.rmsRadius, 0.0);
  // Two equal samples 2 apart horizontally: centroid between, radius 1.
  PlanarImage q(5, 3, 1);
  q.at(0, 0, 3) = 0.5f;
  q.at(0, 0, 1) = 0.5f;
  m = psfMoments(q, 0);
  EXPECT_DOUBLE_EQ(m.centroidX, 0.0);
  EXPECT_DOUBLE_EQ(m.centroidY, -1.0); // row 0 is one above the centre row
  EXPECT_DOUBLE_EQ(m.rmsRadius, 1.0);
}

TEST(PSFMoments, GaussianRadius)
{
  PSFImage g = test::gaussianPSF(61, 61, 3.0, 2.0, 1.5, -2.0);
  PSFMoments m = psfMoments(g, 0);
  EXPECT_NEAR(m.centroidX, 1.5, 1e-6);
  EXPECT_NEAR(m.centroidY, -2.0, 1e-6);
  EXPECT_NEAR(m.rmsRadius, std::sqrt(9.0 + 4.0), 1e-4);
}

TEST(PSFMoments, ShareOfNodesSharperThanAnAngle)
{
  // Four nodes: deltas (RMS 0) and Gaussians of sigma 2 samples (RMS 2 sqrt 2).
  LensModel lens;
  lens.hAnglesDeg = { -1, 1 };
  lens.vAnglesDeg = { -1, 1 };
  lens.depths = { 1 };
  lens.psfPitchArcmin = 1.0;
  for (int n = 0; n < 4; ++n)
  {
    PSFImage p(41, 41, 1);
    for (int r = 0; r < 41; ++r)
      for (int c = 0; c < 41; ++c)
        p.at(0, r, c) = n < 3 ? std::exp(-((r - 20) * (r - 20) + (c - 20) * (c - 20)) / 8.0) : (r == 20 && c == 20);
    lens.psfs.push_back(p);
  }
  const double arcmin = M_PI / 180 / 60;
  const double rms = psfMoments(lens.psfs[0], 0).rmsRadius;
  EXPECT_NEAR(rms, 2 * std::sqrt(2.0), 0.01);
  // Under half a pixel of 1 arcmin: only the delta; of 8 arcmin: all four.
  EXPECT_DOUBLE_EQ(shareOfNodesSharperThan(lens, 0.5 * arcmin), 0.25);
  EXPECT_DOUBLE_EQ(shareOfNodesSharperThan(lens, (rms + 0.01) * arcmin), 1.0);
  EXPECT_DOUBLE_EQ(shareOfNodesSharperThan(lens, (rms - 0.01) * arcmin), 0.25);
  EXPECT_DOUBLE_EQ(shareOfNodesSharperThan(lens, 0.0), 0.0);
}
