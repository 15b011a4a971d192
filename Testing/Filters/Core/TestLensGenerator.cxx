#include "LensError.h"
#include "LensGenerator.h"
#include "PSFMoments.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

namespace
{
constexpr double kArcmin = M_PI / (180.0 * 60.0);
bool clear(const glm::dmat2& E)
{
  const SphereCylinder rx = plusCylinder(E);
  return std::abs(rx.sphere + rx.cylinder / 2) <= 0.25 && rx.cylinder <= 0.5;
}
} // namespace

TEST(LensGenerator, ProgressiveFarZoneClearAtInfinityNearZoneAt40cm)
{
  LensGeneratorOptions o; // default wearer: 60 years, corrected
  auto design = makeDesign(o);
  // Far: straight ahead and above, object at infinity.
  for (double v : { 0.0, 10.0, 20.0 })
    EXPECT_TRUE(clear(nodeOptics(o, *design, 0, v, 0.0).focusError)) << v;
  // Near: through the near point, object 40 cm from the centre of rotation.
  ProgressiveDesign pd({});
  const glm::dvec2 near = pd.nearReferencePoint();
  const double lever = 25.5;
  const double h = std::atan(near.x / lever) * 180 / M_PI, v = std::atan((near.y - 4.0) / lever) * 180 / M_PI;
  const NodeOptics n = nodeOptics(o, *design, h, v, 1 / 0.4);
  EXPECT_TRUE(clear(n.focusError)) << plusCylinder(n.focusError).sphere;
  EXPECT_NEAR(n.accommodationD, 0.5, 1e-9); // the whole amplitude is used
  // And the far zone is not clear at 40 cm: the point of a progressive lens.
  EXPECT_FALSE(clear(nodeOptics(o, *design, 0, 10, 1 / 0.4).focusError));
}

TEST(LensGenerator, PaperPresetReproducesThePaper)
{
  LensGeneratorOptions o;
  o.preset = LensPreset::Paper;
  LensModel m = generateLens(o);
  EXPECT_EQ(m.hAnglesDeg, (std::vector<double>{ -20, 0, 20 }));
  EXPECT_EQ(m.vAnglesDeg, (std::vector<double>{ -20, 0, 20 }));
  EXPECT_EQ(m.depthAxis, DepthAxis::DistanceM);
  EXPECT_EQ(m.depths, (std::vector<double>{ 1.0, 5.0 }));
  for (size_t node = 0; node < m.nodeCount(); ++node)
  {
    size_t h, v, d;
    m.nodeCoords(node, h, v, d);
    const PSFImage& p = m.psfs[node];
    if (d == 0)
    {
      // Perfect vision: an odd-sized delta.
      EXPECT_EQ(p.width % 2, 1);
      EXPECT_EQ(p.data[p.planeSize() / 2], 1.0f);
      continue;
    }
    EXPECT_EQ(p.width, 80);
    EXPECT_EQ(p.height, 80);
    // A 5 D error over a 4 mm pupil: a disk 20 mrad across, whose RMS
    // radius is (D |E| / 2) / sqrt(2); diffraction adds a little.
    const double rms = psfMoments(p, 0).rmsRadius * *m.psfPitchArcmin * kArcmin;
    const double expected = 4e-3 * 5 / 2 / std::sqrt(2.0);
    EXPECT_NEAR(rms, expected, 0.03 * expected);
  }
}

TEST(LensGenerator, SingleVisionCylinderStreaksHorizontally)
{
  LensGeneratorOptions o;
  o.preset = LensPreset::SingleVision;
  o.singleVision = { 0, 2, 90 };
  o.hAnglesDeg = { 0 };
  o.vAnglesDeg = { 0 };
  o.depths = { 0 };
  LensModel m = generateLens(o);
  const PSFMoments pm = psfMoments(m.psfs[0], 0);
  EXPECT_GT(pm.varianceX, 20 * pm.varianceY);
}

TEST(LensGenerator, UnderCorrectedWearerIsBlurredAtDistance)
{
  LensGeneratorOptions o;
  o.preset = LensPreset::Eye;
  o.eyeRx = { -2, 0, 180 };
  o.lensRx = SphereCylinder{ -1, 0, 180 }; // 1 D too little minus
  auto design = makeDesign(o);
  const NodeOptics n = nodeOptics(o, *design, 0, 0, 0.0);
  EXPECT_NEAR(n.focusError[0][0], 1.0, 1e-9); // myopic blur of 1 D
  o.lensRx.reset();
  EXPECT_NEAR(nodeOptics(o, *design, 0, 0, 0.0).focusError[0][0], 0.0, 1e-12);
}

