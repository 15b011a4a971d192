#include "Zernike.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

TEST(Zernike, OSAIndices)
{
  EXPECT_EQ(zernikeFromOSA(0).n, 0);
  EXPECT_EQ(zernikeFromOSA(3).n, 2);
  EXPECT_EQ(zernikeFromOSA(3).m, -2);
  EXPECT_EQ(zernikeFromOSA(4).m, 0);
  EXPECT_EQ(zernikeFromOSA(5).m, 2);
  EXPECT_EQ(zernikeFromOSA(7).n, 3);
  EXPECT_EQ(zernikeFromOSA(7).m, -1);
  EXPECT_EQ(zernikeFromOSA(12).n, 4);
  EXPECT_EQ(zernikeFromOSA(12).m, 0);
  for (int j = 0; j < 40; ++j)
    EXPECT_EQ(osaFromZernike(zernikeFromOSA(j).n, zernikeFromOSA(j).m), j);
}

TEST(Zernike, BriefsClosedForms)
{
  for (double rho : { 0.0, 0.3, 0.7, 1.0 })
  {
    for (double th : { 0.0, 0.4, 2.0 })
    {
      EXPECT_NEAR(zernike(4, rho, th), std::sqrt(3.0) * (2 * rho * rho - 1), 1e-12);
      EXPECT_NEAR(zernike(5, rho, th), std::sqrt(6.0) * rho * rho * std::cos(2 * th), 1e-12);
      EXPECT_NEAR(zernike(3, rho, th), std::sqrt(6.0) * rho * rho * std::sin(2 * th), 1e-12);
      EXPECT_NEAR(zernike(12, rho, th), std::sqrt(5.0) * (6 * std::pow(rho, 4) - 6 * rho * rho + 1), 1e-12);
    }
  }
}

TEST(Zernike, UnitRMSOverTheDisk)
{
  // Numerical RMS over the unit disk, polar midpoint rule.
  for (int j : { 1, 2, 3, 4, 5, 7, 8, 12, 17, 24 })
  {
    double s = 0, area = 0;
    const int nr = 400, nt = 400;
    for (int i = 0; i < nr; ++i)
    {
      const double r = (i + 0.5) / nr;
      for (int k = 0; k < nt; ++k)
      {
        const double t = 2 * M_PI * (k + 0.5) / nt;
        const double z = zernike(j, r, t);
        s += z * z * r;
        area += r;
      }
    }
    EXPECT_NEAR(std::sqrt(s / area), 1.0, 2e-3) << j;
  }
}

TEST(Zernike, GradientMatchesFiniteDifferences)
{
  const double h = 1e-6;
  for (int j : { 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13 })
  {
    for (auto [x, y] : { std::pair{ 0.3, -0.2 }, { -0.6, 0.5 }, { 0.1, 0.8 } })
    {
      double gx, gy;
      zernikeGradient(j, x, y, gx, gy);
      auto z = [j](double a, double b) { return zernike(j, std::hypot(a, b), std::atan2(b, a)); };
      EXPECT_NEAR(gx, (z(x + h, y) - z(x - h, y)) / (2 * h), 1e-5) << j;
      EXPECT_NEAR(gy, (z(x, y + h) - z(x, y - h)) / (2 * h), 1e-5) << j;
    }
  }
}

TEST(Zernike, ExaminerToWearerFlipsTermsOddInX)
{
  // Mirroring x: Z(x, y) in the wearer's frame equals sign * Z(-x, y).
  for (int j = 1; j < 28; ++j)
  {
    const double s = examinerToWearerSign(j);
    for (auto [x, y] : { std::pair{ 0.3, -0.2 }, { -0.6, 0.5 } })
    {
      const double a = zernike(j, std::hypot(x, y), std::atan2(y, x));
      const double b = zernike(j, std::hypot(-x, y), std::atan2(y, -x));
      EXPECT_NEAR(a, s * b, 1e-12) << j;
    }
  }
  EXPECT_EQ(examinerToWearerSign(3), -1.0); // oblique astigmatism sin 2 theta
  EXPECT_EQ(examinerToWearerSign(5), 1.0);  // with/against-the-rule astigmatism
  EXPECT_EQ(examinerToWearerSign(8), -1.0); // horizontal coma cos theta
  EXPECT_EQ(examinerToWearerSign(7), 1.0);  // vertical coma
}
