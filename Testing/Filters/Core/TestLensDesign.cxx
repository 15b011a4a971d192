#include "LensDesign.h"
#include "LensError.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <tuple>

using namespace lenssim;

namespace
{
// One designed lens per (style, add), solved once for the whole file.
const ProgressiveDesign& design(ProgressiveStyle style, double add, bool right = true)
{
  static std::map<std::tuple<int, double, bool>, std::unique_ptr<ProgressiveDesign>> cache;
  auto& d = cache[{ static_cast<int>(style), add, right }];
  if (!d)
  {
    ProgressiveParams p;
    p.style = style;
    p.addD = add;
    p.rightEye = right;
    d = std::make_unique<ProgressiveDesign>(p);
  }
  return *d;
}
} // namespace

TEST(LensDesign, DesignedProgressiveMeetsItsGoals)
{
  // The goals at add 2.00 D, corridor 14 mm, within the 40 mm circle
  // about the prism reference point.
  for (ProgressiveStyle style : { ProgressiveStyle::Soft, ProgressiveStyle::Hard })
  {
    const ProgressiveFigures f = progressiveFigures(design(style, 2.0));
    const bool soft = style == ProgressiveStyle::Soft;
    SCOPED_TRACE(soft ? "soft" : "hard");
    EXPECT_LE(f.maxCylinderD, (soft ? 1.25 : 1.75) * 2.0);
    EXPECT_GE(f.nearWidthMm, soft ? 10.0 : 14.0);
    EXPECT_NEAR(f.nearPowerD, 2.0, 0.12);
    EXPECT_GE(f.farWidthMm, 30.0);
    EXPECT_NEAR(f.corridorWidthMm, f.minkwitzWidthMm, 0.2 * f.minkwitzWidthMm);
    // A hard design buys its wider near zone with more cylinder.
    if (!soft)
    {
      const ProgressiveFigures s = progressiveFigures(design(ProgressiveStyle::Soft, 2.0));
      EXPECT_GT(f.nearWidthMm, s.nearWidthMm + 2);
      EXPECT_GT(f.maxCylinderD, s.maxCylinderD);
    }
  }
}

TEST(LensDesign, DesignedProgressiveScalesWithTheAdd)
{
  // The functional is linear in the targets, so power and cylinder scale
  // with the add; the near power is reached for every add.
  for (double add : { 1.0, 3.0 })
    for (ProgressiveStyle style : { ProgressiveStyle::Soft, ProgressiveStyle::Hard })
    {
      const ProgressiveFigures f = progressiveFigures(design(style, add));
      const ProgressiveFigures f2 = progressiveFigures(design(style, 2.0));
      EXPECT_NEAR(f.nearPowerD, add, 0.06 * add) << add;
      EXPECT_NEAR(f.maxCylinderD / add, f2.maxCylinderD / 2.0, 0.01) << add;
      EXPECT_NEAR(f.corridorWidthMm, f.minkwitzWidthMm, 0.2 * f.minkwitzWidthMm) << add;
    }
}

TEST(LensDesign, ProgressiveMeridianIsUmbilicAndInset)
{
  for (bool right : { true, false })
  {
    const ProgressiveDesign& d = design(ProgressiveStyle::Soft, 2.0, right);
    const ProgressiveParams& p = d.params();
    // Along the meridian the power follows the target profile with almost
    // no cylinder (held by large weights, not imposed: measured 0.08 D at
    // most, where the profile starts to rise).
    double maxCyl = 0, maxPowerErr = 0;
    for (double depth = -10; depth <= 30; depth += 0.25)
    {
      const glm::dvec2 q = d.umbilicPoint(depth);
      const glm::dmat2 P = d.powerAtLensPoint(q.x, q.y);
      maxCyl = std::max(maxCyl, plusCylinder(P).cylinder);
      maxPowerErr = std::max(maxPowerErr, std::abs(sphericalEquivalent(P) - d.addAt(q.y)));
    }
    EXPECT_LT(maxCyl, 0.1);
    EXPECT_LT(maxPowerErr, 0.06);
    // The near reference point lies inset toward the nose: -x for the right eye.
    const glm::dvec2 nrp = d.nearReferencePoint();
    EXPECT_NEAR(nrp.x, right ? -p.insetMm : p.insetMm, 1e-12);
    EXPECT_NEAR(nrp.y, p.nearPointYMm, 1e-12);
    // Left and right designs mirror each other.
    const ProgressiveDesign& other = design(ProgressiveStyle::Soft, 2.0, !right);
    for (double x : { -12.0, -3.0, 7.0 })
      for (double y : { -15.0, -4.0, 9.0 })
      {
        const glm::dmat2 a = d.powerAtLensPoint(x, y), b = other.powerAtLensPoint(-x, y);
        EXPECT_NEAR(a[0][0], b[0][0], 1e-6);
        EXPECT_NEAR(a[1][1], b[1][1], 1e-6);
        EXPECT_NEAR(a[0][1], -b[0][1], 1e-6);
      }
  }
}

TEST(LensDesign, SurfacePowerMatchesItsCurvatureByFiniteDifferences)
{
  // The power the design reports (the solver's node stencils, interpolated)
  // against second differences of the interpolated surface itself, over the
  // lens, at points off the grid, with a step of one grid spacing (measured:
  // 0.04 D at worst, in the corridor where the curvature changes fastest; a
  // step of 1 mm gives 0.09 D there, the finite differences' own error).
  const ProgressiveDesign& d = design(ProgressiveStyle::Hard, 2.0);
  const LensSurface& s = d.surface();
  const double h = s.spacingMm(), hm = h * 1e-3;
  double worst = 0;
  for (double y = -19.3; y <= 19; y += 2.9)
    for (double x = -19.1; x <= 19; x += 3.1)
    {
      const double fxx = (s.sag(x + h, y) - 2 * s.sag(x, y) + s.sag(x - h, y)) / (hm * hm);
      const double fyy = (s.sag(x, y + h) - 2 * s.sag(x, y) + s.sag(x, y - h)) / (hm * hm);
      const double fxy = (s.sag(x + h, y + h) - s.sag(x + h, y - h) - s.sag(x - h, y + h) + s.sag(x - h, y - h)) /
        (4 * hm * hm);
      const glm::dmat2 P = d.powerAtLensPoint(x, y);
      worst = std::max({ worst, std::abs(P[0][0] - fxx), std::abs(P[1][1] - fyy), std::abs(P[0][1] - fxy) });
      // The gradient, too, against first differences.
      const glm::dvec2 g = s.gradient(x, y);
      EXPECT_NEAR(g.x, (s.sag(x + h, y) - s.sag(x - h, y)) / (2 * hm), 2e-4) << x << "," << y;
      EXPECT_NEAR(g.y, (s.sag(x, y + h) - s.sag(x, y - h)) / (2 * hm), 2e-4) << x << "," << y;
    }
  EXPECT_LT(worst, 0.05); // D, against a 2 D add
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
