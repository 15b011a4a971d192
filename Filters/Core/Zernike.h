#pragma once
// Zernike polynomials, OSA/ANSI Z80.28 single index j = (n (n + 2) + m) / 2,
// unit-RMS normalised over the unit disk. The azimuth is measured in the
// product's frame (wearer's view, x right, y up, counter-clockwise from +x);
// coefficients entered in the standard's examiner view are converted with
// examinerToWearer().
#include <map>

namespace lenssim
{
struct ZernikeIndex
{
  int n = 0;
  int m = 0;
};
ZernikeIndex zernikeFromOSA(int j);
int osaFromZernike(int n, int m);

// Z_j(rho, theta): rho in [0, 1], theta in radians.
double zernike(int j, double rho, double theta);
// Gradient of Z_j in Cartesian unit-disk coordinates (d/dx, d/dy), x = rho cos theta.
void zernikeGradient(int j, double x, double y, double& dx, double& dy);

// Mirroring x (examiner's view to wearer's) flips the sign of the terms odd
// in x: cos(m theta) with m odd, sin(m theta) with m even (m < 0 is sin).
double examinerToWearerSign(int j);

// Coefficients in micrometres by OSA index.
using ZernikeCoefficients = std::map<int, double>;
} // namespace lenssim