TEST(LensGenerator, FixedFocusKeepsTheFixationAccommodation)
{
  LensGeneratorOptions o;
  o.preset = LensPreset::Eye;
  o.accommodationD = 5;
  o.fixationM = 0.5;
  auto design = makeDesign(o);
  const double s = 0.0255;
  const double A = (1 / 0.5) / (1 - s / 0.5);
  EXPECT_NEAR(nodeOptics(o, *design, 0, 0, 0.0).accommodationD, A, 1e-9);
  EXPECT_NEAR(nodeOptics(o, *design, 0, 0, 0.0).focusError[0][0], A, 1e-9); // far objects blurred
  o.fixationM.reset();
  EXPECT_NEAR(nodeOptics(o, *design, 0, 0, 0.0).accommodationD, 0.0, 1e-12);
}

TEST(LensGenerator, RGBChannelsCarryChromaticAberration)
{
  LensGeneratorOptions o;
  o.preset = LensPreset::Eye;
  o.wavelengthsNm = { 610, 550, 465 };
  o.depths = { 0 };
  o.accommodationD = 0;
  LensModel m = generateLens(o);
  ASSERT_EQ(m.channels(), 3);
  const double r = psfMoments(m.psfs[0], 0).rmsRadius, g = psfMoments(m.psfs[0], 1).rmsRadius,
               b = psfMoments(m.psfs[0], 2).rmsRadius;
  EXPECT_GT(b, 1.5 * r); // blue 0.64 D out of focus, red 0.29 D
  EXPECT_GT(r, g);
}

TEST(LensGenerator, SamplingIsCheckedNotAssumed)
{
  LensGeneratorOptions o;
  o.preset = LensPreset::Paper;
  o.psfSize = 40; // 60 arcmin cannot hold a 69 arcmin disk
  try
  {
    generateLens(o);
    FAIL();
  }
  catch (const LensError& e)
  {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("does not fit"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--psf-size"), std::string::npos) << msg;
    EXPECT_NE(msg.find("--pitch-arcmin"), std::string::npos) << msg;
  }
  o.psfSize = 0;
  o.pitchArcmin = 0.5; // the paper's 80 samples at 0.5' hold only 40'
  EXPECT_THROW(generateLens(o), LensError);
}

TEST(LensGenerator, AxisListsAndZernike)
{
  EXPECT_EQ(parseAxisList("-20,0,20", "--h-angles"), (std::vector<double>{ -20, 0, 20 }));
  EXPECT_EQ(parseAxisList("0:3:0.5", "--depths").size(), 7u);
  EXPECT_EQ(parseAxisList("5", "--depths"), (std::vector<double>{ 5 }));
  EXPECT_THROW(parseAxisList("0:3", "--depths"), LensError);
  EXPECT_THROW(parseAxisList("0,x", "--depths"), LensError);
  EXPECT_THROW(parseAxisList("3:0:1", "--depths"), LensError);
  const ZernikeCoefficients z = parseZernikeList("7=0.2,12=-0.1");
  EXPECT_DOUBLE_EQ(z.at(7), 0.2);
  EXPECT_DOUBLE_EQ(z.at(12), -0.1);
  EXPECT_THROW(parseZernikeList("7:0.2"), LensError);
}

TEST(LensGenerator, SameOutputWhateverTheThreads)
{
  LensGeneratorOptions o;
  o.hAnglesDeg = { -30, 0, 30 };
  o.vAnglesDeg = { -30, 0 };
  o.depths = { 0, 2 };
  o.threads = 1;
  LensModel a = generateLens(o);
  o.threads = 2;
  LensModel b = generateLens(o);
  for (size_t n = 0; n < a.nodeCount(); ++n)
    EXPECT_EQ(a.psfs[n].data, b.psfs[n].data);
}

TEST(LensGenerator, DeviationMapHoldsPrescriptionPrismAndThinningPrism)
{
  // A progressive with 1.5 prism diopters base out (0 deg) prescribed and
  // 2/3 of the add as thinning prism (base down): through the prism
  // reference point (no design prism there, no prescription power) the line
  // of sight is deviated by exactly their vector sum.
  LensGeneratorOptions o;
  o.hAnglesDeg = { 0 };
  o.vAnglesDeg = { 0 };
  o.depths = { 0 };
  o.prismD = 1.5;
  o.prismBaseDeg = 0;
  o.thinningPrismD = autoThinningPrism(o.addD);
  const LensModel m = generateLens(o);
  ASSERT_TRUE(m.deviation);
  EXPECT_EQ(m.deviation->leverMm, 25.5);
  EXPECT_EQ(m.deviation->fittingCrossYMm, 4.0);
  const auto design = makeDesign(o);
  const LensDeviation lens(deviationOptions(o, *design, 550));
  const glm::dvec2 tPRP(0, -4.0 / 25.5);
  const double k = dispersionScale(o.index, o.abbe, 550);
  const glm::dvec2 d = lens.exitTangents(tPRP) - tPRP;
  EXPECT_NEAR(d.x, k * 0.015, 1e-9);
  EXPECT_NEAR(d.y, -k * 0.01 * 2.0 * 2.0 / 3.0, 1e-9);
  // The eye preset and the paper lens have no spectacle lens: no map (version 1).
  o.preset = LensPreset::Eye;
  EXPECT_FALSE(generateLens(o).deviation);
}
