#include "LensError.h"
#include "LensModel.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace lenssim;

TEST(LensModel, NodeIndexRoundTrips)
{
  LensModel m = test::gaussianLens(3, 4, 2, 5);
  for (size_t node = 0; node < m.nodeCount(); ++node)
  {
    size_t h, v, d;
    m.nodeCoords(node, h, v, d);
    EXPECT_EQ(m.nodeIndex(h, v, d), node);
  }
  EXPECT_EQ(m.nodeIndex(2, 0, 0), 2u); // h runs fastest
  EXPECT_EQ(m.nodeIndex(0, 1, 0), 3u);
  EXPECT_EQ(m.nodeIndex(0, 0, 1), 12u);
}

TEST(LensModel, PitchFromArcminOrExtent)
{
  LensModel m = test::gaussianLens(1, 1, 1, 10);
  EXPECT_NEAR(m.samplePitchRad(0), 1.5 / 60.0 * M_PI / 180.0, 1e-15);
  m.psfPitchArcmin.reset();
  m.psfExtentMm = 2.0;
  m.projectionDistanceMm = 1000.0;
  // 2 mm over 10 samples at 1 m: 0.2 mrad per sample.
  EXPECT_NEAR(m.samplePitchRad(0), 2e-4, 1e-15);
  m.psfs[0].spacingMm = 0.05; // a file's own spacing wins
  EXPECT_NEAR(m.samplePitchRad(0), 5e-5, 1e-15);
}

TEST(LensModel, NormaliseSumsEachChannelToOne)
{
  PSFImage p = test::gaussianPSF(9, 7, 1.5, 2.0, 0.3, -0.2, 3);
  checkAndNormalisePSF(p, "x");
  for (int c = 0; c < 3; ++c)
  {
    double s = 0;
    for (size_t i = 0; i < p.planeSize(); ++i)
      s += p.channel(c)[i];
    EXPECT_NEAR(s, 1.0, 1e-6);
  }
}

TEST(LensModel, TinyNegativesAreZeroedLargeOnesRejected)
{
  PSFImage p(3, 3, 1);
  p.at(0, 1, 1) = 1.0f;
  p.at(0, 0, 0) = -0.9e-6f; // within 1e-6 of the peak: round-off
  checkAndNormalisePSF(p, "lens.json: node h=0 v=0 d=0 (a.exr)");
  EXPECT_EQ(p.at(0, 0, 0), 0.0f);
  EXPECT_EQ(p.at(0, 1, 1), 1.0f);

  PSFImage q(3, 3, 1);
  q.at(0, 1, 1) = 1.0f;
  q.at(0, 2, 0) = -2e-6f;
  try
  {
    checkAndNormalisePSF(q, "lens.json: node h=0 v=0 d=0 (a.exr)");
    FAIL() << "no error";
  }
  catch (const LensError& e)
  {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("node h=0 v=0 d=0 (a.exr)"), std::string::npos) << msg;
    EXPECT_NE(msg.find("field 'file'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("row 2, col 0"), std::string::npos) << msg;
    EXPECT_NE(msg.find("negative"), std::string::npos) << msg;
  }
}

TEST(LensModel, NonFiniteAndZeroSumRejected)
{
  PSFImage p(3, 3, 1);
  p.at(0, 1, 1) = 1.0f;
  p.at(0, 0, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(checkAndNormalisePSF(p, "n"), LensError);
  p.at(0, 0, 1) = std::numeric_limits<float>::infinity();
  EXPECT_THROW(checkAndNormalisePSF(p, "n"), LensError);
  PSFImage z(3, 3, 1);
  try
  {
    checkAndNormalisePSF(z, "n");
    FAIL();
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("sums to zero"), std::string::npos);
  }
  PSFImage two(3, 3, 2);
  EXPECT_THROW(checkAndNormalisePSF(two, "n"), LensError);
}

TEST(LensModel, AlreadyNormalisedIsLeftExactly)
{
  PSFImage p = test::gaussianPSF(7, 7, 1.2, 1.2);
  checkAndNormalisePSF(p, "x");
  const std::vector<float> once = p.data;
  checkAndNormalisePSF(p, "x");
  EXPECT_EQ(once, p.data);
}
