#include "PSFMosaic.h"

#include <algorithm>
#include <cmath>

namespace lenssim
{
PlanarImage psfPlaneMosaic(const PixelPSFGrid& g, size_t plane, int gap)
{
  const int cw = g.width + gap, chh = g.height + gap;
  PlanarImage m(static_cast<int>(g.nh()) * cw + gap, static_cast<int>(g.nv()) * chh + gap, 1);
  std::fill(m.data.begin(), m.data.end(), 0.08f);
  for (size_t v = 0; v < g.nv(); ++v)
    for (size_t h = 0; h < g.nh(); ++h)
    {
      const size_t node = g.nodeIndex(h, v, plane);
      std::vector<float> lum(static_cast<size_t>(g.width) * g.height, 0.0f);
      const int C = g.psfs[node].channels;
      for (int c = 0; c < C; ++c)
        for (size_t i = 0; i < lum.size(); ++i)
          lum[i] += g.psf(node, c)[i] / C;
      const float peak = *std::max_element(lum.begin(), lum.end());
      // Highest vertical angle at the top, as in the visual field.
      const int y0 = gap + static_cast<int>(g.nv() - 1 - v) * chh, x0 = gap + static_cast<int>(h) * cw;
      for (int r = 0; r < g.height; ++r)
        for (int c = 0; c < g.width; ++c)
          m.at(0, y0 + r, x0 + c) = peak > 0 ? std::sqrt(lum[static_cast<size_t>(r) * g.width + c] / peak) : 0.0f;
    }
  return m;
}

std::array<InterpolationNode, 8> interpolationNodes(const PixelPSFGrid& g, const DisplayGeometry& display, int col,
  int row, float distanceM)
{
  const AxisWeight h = axisWeight(g.hAnglesDeg, std::atan(display.xTangent(col)) * 180 / M_PI);
  const AxisWeight v = axisWeight(g.vAnglesDeg, std::atan(display.yTangent(row)) * 180 / M_PI);
  const AxisWeight d = axisWeight(g.depths, depthCoordinate(g.depthAxis, distanceM));
  std::array<InterpolationNode, 8> out;
  int k = 0;
  for (int e = 0; e < 2; ++e)
    for (int b = 0; b < 2; ++b)
      for (int a = 0; a < 2; ++a, ++k)
      {
        InterpolationNode& n = out[k];
        // A weight of zero may sit on a corner past the axis's end: it
        // names the last node instead.
        n.h = std::min<size_t>(h.i0 + a, g.nh() - 1);
        n.v = std::min<size_t>(v.i0 + b, g.nv() - 1);
        n.d = std::min<size_t>(d.i0 + e, g.nd() - 1);
        n.node = g.nodeIndex(n.h, n.v, n.d);
        n.weight = double(a ? h.t : 1 - h.t) * (b ? v.t : 1 - v.t) * (e ? d.t : 1 - d.t);
      }
  return out;
}

PlanarImage interpolatedPSF(const PixelPSFGrid& g, const DisplayGeometry& display, int col, int row, float distanceM)
{
  PlanarImage out(g.width, g.height, g.channels);
  for (const InterpolationNode& n : interpolationNodes(g, display, col, row, distanceM))
  {
    if (n.weight == 0)
      continue;
    const float w = static_cast<float>(n.weight);
    for (int c = 0; c < g.channels; ++c)
      for (size_t i = 0; i < out.planeSize(); ++i)
        out.channel(c)[i] += w * g.psf(n.node, c)[i];
  }
  return out;
}
} // namespace lenssim
