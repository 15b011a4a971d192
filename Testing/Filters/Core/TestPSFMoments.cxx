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
