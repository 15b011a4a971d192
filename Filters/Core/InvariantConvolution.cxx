#include "InvariantConvolution.h"

#include "FFTWPlans.h"
#include "LensError.h"
#include "SimdKernels.h"

#include <fftw3.h>

#include <algorithm>

namespace lenssim
{
namespace
{
struct Buffers
{
  float* real;
  fftwf_complex* spec;
  Buffers(size_t n, size_t nc)
    : real(fftwf_alloc_real(n)), spec(fftwf_alloc_complex(nc))
  {
  }
  ~Buffers()
  {
    fftwf_free(real);
    fftwf_free(spec);
  }
  Buffers(const Buffers&) = delete;
  Buffers& operator=(const Buffers&) = delete;
};
} // namespace

InvariantConvolution::InvariantConvolution(int width, int height, const float* psf, int psfWidth, int psfHeight)
  : mW(width), mH(height), mPW(psfWidth), mPH(psfHeight)
{
  if (width < 1 || height < 1 || psfWidth < 1 || psfHeight < 1 || psfWidth % 2 == 0 || psfHeight % 2 == 0)
    throw LensError("invariant convolution: a frame and an odd-sized PSF are needed");
  // Square, FFT-friendly, large enough that the PSF's spread never wraps.
  mN = fftFriendlySize(std::max(width + psfWidth, height + psfHeight));
  const size_t n = static_cast<size_t>(mN) * mN, nc = static_cast<size_t>(mN) * (mN / 2 + 1);
  Buffers b(n, nc);
  std::fill(b.real, b.real + n, 0.0f);
  // Centre at index 0, wrapped; scaled by 1 / N^2 for the unnormalised inverse.
  const float scale = 1.0f / (static_cast<float>(mN) * mN);
  for (int r = 0; r < psfHeight; ++r)
    for (int c = 0; c < psfWidth; ++c)
    {
      const int kr = (r - psfHeight / 2 + mN) % mN, kc = (c - psfWidth / 2 + mN) % mN;
      b.real[static_cast<size_t>(kr) * mN + kc] = psf[static_cast<size_t>(r) * psfWidth + c] * scale;
    }
  fftwf_execute_dft_r2c(fftwPlan(FFTKind::RealToComplex2D, mN, mN, true), b.real, b.spec);
  fftwPlan(FFTKind::ComplexToReal2D, mN, mN, true); // planned here, not in the first apply
  const auto* k = reinterpret_cast<const std::complex<float>*>(b.spec);
  mKernel.assign(k, k + nc);
}

PlanarImage InvariantConvolution::apply(const PlanarImage& in) const
{
  if (in.width != mW || in.height != mH)
    throw LensError("invariant convolution: the frame is not the size it was made for");
  const size_t n = static_cast<size_t>(mN) * mN, nc = static_cast<size_t>(mN) * (mN / 2 + 1);
  Buffers b(n, nc);
  const fftwf_plan forward = fftwPlan(FFTKind::RealToComplex2D, mN, mN, true);
  const fftwf_plan backward = fftwPlan(FFTKind::ComplexToReal2D, mN, mN, true);
  PlanarImage out(mW, mH, in.channels);
  for (int ch = 0; ch < in.channels; ++ch)
  {
    std::fill(b.real, b.real + n, 0.0f);
    for (int r = 0; r < mH; ++r)
      std::copy(in.channel(ch) + static_cast<size_t>(r) * mW, in.channel(ch) + static_cast<size_t>(r + 1) * mW,
        b.real + static_cast<size_t>(r) * mN);
    fftwf_execute_dft_r2c(forward, b.real, b.spec);
    float* s = reinterpret_cast<float*>(b.spec);
    complexMultiply(s, reinterpret_cast<const float*>(mKernel.data()), s, nc, false);
    fftwf_execute_dft_c2r(backward, b.spec, b.real);
    for (int r = 0; r < mH; ++r)
      std::copy(b.real + static_cast<size_t>(r) * mN, b.real + static_cast<size_t>(r) * mN + mW,
        out.channel(ch) + static_cast<size_t>(r) * mW);
  }
  return out;
}

size_t widestNode(const PixelPSFGrid& g)
{
  size_t best = 0;
  long long area = -1;
  for (size_t k = 0; k < g.nodeCount(); ++k)
  {
    const long long rx = g.nodeRadiusX.size() == g.nodeCount() ? g.nodeRadiusX[k] : g.radiusX();
    const long long ry = g.nodeRadiusY.size() == g.nodeCount() ? g.nodeRadiusY[k] : g.radiusY();
    if ((2 * rx + 1) * (2 * ry + 1) > area)
    {
      area = (2 * rx + 1) * (2 * ry + 1);
      best = k;
    }
  }
  return best;
}
} // namespace lenssim
