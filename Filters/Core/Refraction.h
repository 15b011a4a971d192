#pragma once
// Sphero-cylinders, power matrices and the eye (brief sections 4 and 5).
// A power matrix P (diopters) acts on pupil or lens positions in the wearer's
// frame: the wavefront of a focus error is W = x^T E x / 2, and a cylinder C
// with axis a (the meridian without cylinder power) is C n n^T with
// n = (-sin a, cos a).
#include <glm/glm.hpp>

#include <string>

namespace lenssim
{
struct SphereCylinder
{
  double sphere = 0;   // D
  double cylinder = 0; // D
  double axisDeg = 0;  // degrees, in the frame it was given in
};

// Parses "S,C,AXIS" (e.g. "-2.5,-0.75,180"); throws LensError naming `what`.
SphereCylinder parseSphereCylinder(const std::string& text, const std::string& what);
// TABO axis (examiner's view) to the wearer's frame: a -> 180 - a, 90 and
// 180 unchanged.
double taboToWearerAxis(double axisDeg);

// Power matrix of a sphero-cylinder whose axis is in the wearer's frame.
glm::dmat2 powerMatrix(const SphereCylinder& rx);
// Plus-cylinder form of a symmetric power matrix (axis in the wearer's frame,
// [0, 180)).
SphereCylinder plusCylinder(const glm::dmat2& p);
inline double sphericalEquivalent(const glm::dmat2& p)
{
  return 0.5 * (p[0][0] + p[1][1]);
}

// Thibos' chromatic eye: the refraction (D) at a wavelength.
double chromaticRefraction(double wavelengthNm);
// Focus error shift at a wavelength relative to 550 nm: E(l) = E(550) + shift.
inline double chromaticFocusShift(double wavelengthNm)
{
  return -(chromaticRefraction(wavelengthNm) - chromaticRefraction(550.0));
}
// Hofstetter's mean amplitude of accommodation, floored at 0.
inline double accommodationAmplitude(double ageYears)
{
  const double a = 18.5 - 0.30 * ageYears;
  return a > 0 ? a : 0;
}
} // namespace lenssim
