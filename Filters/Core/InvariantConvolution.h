#pragma once
// One spatially invariant convolution of a whole frame with one PSF, by FFT:
// the cost floor any exact depth-dependent method pays, and the reference
// the engine's speed goals are stated against (Benchmarks.md). The frame is
// zero-padded (no wrap-around): out(x) = sum_u psf(u) in(x - u) over the
// frame, the PSF centred on its middle sample. Plain C++.
#include "ImageFile.h"
#include "PixelPSF.h"

#include <complex>
#include <vector>

namespace lenssim
{
class InvariantConvolution
{
public:
  // A frame of width x height; the PSF's spectrum is made here, once.
  InvariantConvolution(int width, int height, const float* psf, int psfWidth, int psfHeight);
  // Every channel of `in` (width x height) with the same PSF.
  PlanarImage apply(const PlanarImage& in) const;
  int transformSide() const { return mN; }

private:
  int mW, mH, mPW, mPH, mN;
  std::vector<std::complex<float>> mKernel;
};

// The node of the grid with the largest own support (its widest PSF): the
// one the invariant reference uses.
size_t widestNode(const PixelPSFGrid& g);
} // namespace lenssim
