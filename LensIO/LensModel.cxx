#include "LensModel.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

namespace lenssim
{
namespace
{
constexpr double kArcminToRad = M_PI / (180.0 * 60.0);
}

const char* depthAxisName(DepthAxis axis)
{
  return axis == DepthAxis::DistanceM ? "distance_m" : "vergence_D";
}

int LensModel::channels() const
{
  int c = 0;
  for (const auto& p : psfs)
  {
    c = std::max(c, p.channels);
  }
  return c;
}

double LensModel::samplePitchRad(size_t node) const
{
  if (psfPitchArcmin)
  {
    return *psfPitchArcmin * kArcminToRad;
  }
  const PSFImage& psf = psfs.at(node);
  // Formula (1) of the paper: an image x mm wide seen from d mm spans x/d in
  // tangent units, which is the angle in radians at the image centre.
  const double spacingMm = psf.spacingMm ? *psf.spacingMm : psfExtentMm.value() / psf.width;
  return spacingMm / projectionDistanceMm.value();
}

std::string LensModel::describeNode(size_t node) const
{
  size_t h, v, d;
  nodeCoords(node, h, v, d);
  std::ostringstream s;
  s << "node h=" << h << " v=" << v << " d=" << d;
  if (node < files.size() && !files[node].empty())
  {
    s << " (" << files[node] << ")";
  }
  return s.str();
}

} // namespace lenssim

#include "LensError.h"

namespace lenssim
{
void checkAndNormalisePSF(PSFImage& psf, const std::string& where)
{
  if (psf.width <= 0 || psf.height <= 0 || (psf.channels != 1 && psf.channels != 3))
  {
    throw LensError(where + ": field 'file': expected a PSF image with 1 or 3 channels, found " +
      std::to_string(psf.width) + " x " + std::to_string(psf.height) + " with " +
      std::to_string(psf.channels) + " channels");
  }
  const char* names[] = { "R", "G", "B" };
  for (int c = 0; c < psf.channels; ++c)
  {
    const std::string chan = psf.channels == 1 ? std::string() : std::string(" channel ") + names[c];
    float* p = psf.channel(c);
    const size_t n = psf.planeSize();
    double peak = 0.0;
    for (size_t i = 0; i < n; ++i)
    {
      if (!std::isfinite(p[i]))
      {
        throw LensError(where + ": field 'file':" + chan + " sample (row " +
          std::to_string(i / psf.width) + ", col " + std::to_string(i % psf.width) +
          ") is not finite; PSF samples must be finite numbers");
      }
      peak = std::max(peak, static_cast<double>(p[i]));
    }
    // Round-off in the tool that made the PSF leaves tiny negative values;
    // anything beyond 1e-6 of the peak is a real error in the data.
    const double tolerance = 1e-6 * peak;
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i)
    {
      if (p[i] < 0.0f)
      {
        if (-p[i] > tolerance)
        {
          throw LensError(where + ": field 'file':" + chan + " sample (row " +
            std::to_string(i / psf.width) + ", col " + std::to_string(i % psf.width) + ") is " +
            std::to_string(p[i]) + ", more negative than 1e-6 of the peak (" + std::to_string(peak) +
            "); a PSF is an energy distribution");
        }
        p[i] = 0.0f;
      }
      sum += p[i];
    }
    if (!(sum > 0.0))
    {
      throw LensError(where + ": field 'file':" + chan +
        " sums to zero; a PSF must hold some energy");
    }
    // A sum already within float precision of 1 is left alone, so that
    // loading a saved model reproduces it exactly.
    if (std::abs(sum - 1.0) > 1e-6)
    {
      for (size_t i = 0; i < n; ++i)
      {
        p[i] = static_cast<float>(p[i] / sum);
      }
    }
  }
}
} // namespace lenssim
