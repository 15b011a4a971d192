#pragma once
// Optics shared by the core's tests (needs LensSimCore; LensIO's tests use TestLenses.h).
#include "Distortion.h"

namespace lenssim::test
{
// A thin spherical lens of F diopters at `leverMm` in front of the eye's
// centre of rotation, its optical centre on the primary gaze.
inline LensDeviation sphericalDeviation(double F, double leverMm = 25.5)
{
  LensDeviation::Options o;
  o.leverMm = leverMm;
  o.prescription = glm::dmat2(F);
  return LensDeviation(o);
}
} // namespace lenssim::test
