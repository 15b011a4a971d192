#include "DisplayGeometry.h"

#include "LensError.h"

#include <string>

namespace lenssim
{
void validateDisplay(const DisplayGeometry& d)
{
  // 65536 pixels a side is far beyond any display; beyond it the sizes are
  // typing errors and would only exhaust memory.
  if (d.width < 1 || d.width > 65536)
  {
    throw LensError("display width " + std::to_string(d.width) + " px: expected 1 to 65536");
  }
  if (d.height < 0 || d.height > 65536)
  {
    throw LensError("display height " + std::to_string(d.height) + " px: expected 1 to 65536");
  }
  if (!(d.fovHDeg > 0.0 && d.fovHDeg < 180.0))
  {
    throw LensError("horizontal field of view " + messageNumber(d.fovHDeg) +
      " deg: expected strictly between 0 and 180");
  }
}

double calibratedFovHDeg(double w, double d)
{
  return 2 * std::atan(w / (2 * d)) * 180 / M_PI;
}

double viewingDistanceMm(double w, double fovHDeg)
{
  return w / (2 * std::tan(fovHDeg * M_PI / 360));
}
} // namespace lenssim
