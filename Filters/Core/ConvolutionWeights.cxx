#include "ConvolutionWeights.h"

#include <algorithm>
#include <cmath>
#include <mutex>

namespace lenssim
{
double depthCoordinate(DepthAxis axis, float d)
{
  if (axis == DepthAxis::DistanceM)
    return d; // +inf clamps to the farthest plane
  return std::isinf(d) ? 0.0 : 1.0 / static_cast<double>(d);
}

FrameWeights frameWeights(const GridAxes& g, const DisplayGeometry& display, const PlanarImage& depth, int ox, int oy,
  bool bands, const RowBlocksFor& parallel)
{
  FrameWeights fw;
  frameWeightsInto(fw, g, display, depth, ox, oy, bands, parallel);
  return fw;
}

void frameWeightsInto(FrameWeights& fw, const GridAxes& g, const DisplayGeometry& display, const PlanarImage& depth,
  int ox, int oy, bool bands, const RowBlocksFor& parallel)
{
  const int W = depth.width, H = depth.height;
  fw.angleClamped = fw.depthClamped = 0;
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
  // Per pixel: its depth's weights (a search and a division each), in
  // blocks of rows that may run in parallel; the counts and the planes used
  // are summed per block (integers and flags: the same whatever the
  // schedule).
  const size_t nd = g.depths.size();
  fw.planeUsed.assign(nd, 0);
  if (bands)
    fw.band.resize(static_cast<size_t>(W) * H);
  else
    fw.band.clear();
  std::mutex merge;
  constexpr int kRows = 16;
  const size_t blocks = static_cast<size_t>((H + kRows - 1) / kRows);
  const std::function<void(size_t)> block = [&](size_t b) {
    std::vector<char> planeUsed(nd, 0);
    size_t angleClamped = 0, depthClamped = 0;
    for (int r = static_cast<int>(b) * kRows; r < std::min(H, static_cast<int>(b + 1) * kRows); ++r)
    {
      const float* depthRow = depth.channel(0) + static_cast<size_t>(r) * W;
      for (int c = 0; c < W; ++c)
      {
        const double z = depthCoordinate(g.depthAxis, depthRow[c]);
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
    }
    std::lock_guard<std::mutex> lock(merge);
    fw.angleClamped += angleClamped;
    fw.depthClamped += depthClamped;
    for (size_t k = 0; k < nd; ++k)
      fw.planeUsed[k] |= planeUsed[k];
  };
  if (parallel)
    parallel(blocks, block);
  else
    for (size_t b = 0; b < blocks; ++b)
      block(b);
}
} // namespace lenssim
