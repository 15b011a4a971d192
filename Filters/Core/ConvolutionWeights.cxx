#include "ConvolutionWeights.h"

#include <algorithm>
#include <cmath>

namespace lenssim
{
AxisWeight axisWeight(const std::vector<double>& nodes, double x)
{
  AxisWeight a;
  const int n = static_cast<int>(nodes.size());
  if (n == 1)
  {
    a.clamped = x != nodes[0];
    return a;
  }
  if (!(x > nodes.front())) // below, at the first node, or NaN
  {
    a.clamped = x < nodes.front();
    return a;
  }
  if (x >= nodes.back())
  {
    a.i0 = n - 1;
    a.clamped = x > nodes.back();
    return a;
  }
  const int i = static_cast<int>(std::upper_bound(nodes.begin(), nodes.end(), x) - nodes.begin()) - 1;
  a.i0 = i;
  a.t = static_cast<float>((x - nodes[i]) / (nodes[i + 1] - nodes[i]));
  if (a.t >= 1.0f) // rounding right below the next node
  {
    a.i0 = i + 1;
    a.t = 0.0f;
  }
  return a;
}

double depthCoordinate(DepthAxis axis, float d)
{
  if (axis == DepthAxis::DistanceM)
    return d; // +inf clamps to the farthest plane
  return std::isinf(d) ? 0.0 : 1.0 / static_cast<double>(d);
}

FrameWeights frameWeights(const GridAxes& g, const DisplayGeometry& display, const PlanarImage& depth, int ox, int oy,
  bool bands)
{
  const int W = depth.width, H = depth.height;
  FrameWeights fw;
  fw.W = W;
  fw.H = H;
  fw.nh = static_cast<int>(g.hAnglesDeg.size());
  fw.nv = static_cast<int>(g.vAnglesDeg.size());
  fw.col.resize(W);
  fw.row.resize(H);
  fw.depth.resize(static_cast<size_t>(W) * H);
  std::vector<char> colClamped(W), rowClamped(H);
  for (int c = 0; c < W; ++c)
  {
    fw.col[c] = axisWeight(g.hAnglesDeg, std::atan(display.xTangent(ox + c)) * 180 / M_PI);
    colClamped[c] = fw.col[c].clamped;
  }
  for (int r = 0; r < H; ++r)
  {
    fw.row[r] = axisWeight(g.vAnglesDeg, std::atan(display.yTangent(oy + r)) * 180 / M_PI);
    rowClamped[r] = fw.row[r].clamped;
  }
  fw.planeUsed.assign(g.depths.size(), 0);
  std::vector<char>& planeUsed = fw.planeUsed;
  size_t& angleClamped = fw.angleClamped;
  size_t& depthClamped = fw.depthClamped;
  if (bands)
    fw.band.resize(static_cast<size_t>(W) * H);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c)
    {
      const double z = depthCoordinate(g.depthAxis, depth.at(0, r, c));
      AxisWeight& a = fw.depth[static_cast<size_t>(r) * W + c];
      a = axisWeight(g.depths, z);
      depthClamped += a.clamped;
      angleClamped += colClamped[c] || rowClamped[r];
      planeUsed[a.i0] = 1;
      if (a.t > 0)
        planeUsed[a.i0 + 1] = 1;
      if (bands)
        fw.band[static_cast<size_t>(r) * W + c] =
          static_cast<uint8_t>(std::upper_bound(g.depths.begin(), g.depths.end(), z) - g.depths.begin());
    }
  return fw;
}
} // namespace lenssim
