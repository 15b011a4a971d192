#include "Distortion.h"
#include "LensError.h"
#include "TestOptics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

using namespace lenssim;

TEST(Distortion, ASphericalLensMagnifiesByOneOverOneMinusSF)
{
  // tan(eye angle) = tan(object angle) / (1 - s F), exact in this model.
  const double s = 0.0255;
  for (double F : { -4.0, -1.0, 2.0, 5.0 })
  {
    const LensDeviation d = test::sphericalDeviation(F);
    for (double deg : { 0.0, 10.0, 25.0, 38.0 })
      for (double dir : { 0.0, 1.1, 2.5 })
      {
        const double to = std::tan(deg * M_PI / 180);
        const glm::dvec2 tObject(to * std::cos(dir), to * std::sin(dir));
        glm::dvec2 t;
        ASSERT_TRUE(d.eyeTangents(tObject, t));
        EXPECT_NEAR(t.x, tObject.x / (1 - s * F), 1e-9) << F << " " << deg;
        EXPECT_NEAR(t.y, tObject.y / (1 - s * F), 1e-9) << F << " " << deg;
        // The magnification matrix is uniform and isotropic.
        const glm::dmat2 J = d.magnification(t);
        EXPECT_NEAR(J[0][0], 1 / (1 - s * F), 1e-12);
        EXPECT_NEAR(J[1][1], 1 / (1 - s * F), 1e-12);
        EXPECT_NEAR(J[0][1], 0, 1e-12);
      }
    // A corrected -4 D myope sees the world about 9% smaller (brief section 8).
    if (F == -4.0)
      EXPECT_NEAR(1 / (1 - s * F), 0.907, 0.001);
  }
  // The same through a single-vision design's extra power instead of the
  // prescription.
  SingleVisionParams sv;
  sv.extra = { 3.0, 0, 180 };
  const auto design = makeSingleVision(sv);
  LensDeviation::Options o;
  o.design = design.get();
  const LensDeviation d(o);
  const glm::dvec2 t(0.2, -0.1);
  EXPECT_NEAR(d.exitTangents(t).x, t.x * (1 - s * 3), 1e-12);
  EXPECT_NEAR(d.exitTangents(t).y, t.y * (1 - s * 3), 1e-12);
}

TEST(Distortion, PrismFollowsPrenticesRule)
{
  // 10 mm off the optical centre of an F lens: 1 cm x F prism diopters.
  for (double F : { -6.0, 2.5 })
  {
    const LensDeviation d = test::sphericalDeviation(F);
    const glm::dvec2 t(10.0 / 25.5, 0); // the lens point at x = 10 mm
    EXPECT_NEAR(d.lensPoint(t).x, 10.0, 1e-12);
    const double prism = 100 * glm::length(d.exitTangents(t) - t);
    EXPECT_NEAR(prism, 1.0 * std::abs(F), 0.005 * std::abs(F));
  }
}

TEST(Distortion, APrescribedPrismMovesTheImageTowardTheApex)
{
  // 2 prism diopters base down: every object is seen 0.02 higher (tangent)
  // than it is; base out (nasal is -x for the right eye, so base out, to
  // the temple, is +x): seen toward -x.
  LensDeviation::Options o;
  o.prism = parsePrism("2,270", "--prism");
  const LensDeviation down(o);
  o.prism = parsePrism("3,0", "--prism");
  const LensDeviation out(o);
  for (const glm::dvec2 tObject : { glm::dvec2(0, 0), glm::dvec2(0.3, -0.2), glm::dvec2(-0.5, 0.4) })
  {
    glm::dvec2 t;
    ASSERT_TRUE(down.eyeTangents(tObject, t));
    EXPECT_NEAR(t.x - tObject.x, 0.0, 1e-12);
    EXPECT_NEAR(t.y - tObject.y, 0.02, 1e-12);
    ASSERT_TRUE(out.eyeTangents(tObject, t));
    EXPECT_NEAR(t.x - tObject.x, -0.03, 1e-12);
    EXPECT_NEAR(t.y - tObject.y, 0.0, 1e-12);
  }
  EXPECT_THROW(parsePrism("2", "--prism"), LensError);
  EXPECT_THROW(parsePrism("-1,90", "--prism"), LensError);
  EXPECT_THROW(parsePrism("x,90", "--prism"), LensError);
}

