#include "ConvolutionWeights.h"

#include "SimdKernels.h"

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
  int ox, int oy, bool bands, const RowBlocksFor& parallel, const std::function<void(int r0, int r1)>& alongside)
{
  const int W = depth.width, H = depth.height;
  fw.angleClamped = fw.depthClamped = fw.badDepths = 0;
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
    bool clamped = false;
    fw.col[c] = axisWeight(g.hAnglesDeg, std::atan(display.xTangent(ox + c)) * 180 / M_PI, &clamped);
    colClamped[c] = clamped;
  }
  for (int r = 0; r < H; ++r)
  {
    bool clamped = false;
    fw.row[r] = axisWeight(g.vAnglesDeg, std::atan(display.yTangent(oy + r)) * 180 / M_PI, &clamped);
    rowClamped[r] = clamped;
  }
  // Per pixel: its depth's weights, in blocks of rows that may run in
  // parallel; the counts and the planes used are summed per block (integers
  // and flags: the same whatever the schedule).
  const size_t nd = g.depths.size();
  fw.planeUsed.assign(nd, 0);
  if (bands)
    fw.band.resize(static_cast<size_t>(W) * H);
  else
    fw.band.clear();
  size_t clampedCols = 0;
  for (int c = 0; c < W; ++c)
    clampedCols += colClamped[c] != 0;
  std::mutex merge;
  constexpr int kRows = kWeightBlockRows;
  const size_t blocks = static_cast<size_t>((H + kRows - 1) / kRows);
  const bool vergence = g.depthAxis == DepthAxis::VergenceD;
  const double* nodes = g.depths.data();
  const int n = static_cast<int>(nd);
  const std::function<void(size_t)> block = [&](size_t b) {
    // axisWeight and depthCoordinate a row at a time, to the same bits
    // (depthWeightsRow, SimdKernels.h; TestConvolutionWeights): a call and
    // a binary search per pixel took four times as long as the row written
    // out (12 against 3 ns a pixel at 1024 x 1024 here), and that in turn
    // twice as long as the row in vectors.
    uint64_t planeBits = 0;
    size_t angleClamped = 0, depthClamped = 0, badDepths = 0;
    for (int r = static_cast<int>(b) * kRows; r < std::min(H, static_cast<int>(b + 1) * kRows); ++r)
    {
      const float* depthRow = depth.channel(0) + static_cast<size_t>(r) * W;
      AxisWeight* out = fw.depth.data() + static_cast<size_t>(r) * W;
      // In the pass that reads the row anyway: a pass of its own over the
      // frame, on the calling thread, had cost 0.1 to 0.4 ms a frame at
      // 1024 x 1024.
      badDepths += static_cast<size_t>(badDepthCount(depthRow, W));
      angleClamped += rowClamped[r] ? static_cast<size_t>(W) : clampedCols;
      depthWeightsRow(depthRow, static_cast<size_t>(W), nodes, n, vergence, &out->i0, &out->t,
        sizeof(AxisWeight) / sizeof(int32_t), &planeBits, &depthClamped);
      if (bands)
        for (int c = 0; c < W; ++c)
          fw.band[static_cast<size_t>(r) * W + c] = static_cast<uint8_t>(
            std::upper_bound(g.depths.begin(), g.depths.end(), depthCoordinate(g.depthAxis, depthRow[c])) -
            g.depths.begin());
    }
    std::vector<char> planeUsed(nd, 0);
    if (nd > 64)
      for (int r = static_cast<int>(b) * kRows; r < std::min(H, static_cast<int>(b + 1) * kRows); ++r)
        for (int c = 0; c < W; ++c)
        {
          const AxisWeight& a = fw.depth[static_cast<size_t>(r) * W + c];
          planeUsed[a.i0] = 1;
          if (a.t > 0)
            planeUsed[a.i0 + 1] = 1;
        }
    else
      for (size_t k = 0; k < nd; ++k)
        planeUsed[k] = (planeBits >> k & 1) != 0;
    if (alongside)
      alongside(static_cast<int>(b) * kRows, std::min(H, static_cast<int>(b + 1) * kRows));
    std::lock_guard<std::mutex> lock(merge);
    fw.angleClamped += angleClamped;
    fw.depthClamped += depthClamped;
    fw.badDepths += badDepths;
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
