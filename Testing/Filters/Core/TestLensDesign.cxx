#include "LensDesign.h"
#include "LensError.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

using namespace lenssim;

TEST(LensDesign, ProgressiveCorridorIsUmbilicInsetIncluded)
{
  for (bool right : { true, false })
  {
    ProgressiveParams p;
    p.rightEye = right;
    ProgressiveDesign d(p);
    double maxCyl = 0;
    for (double depth = -10; depth <= 30; depth += 0.25)
    {
      const glm::dvec2 q = d.umbilicPoint(depth);
      maxCyl = std::max(maxCyl, plusCylinder(d.powerAtLensPoint(q.x, q.y)).cylinder);
    }
    EXPECT_LT(maxCyl, 0.05);
    // The near point lies inset toward the nose: -x for the right eye.
    // The rotated corridor reaches the near point's depth after
    // hypot(depth, inset) millimetres.
    const glm::dvec2 near = d.umbilicPoint(std::hypot(p.fittingCrossYMm - p.nearPointYMm, p.insetMm));
    EXPECT_NEAR(near.x, right ? -p.insetMm : p.insetMm, 1e-9);
    EXPECT_NEAR(near.y, p.nearPointYMm, 1e-9);
    EXPECT_NEAR(sphericalEquivalent(d.powerAtLensPoint(near.x, near.y)), p.addD, 1e-9);
  }
}

TEST(LensDesign, ProgressiveObeysMinkwitz)
{
  // Lateral cylinder gradient across the corridor ~ twice the corridor's
  // power gradient, at several depths along it (measured on the lens).
  ProgressiveParams p;
  ProgressiveDesign d(p);
  const double c = std::cos(std::atan(p.insetMm / (p.fittingCrossYMm - p.nearPointYMm)));
  for (double depth : { 3.0, 5.0, 7.0, 9.0, 11.0 })
  {
    const glm::dvec2 q = d.umbilicPoint(depth);
    double slope; // D/mm along the corridor
    d.addAt(p.fittingCrossYMm - depth, &slope);
    const double dx = 0.2; // mm across the corridor (lens x; the corridor is 8 deg from vertical)
    const double cylGradient = plusCylinder(d.powerAtLensPoint(q.x + dx, q.y)).cylinder / (dx * c);
    EXPECT_NEAR(cylGradient, 2 * std::abs(slope), 0.05 * 2 * std::abs(slope)) << depth;
  }
}

TEST(LensDesign, ProgressiveMaximumCylinderIsRealistic)
{
  for (double add : { 1.0, 2.0, 3.0 })
  {
    ProgressiveParams p;
    p.addD = add;
    ProgressiveDesign d(p);
    // The lens area the default grid looks through: +-30 deg across,
    // -35..25 deg vertically, 25.5 mm behind the lens.
    double maxCyl = 0;
    for (double h = -30; h <= 30; h += 0.5)
      for (double v = -35; v <= 25; v += 0.5)
        maxCyl = std::max(maxCyl,
          plusCylinder(d.zonePower(std::tan(h * M_PI / 180), std::tan(v * M_PI / 180))).cylinder);
    EXPECT_GE(maxCyl, 1.0 * add) << add;
    EXPECT_LE(maxCyl, 1.5 * add) << add;
  }
}

TEST(LensDesign, ProgressiveFarZoneIsPlano)
{
  // Above the fitting cross, and beyond the reach of the inset rotation
  // (15 mm x tan 7.9 deg = 2.1 mm), there is no power at all.
  ProgressiveDesign d({});
  for (double x = -15; x <= 15; x += 1)
    for (double y = 6.2; y <= 20; y += 1)
    {
      const glm::dmat2 m = d.powerAtLensPoint(x, y);
      EXPECT_NEAR(std::abs(m[0][0]) + std::abs(m[1][1]) + std::abs(m[1][0]), 0.0, 1e-9);
    }
}

TEST(LensDesign, PlanoLensHasNoObliqueAstigmatismSphericalDoes)
{
  double es, et;
  obliqueErrors(0.0, 6.0, 1.5, 25.5, 30 * M_PI / 180, es, et);
  EXPECT_LT(std::abs(et - es), 0.06);
  // A +4 D lens with a flat front (far from best form) has large oblique
  // astigmatism at 30 degrees; the best-form (Vogel) curve much less.
  double es2, et2, es3, et3;
  obliqueErrors(4.0, 0.0, 1.5, 25.5, 30 * M_PI / 180, es2, et2);
  obliqueErrors(4.0, vogelBaseCurve(4.0), 1.5, 25.5, 30 * M_PI / 180, es3, et3);
  EXPECT_GT(std::abs(et2 - es2), 0.75);
  EXPECT_LT(std::abs(et3 - es3), 0.5 * std::abs(et2 - es2));
  // On axis nothing.
  obliqueErrors(4.0, 10.0, 1.5, 25.5, 0.0, es, et);
  EXPECT_EQ(es, 0.0);
  EXPECT_EQ(et, 0.0);
  // Small angles: errors grow like theta^2.
  double a1, b1, a2, b2;
  obliqueErrors(-4.0, 2.0, 1.5, 25.5, 5 * M_PI / 180, a1, b1);
  obliqueErrors(-4.0, 2.0, 1.5, 25.5, 10 * M_PI / 180, a2, b2);
  EXPECT_NEAR((b2 - a2) / (b1 - a1), 4.0, 0.3);
}

TEST(LensDesign, PowerMapInterpolatesAndKnowsItsArea)
{
  test::TempDir dir;
  const std::string path = dir.str("map.csv");
  {
    std::ofstream f(path);
    f << "x_mm,y_mm,sphere_D,cylinder_D,axis_deg\n";
    for (int x = -10; x <= 10; x += 2)
      for (int y = -10; y <= 10; y += 2)
        f << x << "," << y << "," << 0.1 * y << "," << (x > 0 ? 0.5 : 0.0) << ",90\n";
  }
  PowerMapDesign d(path, 25.5, 0.0);
  const SphereCylinder at = plusCylinder(d.powerAtLensPoint(-4, 6));
  EXPECT_NEAR(at.sphere, 0.6, 1e-9); // a measured point is reproduced
  EXPECT_NEAR(at.cylinder, 0.0, 1e-9);
  EXPECT_TRUE(d.coversLensPoint(0, 0));
  EXPECT_FALSE(d.coversLensPoint(30, 0));
  // In between: a value between its neighbours.
  const double mid = sphericalEquivalent(d.powerAtLensPoint(-5, 5));
  EXPECT_GT(mid, 0.35);
  EXPECT_LT(mid, 0.65);

  std::ofstream(dir.str("bad.csv")) << "x_mm,y_mm,sphere_D\n1,2,3\n";
  EXPECT_THROW(PowerMapDesign(dir.str("bad.csv"), 25.5, 0), LensError);
  std::ofstream(dir.str("bad2.csv")) << "x_mm,y_mm,sphere_D,cylinder_D,axis_deg\n1,2,x,0,0\n";
  EXPECT_THROW(PowerMapDesign(dir.str("bad2.csv"), 25.5, 0), LensError);
}
