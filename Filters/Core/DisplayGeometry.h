#pragma once
// Screen angles (Documentation/Conventions.md): an image W pixels wide with a
// horizontal field of view F has square pixels of p = 2 tan(F/2) / W tangent
// units and its principal point at the image centre.
#include <cmath>

namespace lenssim
{
struct DisplayGeometry
{
  int width = 0;      // pixels
  int height = 0;     // pixels (0 where only the width matters)
  double fovHDeg = 0; // full horizontal field of view, strictly between 0 and 180

  double pixelTangent() const { return 2.0 * std::tan(fovHDeg * M_PI / 360.0) / width; }
  // Tangent coordinates of pixel centre (col, row), row 0 at the top.
  double xTangent(double col) const { return xTangent(col, pixelTangent()); }
  double yTangent(double row) const { return yTangent(row, pixelTangent()); }
  // The same for pixelTangent() computed once: loops over pixels pass it
  // (the same values, without two tan per pixel: a tenth of the warp).
  double xTangent(double col, double pixel) const { return (col + 0.5 - width / 2.0) * pixel; }
  double yTangent(double row, double pixel) const { return (height / 2.0 - (row + 0.5)) * pixel; }
};

// Throws LensError when width, height or field of view are out of range.
void validateDisplay(const DisplayGeometry& display);

// A calibrated display (paper, section 2, formula (1)): a picture shown W mm
// wide subtends at a viewer D mm away the horizontal angle 2 atan(W / 2D);
// rendered with that field of view it shows the wearer's angles.
double calibratedFovHDeg(double displayWidthMm, double viewingDistanceMm);
// Where to sit for a picture of field of view F shown W mm wide: W / (2 tan(F/2)).
double viewingDistanceMm(double displayWidthMm, double fovHDeg);
} // namespace lenssim
