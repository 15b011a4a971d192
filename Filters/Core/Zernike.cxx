#include "Zernike.h"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace lenssim
{
namespace
{
double factorial(int k)
{
  double f = 1;
  for (int i = 2; i <= k; ++i)
    f *= i;
  return f;
}

// Radial polynomial R_n^|m|(rho) and its derivative.
void radial(int n, int m, double rho, double& r, double& dr)
{
  m = std::abs(m);
  r = 0;
  dr = 0;
  for (int s = 0; s <= (n - m) / 2; ++s)
  {
    const double c = ((s % 2) ? -1.0 : 1.0) * factorial(n - s) /
      (factorial(s) * factorial((n + m) / 2 - s) * factorial((n - m) / 2 - s));
    const int p = n - 2 * s;
    r += c * std::pow(rho, p);
    if (p > 0)
      dr += c * p * std::pow(rho, p - 1);
  }
}

double norm(int n, int m)
{
  return m == 0 ? std::sqrt(n + 1.0) : std::sqrt(2.0 * (n + 1.0));
}
} // namespace

ZernikeIndex zernikeFromOSA(int j)
{
  if (j < 0)
    throw std::invalid_argument("Zernike OSA index must be >= 0");
  int n = 0;
  while ((n + 1) * (n + 2) / 2 <= j)
    ++n;
  const int m = 2 * j - n * (n + 2);
  return { n, m };
}

int osaFromZernike(int n, int m)
{
  return (n * (n + 2) + m) / 2;
}

double zernike(int j, double rho, double theta)
{
  const ZernikeIndex z = zernikeFromOSA(j);
  double r, dr;
  radial(z.n, z.m, rho, r, dr);
  const double a = z.m >= 0 ? std::cos(z.m * theta) : std::sin(-z.m * theta);
  return norm(z.n, z.m) * r * a;
}

void zernikeGradient(int j, double x, double y, double& gx, double& gy)
{
  const ZernikeIndex z = zernikeFromOSA(j);
  const double rho = std::hypot(x, y);
  const double theta = std::atan2(y, x);
  double r, dr;
  radial(z.n, z.m, rho, r, dr);
  const int am = std::abs(z.m);
  const double ang = z.m >= 0 ? std::cos(am * theta) : std::sin(am * theta);
  const double dang = z.m >= 0 ? -am * std::sin(am * theta) : am * std::cos(am * theta);
  const double N = norm(z.n, z.m);
  // d/drho and (1/rho) d/dtheta, rotated into x, y.
  const double dRho = N * dr * ang;
  const double dTheta = rho > 1e-12 ? N * r * dang / rho : 0.0;
  const double c = rho > 1e-12 ? x / rho : 1.0, s = rho > 1e-12 ? y / rho : 0.0;
  gx = dRho * c - dTheta * s;
  gy = dRho * s + dTheta * c;
  if (rho <= 1e-12 && z.n >= 1)
  {
    // At the centre only terms with n = |m| = 1 have a slope.
    gx = gy = 0;
    if (z.n == 1 && z.m == 1)
      gx = N;
    if (z.n == 1 && z.m == -1)
      gy = N;
  }
}

double examinerToWearerSign(int j)
{
  const ZernikeIndex z = zernikeFromOSA(j);
  const int am = std::abs(z.m);
  const bool odd = z.m >= 0 ? (am % 2 == 1) : (am % 2 == 0);
  return odd ? -1.0 : 1.0;
}
} // namespace lenssim
