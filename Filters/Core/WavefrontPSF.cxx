#include "WavefrontPSF.h"

#include "LensError.h"

#include "FFTWPlans.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>

namespace lenssim
{
namespace
{
struct Aberration
{
  const Wavefront& w;
  double radiusM;
  // Wavefront in metres at pupil position (x, y) metres.
  double value(double x, double y) const
  {
    const glm::dvec2 p(x, y);
    double v = 0.5 * glm::dot(p, w.focusError * p);
    if (!w.zernikeUm.empty())
    {
      const double rho = std::hypot(x, y) / radiusM, th = std::atan2(y, x);
      for (const auto& [j, c] : w.zernikeUm)
        v += c * 1e-6 * zernike(j, rho, th);
    }
    return v;
  }
  // Slope (rad) at (x, y).
  glm::dvec2 slope(double x, double y) const
  {
    glm::dvec2 g = w.focusError * glm::dvec2(x, y);
    for (const auto& [j, c] : w.zernikeUm)
    {
      double gx, gy;
      zernikeGradient(j, x / radiusM, y / radiusM, gx, gy);
      g += glm::dvec2(gx, gy) * (c * 1e-6 / radiusM);
    }
    return g;
  }
};
} // namespace

double geometricBlurDiameterRad(const Wavefront& w)
{
  const double R = w.pupilDiameterMm * 0.5e-3;
  Aberration ab{ w, R };
  double maxSlope = 0;
  const int n = 48;
  for (int iy = 0; iy <= n; ++iy)
  {
    for (int ix = 0; ix <= n; ++ix)
    {
      const double x = (2.0 * ix / n - 1) * R, y = (2.0 * iy / n - 1) * R;
      if (x * x + y * y > R * R * (1 + 1e-9))
        continue;
      maxSlope = std::max(maxSlope, glm::length(ab.slope(x, y)));
    }
  }
  for (int k = 0; k < 360; ++k)
  {
    const double t = k * M_PI / 180;
    maxSlope = std::max(maxSlope, glm::length(ab.slope(R * std::cos(t), R * std::sin(t))));
  }
  return 2 * maxSlope;
}

PlanarImage computePSF(const Wavefront& w, double wavelengthNm, const PSFSampling& s, PSFModel model,
  PSFComputation* details)
{
  if (!(s.pitchRad > 0) || s.width < 1 || s.height < 1 || s.width > 4096 || s.height > 4096)
  {
    throw LensError("PSF sampling: pitch must be positive and sizes 1 to 4096 samples");
  }
  if (!(w.pupilDiameterMm > 0) || !(wavelengthNm > 0))
  {
    throw LensError("PSF: pupil diameter and wavelength must be positive");
  }
  const double lambda = wavelengthNm * 1e-9, D = w.pupilDiameterMm * 1e-3, R = D / 2;
  const Aberration ab{ w, R };
  const double cx = (s.width - 1) / 2.0, cy = (s.height - 1) / 2.0;
  PlanarImage out(s.width, s.height, 1);

  if (model == PSFModel::Geometric)
  {
    // A regular grid of rays over the pupil; each lands in the cell of its
    // angle. 600 rays across keep the binning noise of a uniform disk well
    // under 1%.
    const int n = 600;
    for (int iy = 0; iy < n; ++iy)
    {
      for (int ix = 0; ix < n; ++ix)
      {
        const double x = ((ix + 0.5) / n * 2 - 1) * R, y = ((iy + 0.5) / n * 2 - 1) * R;
        if (x * x + y * y > R * R)
          continue;
        const glm::dvec2 t = ab.slope(x, y);
        const int col = static_cast<int>(std::floor(cx + t.x / s.pitchRad + 0.5));
        const int row = static_cast<int>(std::floor(cy - t.y / s.pitchRad + 0.5));
        if (col >= 0 && col < s.width && row >= 0 && row < s.height)
          out.at(0, row, col) += 1.0f;
      }
    }
    if (details)
      *details = { 1, 0, static_cast<double>(n) };
  }
  else
  {
    // Fine pitch a' = a / m resolves the intensity's band limit D / lambda
    // (a' <= lambda / (2 D)); m odd so that fine cells tile output cells.
    int m = std::max(1, static_cast<int>(std::ceil(2 * D * s.pitchRad / lambda - 1e-9)));
    if (m % 2 == 0)
      ++m;
    const double fine = s.pitchRad / m;
    const int wf = s.width * m, hf = s.height * m;
    // The transform's window must hold the output window plus the blur and
    // some diffraction spread, or light wraps around into the picture.
    const double blur = geometricBlurDiameterRad(w) / fine;
    const double spread = 8 * (lambda / D) / fine;
    const int N = fftFriendlySize(static_cast<int>(std::ceil(std::max(wf, hf) + blur + spread)));
    if (N > 8192)
    {
      throw LensError("PSF: the transform would need " + std::to_string(N) + "^2 samples; use a coarser "
        "--pitch-arcmin or a smaller --psf-size");
    }
    const double dx = lambda / (N * fine); // pupil sample spacing
    const bool shiftX = s.width % 2 == 0, shiftY = s.height % 2 == 0;
    fftwf_complex* buf = fftwf_alloc_complex(static_cast<size_t>(N) * N);
    std::unique_ptr<fftwf_complex, decltype(&fftwf_free)> guard(buf, &fftwf_free);
    const double k = 2 * M_PI / lambda;
    for (int iy = 0; iy < N; ++iy)
    {
      const int ny = iy < N / 2 ? iy : iy - N;
      const double y = ny * dx;
      for (int ix = 0; ix < N; ++ix)
      {
        const int nx = ix < N / 2 ? ix : ix - N;
        const double x = nx * dx;
        fftwf_complex& c = buf[static_cast<size_t>(iy) * N + ix];
        if (x * x + y * y > R * R)
        {
          c[0] = c[1] = 0;
          continue;
        }
        // A half-sample phase ramp moves the fine grid by half a fine sample
        // where the output size is even, so that the picture's geometric
        // centre (between samples) is the optical axis.
        const double phase = k * ab.value(x, y) - (shiftX ? M_PI * nx / N : 0) - (shiftY ? M_PI * ny / N : 0);
        c[0] = static_cast<float>(std::cos(phase));
        c[1] = static_cast<float>(std::sin(phase));
      }
    }
    // fftw_execute_dft with the cached plan's size; FFTW requires the same
    // alignment as at planning, which fftwf_alloc guarantees.
    fftwf_execute_dft(fftwPlan(FFTKind::Complex2DForward, N, false), buf, buf);
    // FFTW's first index is the slowest: buf[iy * N + ix], iy along y.
    auto intensity = [&](int ux, int uy) {
      const int ix = ((ux % N) + N) % N, iy = ((uy % N) + N) % N;
      const fftwf_complex& c = buf[static_cast<size_t>(iy) * N + ix];
      return static_cast<double>(c[0]) * c[0] + static_cast<double>(c[1]) * c[1];
    };
    for (int r = 0; r < s.height; ++r)
    {
      // Fine sample uy sits at angle (uy + sy) a' upwards; row r's cell spans
      // (cy - r +- 1/2) a.
      const int uy0 = shiftY ? static_cast<int>(std::lround((cy - r - 0.5) * m))
                             : static_cast<int>(std::lround((cy - r) * m)) - (m - 1) / 2;
      for (int c = 0; c < s.width; ++c)
      {
        const int ux0 = shiftX ? static_cast<int>(std::lround((c - cx - 0.5) * m))
                               : static_cast<int>(std::lround((c - cx) * m)) - (m - 1) / 2;
        double acc = 0;
        for (int a = 0; a < m; ++a)
          for (int b = 0; b < m; ++b)
            acc += intensity(ux0 + b, uy0 + a);
        out.at(0, r, c) = static_cast<float>(acc);
      }
    }
    if (details)
      *details = { m, N, D / dx };
  }
  double sum = 0;
  for (float v : out.data)
    sum += v;
  if (!(sum > 0))
  {
    throw LensError("PSF: no light lands inside the PSF window; it is far too small for this blur");
  }
  for (float& v : out.data)
    v = static_cast<float>(v / sum);
  return out;
}
} // namespace lenssim