TEST(Distortion, ParallaxOfANearObjectMatchesTheExactRay)
{
  // +3 D, object 0.4 m from the centre of rotation. Independent reference:
  // march along the exit ray in the plane of the gaze and bisect for the
  // point at distance d, then take its direction from the centre.
  const double F = 3.0, s = 0.0255, dist = 0.4;
  const LensDeviation d = test::sphericalDeviation(F);
  for (double deg : { 5.0, 15.0, 30.0 })
  {
    const double t = std::tan(deg * M_PI / 180);
    const double te = t * (1 - s * F); // exit tangent (exact, as tested above)
    // Lens point (x, z) = (s t, -s); the ray goes to (s t + l te, -s - l).
    auto distanceAt = [&](double l) { return std::hypot(s * t + l * te, s + l); };
    double lo = 0, hi = 10;
    for (int i = 0; i < 200; ++i)
      (distanceAt(0.5 * (lo + hi)) < dist ? lo : hi) = 0.5 * (lo + hi);
    const double l = 0.5 * (lo + hi);
    const double expected = (s * t + l * te) / (s + l);
    const glm::dvec2 got = d.objectTangents(glm::dvec2(t, 0), dist);
    EXPECT_NEAR(got.x, expected, 1e-12) << deg;
    EXPECT_NEAR(got.y, 0.0, 1e-15);
    // The parallax term is of order s^2 F / d of the tangent (about 0.5% here;
    // d over the object's distance along the view axis, hence the secant).
    const double parallax = (got.x - te) / t;
    const double order = s * s * F / dist * std::sqrt(1 + t * t);
    EXPECT_NEAR(parallax, order, 0.02 * order) << deg;
  }
  // At infinity the object direction is the exit direction.
  const glm::dvec2 t(0.1, 0.2);
  EXPECT_EQ(d.objectTangents(t, INFINITY), d.exitTangents(t));
}

TEST(Distortion, DispersionFollowsTheCauchyLaw)
{
  for (const char* name : { "cr39", "polycarbonate", "1.67", "1.74" })
  {
    const LensMaterial m = parseLensMaterial(name);
    EXPECT_NEAR(dispersionScale(m.index, m.abbe, 587.6), 1.0, 1e-12) << name;
    // F and C lines spread by 1 / V_d of the deviation (P / V_d for a prism of P).
    EXPECT_NEAR(dispersionScale(m.index, m.abbe, 486.1) - dispersionScale(m.index, m.abbe, 656.3), 1 / m.abbe, 1e-12);
    // lenssim's 465 and 610 nm channels: about 1.014 / V_d.
    const double spread = dispersionScale(m.index, m.abbe, 465) - dispersionScale(m.index, m.abbe, 610);
    EXPECT_NEAR(spread * m.abbe, 1.014, 0.002) << name;
  }
  EXPECT_THROW(parseLensMaterial("glass"), LensError);
}

TEST(Distortion, AProgressiveMagnifiesItsNearZoneAndSwimsInThePeriphery)
{
  ProgressiveParams p;
  const ProgressiveDesign design(p);
  LensDeviation::Options o;
  o.fittingCrossYMm = p.fittingCrossYMm;
  o.design = &design;
  const LensDeviation d(o);
  // Through the near reference point the add magnifies like a 2 D lens:
  // 1 / (1 - s add) to first order (the surface's power there is the add).
  const glm::dvec2 nrp = design.nearReferencePoint();
  const glm::dvec2 tNear(nrp.x / p.leverMm, (nrp.y - p.fittingCrossYMm) / p.leverMm);
  double sMax, sMin;
  singularValues(d.magnification(tNear), sMax, sMin);
  EXPECT_NEAR(0.5 * (sMax + sMin), 1 / (1 - 0.0255 * 2.0), 0.005);
  // Primary gaze: no swim by definition, almost no motion gain (plano far zone).
  const DistortionFigures f = distortionFigures(d, &design);
  EXPECT_LT(f.maxMotionGainClear, 0.06);
  EXPECT_GT(f.maxSwimPeriphery, f.maxSwimClear);
  EXPECT_GT(f.maxAnisotropy, 1.02); // the lateral cylinder stretches one meridian
  EXPECT_GT(f.maxMagnification, 1.04);
  EXPECT_GT(f.maxPrismD, 1.0);
  // The design's gradient is its own prism: zero at the prism reference point.
  EXPECT_NEAR(glm::length(design.gradientAtLensPoint(0, 0)), 0.0, 1e-12);
}

