#pragma once
// PSF preprocessing (paper section 4.2, formula (1); brief section 3): a lens
// model's PSFs, sampled at their own angular pitch, become pixel PSFs for a
// display, all on one common odd support centred on a pixel. Plain C++.
#include "DisplayGeometry.h"
#include "LensModel.h"

#include <vector>

namespace lenssim
{
enum class PSFScale
{
  Local,  // exact scale at each node: k / cos^2(h) across, k / cos^2(v) down
  Uniform // the paper's: the image centre's k at every node
};
const char* psfScaleName(PSFScale s);

struct PixelPSFOptions
{
  // Fraction of each PSF's energy that the common support may drop.
  double eps = 1e-4;
  PSFScale scale = PSFScale::Local;
};

// The grid's PSFs in pixels. Every PSF has the same odd size width x height,
// its centre at (width/2, height/2), each channel summing to 1.
struct PixelPSFGrid
{
  std::vector<double> hAnglesDeg, vAnglesDeg, depths;
  DepthAxis depthAxis = DepthAxis::DistanceM;
  int width = 0, height = 0, channels = 0;
  std::vector<PlanarImage> psfs;  // node index as in LensModel
  std::vector<double> scaleX;     // pixels per PSF sample, per node
  std::vector<double> scaleY;
  std::vector<double> energyKept; // least fraction over channels kept by the crop
  // Each node's own support within the common one (half-widths, pixels), at
  // the same eps: the direct method convolves a pixel only over the largest
  // support of the nodes that weigh on it. Empty: the common support.
  std::vector<int> nodeRadiusX, nodeRadiusY;
  double eps = 0;
  PSFScale scale = PSFScale::Local;

  size_t nh() const { return hAnglesDeg.size(); }
  size_t nv() const { return vAnglesDeg.size(); }
  size_t nd() const { return depths.size(); }
  size_t nodeCount() const { return psfs.size(); }
  size_t nodeIndex(size_t h, size_t v, size_t d) const { return (d * nv() + v) * nh() + h; }
  int radiusX() const { return width / 2; }
  int radiusY() const { return height / 2; }
  // Channel c of a node; a one-channel node serves every colour.
  const float* psf(size_t node, int c) const
  {
    const PlanarImage& p = psfs[node];
    return p.channel(c < p.channels ? c : 0);
  }
};

// Samples-to-pixels scales (kx, ky) of a node at angles (hDeg, vDeg) with
// angular pitch `pitchRad`.
void pixelScale(double pitchRad, double hDeg, double vDeg, const DisplayGeometry& display,
  PSFScale scale, double& kx, double& ky);

// Area-weighted resampling of one PSF by (kx, ky) pixels per sample. The
// result is odd-sized with the PSF's centre on its central pixel; each input
// sample's energy is spread over the pixels its cell overlaps, so energy is
// kept exactly. A scale within 1e-6 of 1 on an odd size copies that axis.
PlanarImage resamplePSF(const PlanarImage& psf, double kx, double ky);

// Half-widths (rx, ry) of the smallest centred window that drops at most eps
// of the energy of every channel: at most eps/2 in columns beyond rx and at
// most eps/2 in rows beyond ry.
void energySupport(const PlanarImage& psf, double eps, int& rx, int& ry);

// The whole preprocessing: resample, crop or pad to one common support,
// renormalise. Throws LensError for an invalid display.
PixelPSFGrid makePixelPSFs(const LensModel& lens, const DisplayGeometry& display,
  const PixelPSFOptions& options = {});

} // namespace lenssim
