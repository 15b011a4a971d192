#pragma once
// Optics shared by the core's tests (needs LensSimCore; LensIO's tests use TestLenses.h).
#include "Distortion.h"
#include "LensDesign.h"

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

// The default progressive design on a 1 mm surface grid, as worn, on a
// distance prescription of `sphereD` diopters (the deviation holds a
// pointer to its design: they live together).
struct ProgressiveLens
{
  explicit ProgressiveLens(double sphereD = 0)
    : dev([this, sphereD] {
      LensDeviation::Options o;
      o.fittingCrossYMm = params.fittingCrossYMm;
      o.prescription = glm::dmat2(sphereD);
      o.design = &design;
      return o;
    }())
  {
  }
  ProgressiveParams params = [] {
    ProgressiveParams p;
    p.spacingMm = 1.0;
    return p;
  }();
  ProgressiveDesign design{ params };
  LensDeviation dev;
};
} // namespace lenssim::test