TEST(Distortion, ARowOfLinesOfSightTakesThePointByPointValues)
{
  // exitTangentsOnRow (a warp plan's rows): the exit tangents and Jacobians
  // exitTangents and deviationJacobian give point by point, bit for bit,
  // for a lens (the interface's own loop) and a stored map (which locates
  // the row's cell and each column's once), across the map's edges too
  // (tangents beyond its reach clamp to its last cell), with and without
  // the Jacobians.
  const test::ProgressiveLens progressive(-2.0);
  const LensDeviation& lens = progressive.dev;
  const DeviationMap map = sampleDeviationMap({ &lens }, { 550 }, 30, 1.0);
  const SampledDeviation sampled(map, 0);
  std::vector<double> tx;
  for (double x = -0.9; x <= 0.9; x += 0.0137)
    tx.push_back(x);
  for (const DeviationModel* model : { static_cast<const DeviationModel*>(&lens), static_cast<const DeviationModel*>(&sampled) })
    for (double ty : { -0.8, -0.31, 0.0, 0.123, 0.7 })
    {
      std::vector<glm::dvec2> te(tx.size()), te2(tx.size());
      std::vector<glm::dmat2> J(tx.size());
      model->exitTangentsOnRow(tx.data(), tx.size(), ty, te.data(), J.data());
      model->exitTangentsOnRow(tx.data(), tx.size(), ty, te2.data(), nullptr);
      for (size_t i = 0; i < tx.size(); ++i)
      {
        const glm::dvec2 t(tx[i], ty), e = model->exitTangents(t);
        const glm::dmat2 j = model->deviationJacobian(t);
        ASSERT_EQ(std::memcmp(&te[i], &e, sizeof e), 0) << (model == &lens ? "lens" : "map") << " " << tx[i] << " " << ty;
        ASSERT_EQ(std::memcmp(&te2[i], &e, sizeof e), 0) << tx[i] << " " << ty;
        ASSERT_EQ(std::memcmp(&J[i], &j, sizeof j), 0) << (model == &lens ? "lens" : "map") << " " << tx[i] << " " << ty;
      }
    }
}

TEST(Distortion, AStoredMapReproducesTheLens)
{
  // The progressive lens sampled every 0.5 degrees (what make-lens stores):
  // between the nodes the map's deviation is within 4e-5 (0.14 arcmin) of the
  // lens's, its Jacobian within 7.5e-3 (measured 2.4e-5 and 4.9e-3, largest
  // where the corridor's power changes fastest).
  const test::ProgressiveLens progressive(-2.0);
  const LensDeviation& lens = progressive.dev;
  const DeviationMap map = sampleDeviationMap({ &lens }, { 550 }, 40, 0.5);
  EXPECT_EQ(map.hAnglesDeg.size(), 161u);
  EXPECT_EQ(map.leverMm, 25.5);
  EXPECT_EQ(map.fittingCrossYMm, 4.0);
  const SampledDeviation sampled(map, 0);
  double worstT = 0, worstJ = 0;
  for (double h = -33.3; h <= 33; h += 1.37)
    for (double v = -33.1; v <= 30; v += 1.71)
    {
      const glm::dvec2 t(std::tan(h * M_PI / 180), std::tan(v * M_PI / 180));
      worstT = std::max(worstT, glm::length(sampled.exitTangents(t) - lens.exitTangents(t)));
      const glm::dmat2 a = sampled.deviationJacobian(t), b = lens.deviationJacobian(t);
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j)
          worstJ = std::max(worstJ, std::abs(a[i][j] - b[i][j]));
    }
  EXPECT_LT(worstT, 4e-5);
  EXPECT_LT(worstJ, 7.5e-3);
  EXPECT_EQ(sampled.leverMm(), 25.5);
  EXPECT_THROW(SampledDeviation(map, 1), LensError);
}
