// A lens's study figures: zone widths of a measured lens whose zones are
// known by construction, and a progressive's figures against its own maps
// (the quantities sampled over the lens as `make-lens --maps` draws them).
#include "LensFigures.h"

#include "LensGenerator.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <fstream>

using namespace lenssim;

TEST(LensFigures, ZoneWidthsOfALensWithKnownZones)
{
  // Cylinder 0.05 D per mm away from x = 0 at every height: the 0.5 D
  // lines are at x = +-10 mm, so every zone is 20 mm wide, and the largest
  // cylinder within 20 mm of the centre is 1 D (at x = +-20, y = 0).
  test::TempDir dir;
  const std::string path = dir.str("zones.csv");
  {
    std::ofstream f(path);
    f << "x_mm,y_mm,sphere_D,cylinder_D,axis_deg\n";
    for (int x = -30; x <= 30; ++x)
      for (int y = -30; y <= 30; ++y)
      {
        const double cyl = 0.05 * std::abs(x);
        f << x << "," << y << "," << -cyl / 2 << "," << cyl << ",90\n";
      }
  }
  const PowerMapDesign design(path, 25.5, 4.0);
  const LensFigures f = lensFigures(&design, nullptr);
  EXPECT_NEAR(f.farWidthMm, 20.0, 0.01);
  EXPECT_NEAR(f.intermediateWidthMm, 20.0, 0.01);
  EXPECT_NEAR(f.nearWidthMm, 20.0, 0.01);
  EXPECT_NEAR(f.maxCylinderD, 1.0, 1e-6);
  EXPECT_NEAR(f.farPoint.y, 9.0, 1e-12); // 5 mm above the fitting cross
  // No deviation given: no prism, no magnification.
  EXPECT_TRUE(std::isnan(f.maxPrismD));
  EXPECT_TRUE(std::isnan(f.magnificationFar));
}

TEST(LensFigures, ProgressiveFiguresAgreeWithItsMaps)
{
  LensGeneratorOptions o;
  o.addD = 2.0;
  o.design = ProgressiveStyle::Hard;
  const auto design = makeDesign(o);
  const auto* prog = dynamic_cast<const ProgressiveDesign*>(design.get());
  ASSERT_NE(prog, nullptr);
  const LensDeviation dev(deviationOptions(o, *design, 550.0));
  const LensFigures f = lensFigures(design.get(), &dev);

  // The design's own figures, as make-lens --maps prints them.
  const ProgressiveFigures p = progressiveFigures(*prog);
  EXPECT_DOUBLE_EQ(f.maxCylinderD, p.maxCylinderD);
  EXPECT_DOUBLE_EQ(f.nearWidthMm, p.nearWidthMm);
  EXPECT_DOUBLE_EQ(f.intermediateWidthMm, p.corridorWidthMm);
  EXPECT_DOUBLE_EQ(f.farWidthMm, p.farWidthMm);

  // The maps: cylinder, prism, swim and magnification sampled on the maps'
  // 0.5 mm grid within the 20 mm circle.
  double maxCyl = 0, maxPrism = 0, maxSwimPeriphery = 0;
  const glm::dmat2 jRef = dev.magnification(glm::dvec2(0));
  for (double y = -20; y <= 20; y += 0.5)
    for (double x = -20; x <= 20; x += 0.5)
    {
      if (x * x + y * y > 400)
        continue;
      const double cyl = plusCylinder(prog->powerAtLensPoint(x, y)).cylinder;
      maxCyl = std::max(maxCyl, cyl);
      const DistortionAt at = distortionAt(dev, x, y, jRef);
      maxPrism = std::max(maxPrism, at.prismD);
      if (plusCylinder(design->surfacePowerAtLensPoint(x, y)).cylinder >= 0.5)
        maxSwimPeriphery = std::max(maxSwimPeriphery, at.swim);
    }
  // The figure's grid is finer (0.25 mm): at least the map's maximum, and
  // within what half a map step can add.
  EXPECT_GE(f.maxCylinderD, maxCyl - 1e-12);
  EXPECT_LT(f.maxCylinderD, maxCyl + 0.05);
  EXPECT_NEAR(f.maxPrismD, maxPrism, 1e-9);
  EXPECT_NEAR(f.swimPeripheryMax, maxSwimPeriphery, 1e-9);
  // Near magnification: a plus add magnifies; the far point barely does.
  EXPECT_NEAR(f.magnificationNear, distortionAt(dev, f.nearPoint.x, f.nearPoint.y, jRef).magnification, 1e-12);
  EXPECT_GT(f.magnificationNear, 1.02);
  EXPECT_NEAR(f.magnificationFar, 1.0, 0.01);
  EXPECT_NEAR(f.nearPoint.x, prog->nearReferencePoint().x, 1e-12);
  // The add's cylinder grows with the add: a larger add, more cylinder.
  o.addD = 3.0;
  const auto design3 = makeDesign(o);
  EXPECT_GT(lensFigures(design3.get(), nullptr).maxCylinderD, f.maxCylinderD * 1.3);
}
