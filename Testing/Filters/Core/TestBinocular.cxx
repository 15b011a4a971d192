// Both eyes (Filters/Core/Binocular.h): where each eye looks, through which
// lens point, with which prism, checked against geometry computed here
// independently; the mirrored lens; the anaglyph's channels.
#include "Binocular.h"
#include "TestOptics.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

namespace
{
const double kEye[3] = { 0, 0, 0 }, kLook[3] = { 0, 0, -1 };
} // namespace

TEST(Binocular, EyesLookAtANearPointAsTheIPDSays)
{
  const HeadFrame head = headFrame(kEye, kLook);
  const glm::dvec3 L = eyeCentre(head, 64, false), R = eyeCentre(head, 64, true);
  EXPECT_NEAR(L.x, -0.032, 1e-12);
  EXPECT_NEAR(R.x, 0.032, 1e-12);
  const glm::dvec3 point(0, 0, -0.4);
  const Gaze gl = gazeAt(nullptr, head, L, point), gr = gazeAt(nullptr, head, R, point);
  // Straight ahead of the cyclopean point: each eye turns in by atan(32/400).
  EXPECT_NEAR(gl.objectTangents.x, 0.032 / 0.4, 1e-12);
  EXPECT_NEAR(gr.objectTangents.x, -0.032 / 0.4, 1e-12);
  EXPECT_NEAR(gl.objectTangents.y, 0, 1e-12);
  EXPECT_NEAR(gl.distanceM, std::hypot(0.032, 0.4), 1e-12);
  // A head turned to look elsewhere keeps the eyes on its own x axis.
  const double look2[3] = { 1, 0, -1 };
  const HeadFrame turned = headFrame(kEye, look2);
  const glm::dvec3 R2 = eyeCentre(turned, 64, true);
  EXPECT_NEAR(R2.x, 0.032 / std::sqrt(2), 1e-12);
  EXPECT_NEAR(R2.z, 0.032 / std::sqrt(2), 1e-12);
}

TEST(Binocular, APlanoPairHasNoVerticalDisparity)
{
  const HeadFrame head = headFrame(kEye, kLook);
  const LensDeviation plano = test::sphericalDeviation(0);
  for (glm::dvec3 p : { glm::dvec3(0.1, -0.2, -0.4), glm::dvec3(-0.3, 0.15, -0.7), glm::dvec3(0, -0.3, -0.35) })
  {
    const Gaze gl = gazeAt(&plano, head, eyeCentre(head, 64, false), p);
    const Gaze gr = gazeAt(&plano, head, eyeCentre(head, 64, true), p);
    EXPECT_NEAR(gl.eyeTangents.y, gr.eyeTangents.y, 1e-12);
    EXPECT_NEAR(gl.prismD.y - gr.prismD.y, 0, 1e-10);
    EXPECT_TRUE(gl.converged && gr.converged);
  }
}

TEST(Binocular, PrenticeImbalanceOfAnAnisometropicPair)
{
  // +1 D right, -1 D left: 10 mm below the optical centres Prentice's rule
  // gives 1 cm x 1 D each way, 2 prism diopters of vertical imbalance.
  const LensDeviation plus = test::sphericalDeviation(1), minus = test::sphericalDeviation(-1);
  const glm::dvec2 t(0, -10.0 / 25.5); // the line of sight through (0, -10 mm)
  const double right = 100 * (plus.exitTangents(t) - t).y, left = 100 * (minus.exitTangents(t) - t).y;
  EXPECT_NEAR(std::abs(right - left), 2.0, 0.04);
  // And through gazeAt, for a reading point low enough to look 10 mm down.
  const HeadFrame head = headFrame(kEye, kLook);
  const glm::dvec3 p(0, -0.4 * 10 / 25.5, -0.4);
  const Gaze gl = gazeAt(&minus, head, eyeCentre(head, 64, false), p);
  const Gaze gr = gazeAt(&plus, head, eyeCentre(head, 64, true), p);
  const double prentice = std::abs(gl.lensPointMm.y) / 10 * 1 + std::abs(gr.lensPointMm.y) / 10 * 1;
  EXPECT_NEAR(std::abs(gl.prismD.y - gr.prismD.y), prentice, 0.02 * prentice);
}

