#pragma once
// A lens's own figures for studies (`lenssim sweep`, results.csv), read off
// its design and its deviation the way the maps of `make-lens --maps` are
// drawn: all within 20 mm of the prism reference point. Plain C++, no VTK.
#include "Distortion.h"
#include "LensDesign.h"

namespace lenssim
{
// NaN where the lens cannot say: a lens file has no design (no cylinder, no
// zones); a lens without deviation has no prism or magnification.
struct LensFigures
{
  double maxCylinderD = NAN;       // largest (unwanted) cylinder in the circle
  double farWidthMm = NAN;         // 0.5 D cylinder, 5 mm above the fitting cross
  double intermediateWidthMm = NAN; // at the steepest point of the corridor (progressive), 7 mm below the fitting cross (a measured map)
  double nearWidthMm = NAN;        // through the near reference point
  double maxPrismD = NAN;          // prism diopters, 100 |t' - t|
  double magnificationFar = NAN;   // mean of J's singular values at the far point
  double magnificationNear = NAN;  // at the near point
  double motionGainClearMax = NAN, motionGainPeripheryMax = NAN; // |J - I|
  double swimClearMax = NAN, swimPeripheryMax = NAN;             // |J - J(primary gaze)|
  // Where the far and near figures were read (lens mm).
  glm::dvec2 farPoint{ NAN }, nearPoint{ NAN };
};

// `design` and `deviation` may each be null. The far point is 5 mm above the
// fitting cross on x = 0; the near point is a progressive's near reference
// point, else 14 mm below the prism reference point on x = 0.
LensFigures lensFigures(const LensDesign* design, const DeviationModel* deviation, double radiusMm = 20.0);
} // namespace lenssim
