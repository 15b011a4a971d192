#include "Refraction.h"

#include "LensError.h"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <vector>

namespace lenssim
{
SphereCylinder parseSphereCylinder(const std::string& text, const std::string& what)
{
  std::vector<double> v;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ','))
  {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || end == item.c_str() || *end != '\0' || !std::isfinite(x))
    {
      throw LensError(what + " '" + text + "': expected SPHERE,CYLINDER,AXIS in diopters and degrees");
    }
    v.push_back(x);
  }
  if (v.size() != 3)
  {
    throw LensError(what + " '" + text + "': expected three numbers SPHERE,CYLINDER,AXIS");
  }
  if (std::abs(v[0]) > 30 || std::abs(v[1]) > 15 || v[2] < 0 || v[2] > 180)
  {
    throw LensError(what + " '" + text + "': sphere within +-30 D, cylinder within +-15 D, axis 0 to 180");
  }
  return { v[0], v[1], v[2] };
}

double taboToWearerAxis(double axisDeg)
{
  if (axisDeg == 90.0 || axisDeg == 180.0 || axisDeg == 0.0)
    return axisDeg;
  return 180.0 - axisDeg;
}

glm::dmat2 powerMatrix(const SphereCylinder& rx)
{
  const double a = rx.axisDeg * M_PI / 180.0;
  const glm::dvec2 n(-std::sin(a), std::cos(a));
  glm::dmat2 p(rx.sphere); // S I
  p += rx.cylinder * glm::outerProduct(n, n);
  return p;
}

SphereCylinder plusCylinder(const glm::dmat2& p)
{
  const double a = p[0][0], b = p[1][0], d = p[1][1]; // symmetric: p[0][1] == p[1][0]
  const double mean = 0.5 * (a + d);
  const double half = std::sqrt(0.25 * (a - d) * (a - d) + b * b);
  SphereCylinder rx;
  rx.sphere = mean - half;
  rx.cylinder = 2 * half;
  // Eigenvector of the smaller eigenvalue is the axis (no cylinder power).
  double axis = 0.5 * std::atan2(2 * b, a - d) * 180.0 / M_PI + 90.0; // direction of the larger, +90
  axis = std::fmod(axis + 360.0, 180.0);
  rx.axisDeg = axis;
  return rx;
}

double chromaticRefraction(double wavelengthNm)
{
  return 1.68524 - 0.63346 / (wavelengthNm / 1000.0 - 0.21410);
}
} // namespace lenssim