TEST(Binocular, LensPointForANearFixationMatchesTheRayTracedHere)
{
  // A thin lens of power P at s in front of the centre of rotation: the ray
  // with tangent t crosses it at s t, leaves with t (1 - s P), and reaches
  // the plane of the object (Z in front) at s t + t (1 - s P)(Z - s). So the
  // line of sight to lateral X at Z is t = X / (s + (1 - s P)(Z - s)).
  for (double P : { -4.0, 2.5 })
  {
    const LensDeviation lens = test::sphericalDeviation(P, 27);
    const HeadFrame head = headFrame(kEye, kLook);
    const glm::dvec3 R = eyeCentre(head, 62, true), L = eyeCentre(head, 62, false);
    const glm::dvec3 fix(0.02, -0.15, -0.38);
    for (const glm::dvec3& e : { R, L })
    {
      const Gaze g = gazeAt(&lens, head, e, fix);
      const double s = 0.027, Z = -(fix.z - e.z);
      const double tx = (fix.x - e.x) / (s + (1 - s * P) * (Z - s));
      const double ty = (fix.y - e.y) / (s + (1 - s * P) * (Z - s));
      EXPECT_NEAR(g.lensPointMm.x, 27 * tx, 1e-6) << P;
      EXPECT_NEAR(g.lensPointMm.y, 27 * ty, 1e-6) << P;
      // Prentice at that point: 100 |t' - t| = |p| (cm) x P.
      EXPECT_NEAR(glm::length(g.prismD), glm::length(g.lensPointMm) / 10 * std::abs(P), 1e-6);
    }
  }
}

TEST(Binocular, MirroredLensIsTheLeftEyesAndMirroringTwiceIsIdentity)
{
  LensModel m;
  m.name = "test";
  m.hAnglesDeg = { -10, 0, 20 };
  m.vAnglesDeg = { 0 };
  m.depths = { 1 };
  for (int h = 0; h < 3; ++h)
  {
    PSFImage p(3, 1, 1);
    p.at(0, 0, 0) = 1.0f + h; // brighter to the left of each PSF, by node
    m.psfs.push_back(p);
    m.files.push_back("psf" + std::to_string(h) + ".exr");
  }
  DeviationMap d;
  d.hAnglesDeg = { -10, 0, 10 };
  d.vAnglesDeg = { -5, 5 };
  d.wavelengthsNm = { 550 };
  d.data = PlanarImage(3, 2, 2);
  for (int x = 0; x < 3; ++x)
    for (int r = 0; r < 2; ++r)
    {
      d.data.at(0, r, x) = 0.01f * (x + 1); // dx
      d.data.at(1, r, x) = 0.002f * (r + 1); // dy
    }
  m.deviation = d;
  const LensModel l = mirroredLens(m);
  EXPECT_EQ(l.hAnglesDeg, (std::vector<double>{ -20, 0, 10 }));
  // The node now at -20 deg is the one that was at +20, flipped left to right.
  EXPECT_FLOAT_EQ(l.psfs[0].at(0, 0, 2), 3.0f);
  EXPECT_FLOAT_EQ(l.psfs[0].at(0, 0, 0), 0.0f);
  EXPECT_EQ(l.files[0], "psf2.exr");
  // Deviation: horizontal component changes sign and side, vertical keeps its sign.
  EXPECT_FLOAT_EQ(l.deviation->data.at(0, 0, 0), -0.03f);
  EXPECT_FLOAT_EQ(l.deviation->data.at(1, 1, 0), 0.004f);
  const LensModel back = mirroredLens(l);
  EXPECT_EQ(back.hAnglesDeg, m.hAnglesDeg);
  for (size_t i = 0; i < m.psfs.size(); ++i)
    EXPECT_EQ(back.psfs[i].data, m.psfs[i].data);
  EXPECT_EQ(back.deviation->data.data, m.deviation->data.data);
}

TEST(Binocular, AnaglyphTakesRedFromTheLeftEyeAndCyanFromTheRight)
{
  PlanarImage white(4, 3, 3), black(4, 3, 3);
  std::fill(white.data.begin(), white.data.end(), 1.0f);
  const PlanarImage leftOnly = duboisAnaglyph(white, black), rightOnly = duboisAnaglyph(black, white);
  EXPECT_FLOAT_EQ(leftOnly.at(0, 1, 1), 1.0f); // 0.437 + 0.449 + 0.164, clamped
  EXPECT_FLOAT_EQ(leftOnly.at(1, 1, 1), 0.0f);
  EXPECT_FLOAT_EQ(leftOnly.at(2, 1, 1), 0.0f);
  EXPECT_FLOAT_EQ(rightOnly.at(0, 1, 1), 0.0f);
  EXPECT_NEAR(rightOnly.at(1, 1, 1), 1.0f, 1e-6);         // 0.377 + 0.761 + 0.009 = 1.147, clamped
  EXPECT_NEAR(rightOnly.at(2, 1, 1), 1.0f, 1e-6);         // 1.115, clamped
  PlanarImage grey(4, 3, 3);
  std::fill(grey.data.begin(), grey.data.end(), 0.25f);
  const PlanarImage g = duboisAnaglyph(grey, black);
  EXPECT_NEAR(g.at(0, 0, 0), 0.25 * (0.437 + 0.449 + 0.164), 1e-6);
  const PlanarImage sbs = sideBySide(white, black, 2);
  EXPECT_EQ(sbs.width, 10);
  EXPECT_FLOAT_EQ(sbs.at(0, 0, 0), 1.0f);
  EXPECT_FLOAT_EQ(sbs.at(0, 0, 7), 0.0f);
}
