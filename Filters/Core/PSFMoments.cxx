#include "PSFMoments.h"

#include <cmath>

namespace lenssim
{
PSFMoments psfMoments(const PlanarImage& psf, int channel)
{
  PSFMoments m;
  const double cx = (psf.width - 1) / 2.0, cy = (psf.height - 1) / 2.0;
  double sx = 0, sy = 0, sxx = 0, syy = 0;
  for (int r = 0; r < psf.height; ++r)
  {
    for (int c = 0; c < psf.width; ++c)
    {
      const double p = psf.at(channel, r, c);
      const double x = c - cx, y = r - cy;
      m.sum += p;
      sx += p * x;
      sy += p * y;
      sxx += p * x * x;
      syy += p * y * y;
    }
  }
  if (m.sum > 0)
  {
    m.centroidX = sx / m.sum;
    m.centroidY = sy / m.sum;
    m.varianceX = sxx / m.sum - m.centroidX * m.centroidX;
    m.varianceY = syy / m.sum - m.centroidY * m.centroidY;
    m.rmsRadius = std::sqrt(std::max(0.0, m.varianceX + m.varianceY));
  }
  return m;
}

double shareOfNodesSharperThan(const LensModel& lens, double angleRad)
{
  if (lens.psfs.empty())
    return 0;
  size_t sharp = 0;
  for (size_t i = 0; i < lens.psfs.size(); ++i)
    if (psfMoments(lens.psfs[i], 0).rmsRadius * lens.samplePitchRad(i) < angleRad)
      ++sharp;
  return static_cast<double>(sharp) / lens.psfs.size();
}
} // namespace lenssim
