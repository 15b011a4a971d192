#pragma once
// The weights of the depth-dependent convolution (brief section 1): each
// pixel's PSF is the trilinear mix of the grid nodes around its direction
// and depth. Shared by every method (DirectConvolution.cxx,
// FFTConvolution.cxx); plain C++.
#include "DisplayGeometry.h"
#include "ImageFile.h"
#include "PixelPSF.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

namespace lenssim
{
// Clamped trilinear weights of pixels in the grid (brief section 1).
// Eight bytes: the weights stage writes one per pixel (8 MB at 1024 x 1024)
// and every method reads them back in several passes. Whether a coordinate
// lay outside the nodes is returned beside it (axisWeight's `clamped`) and
// counted by the weights stage, not stored per pixel: a flag here made it
// 12 bytes, a third more memory moved by every pass, for a value only the
// counts need.
struct AxisWeight
{
  int i0 = 0;     // node index
  float t = 0.0f; // weight of node i0 + 1; 1 - t for node i0
};
// Inline: the weights call it for every pixel's depth. `clamped`, if given,
// is set to whether x lies outside the nodes (beyond the first or the last;
// off the node, for one node; NaN is not clamped).
inline AxisWeight axisWeight(const std::vector<double>& nodes, double x, bool* clamped = nullptr)
{
  AxisWeight a;
  bool outside = false;
  const int n = static_cast<int>(nodes.size());
  if (n == 1)
    outside = x != nodes[0];
  else if (!(x > nodes.front())) // below, at the first node, or NaN
    outside = x < nodes.front();
  else if (x >= nodes.back())
  {
    a.i0 = n - 1;
    outside = x > nodes.back();
  }
  else
  {
    const int i = static_cast<int>(std::upper_bound(nodes.begin(), nodes.end(), x) - nodes.begin()) - 1;
    a.i0 = i;
    a.t = static_cast<float>((x - nodes[i]) / (nodes[i + 1] - nodes[i]));
    if (a.t >= 1.0f) // rounding right below the next node
    {
      a.i0 = i + 1;
      a.t = 0.0f;
    }
  }
  if (clamped)
    *clamped = outside;
  return a;
}
// A pixel's depth coordinate on the grid's depth axis: metres, or diopters
// (1 / distance, 0 at infinity).
double depthCoordinate(DepthAxis axis, float distanceM);

// Up to 8 (node, weight) pairs of one pixel.
struct NodeWeights
{
  int count = 0;
  std::array<int, 8> node{};
  std::array<float, 8> weight{};
};

inline int clampi(int v, int lo, int hi)
{
  return v < lo ? lo : (v > hi ? hi : v);
}

// One frame's weights: separable angle weights per column and row, depth
// weights per pixel (and the depth band of each pixel for layered), with
// what the frame clamped and which depth planes it used.
struct FrameWeights
{
  int W = 0, H = 0, nh = 1, nv = 1;
  std::vector<AxisWeight> col, row, depth;
  std::vector<uint8_t> band; // layered: depth band per pixel

  void expand(int c, int r, NodeWeights& out) const
  {
    c = clampi(c, 0, W - 1);
    r = clampi(r, 0, H - 1);
    const AxisWeight& h = col[c];
    const AxisWeight& v = row[r];
    const AxisWeight& d = depth[static_cast<size_t>(r) * W + c];
    out.count = 0;
    for (int e = 0; e < 2; ++e)
    {
      const float wd = e ? d.t : 1.0f - d.t;
      if (wd == 0.0f)
        continue;
      for (int b = 0; b < 2; ++b)
      {
        const float wv = b ? v.t : 1.0f - v.t;
        if (wv == 0.0f)
          continue;
        for (int a = 0; a < 2; ++a)
        {
          const float wh = a ? h.t : 1.0f - h.t;
          if (wh == 0.0f)
            continue;
          out.node[out.count] = ((d.i0 + e) * nv + (v.i0 + b)) * nh + (h.i0 + a);
          out.weight[out.count] = wh * wv * wd;
          ++out.count;
        }
      }
    }
  }

  size_t angleClamped = 0, depthClamped = 0; // pixels outside the grid's angles, depths
  std::vector<char> planeUsed;               // per depth plane
  // Pixels whose depth is not a depth (NaN, 0 or negative), counted in the
  // same pass: their weights are clamped, and the engine, finding any,
  // names the first (validateDepth) instead of blurring.
  size_t badDepths = 0;
};

// How many of a row's n depths are not depths (NaN, 0 or negative: !(d >
// 0) holds for NaN too), counted without a branch so that the compiler
// keeps it in vectors: the weights' pass (FrameWeights::badDepths) and
// validateDepth, which names the first.
inline int badDepthCount(const float* row, int n)
{
  int bad = 0;
  for (int c = 0; c < n; ++c)
    bad += !(row[c] > 0.0f);
  return bad;
}

// The axes of a grid (a PixelPSFGrid's or a LensModel's): nodes are
// numbered ((d nv + v) nh + h), as both number them.
struct GridAxes
{
  const std::vector<double>& hAnglesDeg;
  const std::vector<double>& vAnglesDeg;
  const std::vector<double>& depths;
  DepthAxis depthAxis;
};

// Runs body(i) for every i < n, in parallel or not (the caller's threads).
using RowBlocksFor = std::function<void(size_t n, const std::function<void(size_t)>& body)>;

// The weights of a region (W x H pixels from (ox, oy)) of the display; the
// per-pixel depth weights in blocks of rows through `parallel` if given.
FrameWeights frameWeights(const GridAxes& g, const DisplayGeometry& display, const PlanarImage& depth, int ox, int oy,
  bool bands, const RowBlocksFor& parallel = {});
// The rows of a block of the per-pixel pass (the last block may be shorter).
constexpr int kWeightBlockRows = 16;
// The same into `fw`, reusing its arrays: a frame of the size of the last
// one writes them in place instead of allocating and zeroing them first (the
// per-pixel depth weights are 8 MB at 1024 x 1024). `alongside(r0, r1)`, if
// given, runs after the weights of each block of rows [r0, r1), on the
// same thread: other work over the same rows of the frame, in the same
// parallel pass (adaptive's colour ranges).
void frameWeightsInto(FrameWeights& fw, const GridAxes& g, const DisplayGeometry& display, const PlanarImage& depth,
  int ox, int oy, bool bands, const RowBlocksFor& parallel = {},
  const std::function<void(int r0, int r1)>& alongside = {});
inline FrameWeights frameWeights(const PixelPSFGrid& g, const DisplayGeometry& display, const PlanarImage& depth,
  int ox, int oy, bool bands, const RowBlocksFor& parallel = {})
{
  return frameWeights(
    GridAxes{ g.hAnglesDeg, g.vAnglesDeg, g.depths, g.depthAxis }, display, depth, ox, oy, bands, parallel);
}
} // namespace lenssim
