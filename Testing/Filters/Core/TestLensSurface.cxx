#include "LensError.h"
#include "LensSurface.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

TEST(LensSurface, AUniformSphereIsAParaboloidWithPrenticesPrism)
{
  // Target mean power F and no cylinder everywhere: f = F r^2 / 2 exactly
  // (the stencils are exact on quadratics), so the prism at 10 mm from the
  // prism reference point is Prentice's 1 cm x F.
  for (double F : { -4.0, 2.5 })
  {
    const LensSurface s = solveCurvatureLeastSquares(41, 1.0, 0.0, [&](double, double, std::vector<CurvatureTerm>& t) {
      t.push_back({ 0.5, 0, 0.5, F, 1 });
      t.push_back({ 1, 0, -1, 0, 1 });
      t.push_back({ 0, 2, 0, 0, 1 });
    });
    for (double x : { -10.0, 0.0, 3.5, 10.0 })
      for (double y : { -10.0, 0.0, 7.25 })
      {
        EXPECT_NEAR(s.sag(x, y), F * (x * x + y * y) * 1e-6 / 2, 1e-9);
        const glm::dvec2 g = s.gradient(x, y);
        EXPECT_NEAR(g.x, F * x * 1e-3, 1e-9);
        EXPECT_NEAR(g.y, F * y * 1e-3, 1e-9);
        const glm::dmat2 H = s.hessian(x, y);
        EXPECT_NEAR(H[0][0], F, 1e-6);
        EXPECT_NEAR(H[1][1], F, 1e-6);
        EXPECT_NEAR(H[0][1], 0, 1e-6);
      }
    // Prentice: 100 |grad f| prism diopters = 1 cm x |F|.
    EXPECT_NEAR(100 * glm::length(s.gradient(10, 0)), 1.0 * std::abs(F), 1e-6);
  }
  EXPECT_THROW(solveCurvatureLeastSquares(40, 1.0, 1e-3, [](double, double, std::vector<CurvatureTerm>&) {}),
    LensError);
}

TEST(LensSurface, AnIntegrablePowerFieldIsRecovered)
{
  // A sphero-cylinder plus a power that grows linearly with y the way a
  // surface can (f = F r^2/2 + C (x cos a + y sin a)^2/2 + k y^3/6 has
  // Hessian [[F + C c^2, C c s], [C c s, F + C s^2 + k y]]), given only on a
  // disk: integrated back within 1e-3 D.
  const double F = 1.0, C = 0.75, a = 0.4, k = 50.0; // k in D/m
  const double c = std::cos(a), sn = std::sin(a);
  auto power = [&](double, double y) {
    const double ky = k * y * 1e-3;
    return glm::dmat2(F + C * c * c, C * c * sn, C * c * sn, F + C * sn * sn + ky);
  };
  auto covered = [](double x, double y) { return x * x + y * y <= 15.0 * 15.0; };
  const LensSurface s = integratePowerField(41, 1.0, covered, power);
  for (double x : { -9.0, 0.5, 8.0 })
    for (double y : { -9.0, 0.0, 8.5 })
    {
      const glm::dmat2 H = s.hessian(x, y), P = power(x, y);
      EXPECT_NEAR(H[0][0], P[0][0], 1e-3);
      EXPECT_NEAR(H[0][1], P[0][1], 1e-3);
      EXPECT_NEAR(H[1][1], P[1][1], 1e-3);
    }
  // No prism at the prism reference point (the gauge).
  EXPECT_NEAR(glm::length(s.gradient(0, 0)), 0.0, 1e-12);
}
