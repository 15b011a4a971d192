#pragma once
// Energy moments of a PSF picture, in samples, about the geometric centre.
#include "ImageFile.h"
#include "LensModel.h"

namespace lenssim
{
struct PSFMoments
{
  double sum = 0;
  double centroidX = 0; // samples right of the geometric centre
  double centroidY = 0; // samples below the geometric centre (picture rows)
  double rmsRadius = 0; // energy-weighted RMS distance from the centroid
  double varianceX = 0, varianceY = 0;
};

PSFMoments psfMoments(const PlanarImage& psf, int channel);

// The share of a lens's nodes whose PSF RMS radius (first channel, as an
// angle) is under `angleRad`: with half a display pixel's angle, the blur a
// display cannot show (paper, section 2).
double shareOfNodesSharperThan(const LensModel& lens, double angleRad);
} // namespace lenssim
