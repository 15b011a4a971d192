#pragma once
// Pictures of a PSF grid for the PSF-slices view: the PSFs of one depth plane
// laid out by angle (as they sit in the visual field), and the interpolated
// PSF of one pixel. Plain C++.
#include "DepthDependentConvolution.h"

#include <array>

namespace lenssim
{
// nh x nv cells of (width + gap) px; each PSF scaled to its own peak so its
// shape shows (the picture is for eyes, not for numbers). One channel, the
// PSFs' first (or luminance for RGB).
PlanarImage psfPlaneMosaic(const PixelPSFGrid& grid, size_t plane, int gap = 2);
// One of the eight grid nodes a pixel's PSF is interpolated from (the
// corners of the grid cell its direction and depth fall in), with its
// trilinear weight; on an axis of one node both corners are that node.
struct InterpolationNode
{
  size_t h = 0, v = 0, d = 0; // indices on the grid's axes
  size_t node = 0;            // nodeIndex(h, v, d)
  double weight = 0;
};
// The eight nodes and weights (they sum to one) for a pixel (column, row)
// of a display at a distance (m), as the gather uses them.
std::array<InterpolationNode, 8> interpolationNodes(const PixelPSFGrid& grid, const DisplayGeometry& display, int col,
  int row, float distanceM);
// The trilinear interpolation of the grid at a pixel (column, row) of a display,
// at a distance (m): what the gather applies there.
PlanarImage interpolatedPSF(const PixelPSFGrid& grid, const DisplayGeometry& display, int col, int row,
  float distanceM);
} // namespace lenssim
