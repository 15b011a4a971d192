#pragma once
// Pictures of a PSF grid for the PSF-slices view: the PSFs of one depth plane
// laid out by angle (as they sit in the visual field), and the interpolated
// PSF of one pixel. Plain C++.
#include "DepthDependentConvolution.h"

namespace lenssim
{
// nh x nv cells of (width + gap) px; each PSF scaled to its own peak so its
// shape shows (the picture is for eyes, not for numbers). One channel, the
// PSFs' first (or luminance for RGB).
PlanarImage psfPlaneMosaic(const PixelPSFGrid& grid, size_t plane, int gap = 2);
// The trilinear interpolation of the grid at a pixel (column, row) of a display,
// at a distance (m): what the gather applies there.
PlanarImage interpolatedPSF(const PixelPSFGrid& grid, const DisplayGeometry& display, int col, int row,
  float distanceM);
} // namespace lenssim
