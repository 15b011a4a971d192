#include "DepthBuffer.h"

#include "LensError.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace lenssim
{
double zBufferToViewZ(double d, const ClippingRange& c, bool parallel)
{
  if (d >= 1.0)
    return std::numeric_limits<double>::infinity();
  if (parallel)
    return c.nearM + d * (c.farM - c.nearM);
  return c.nearM * c.farM / (c.farM - d * (c.farM - c.nearM));
}

PlanarImage zBufferToDistance(
  const PlanarImage& zb, const DisplayGeometry& display, const ClippingRange& clip, bool parallel)
{
  if (!(clip.nearM > 0 && clip.farM > clip.nearM && std::isfinite(clip.farM)))
    throw LensError("clipping range (" + messageNumber(clip.nearM) + ", " + messageNumber(clip.farM) +
      ") m: expected 0 < near < far");
  PlanarImage out;
  out.reshape(zb.width, zb.height, 1); // every sample written below
  const double pixel = display.pixelTangent();
  // Rows in parallel, each column's tangent once (the same arithmetic, so
  // the same bits: a frame's depth was one thread's 5 ms at 1024 x 1024).
  std::vector<double> xts(static_cast<size_t>(zb.width));
  for (int c = 0; c < zb.width; ++c)
    xts[c] = display.xTangent(c, pixel);
  tbb::parallel_for(tbb::blocked_range<int>(0, zb.height), [&](const tbb::blocked_range<int>& rows) {
    for (int r = rows.begin(); r < rows.end(); ++r)
    {
      const double yt = display.yTangent(r, pixel);
      const float* in = zb.channel(0) + static_cast<size_t>(r) * zb.width;
      float* dst = out.channel(0) + static_cast<size_t>(r) * zb.width;
      for (int c = 0; c < zb.width; ++c)
      {
        const double xt = xts[c];
        const double z = zBufferToViewZ(in[c], clip, parallel);
        dst[c] = static_cast<float>(parallel ? z : z * std::sqrt(1 + xt * xt + yt * yt));
      }
    }
  });
  return out;
}

namespace
{
// The planes in distance order (near to far), sorted once for a whole
// picture rather than for every pixel.
struct BandPlanes
{
  std::vector<double> planes;
  BandPlanes(const std::vector<double>& depths, bool vergenceAxis)
  {
    for (double d : depths)
      planes.push_back(vergenceAxis ? (d > 0 ? 1.0 / d : std::numeric_limits<double>::infinity()) : d);
    std::sort(planes.begin(), planes.end());
  }
  int band(double distanceM) const
  {
    return static_cast<int>(std::upper_bound(planes.begin(), planes.end(), distanceM) - planes.begin()) -
      (distanceM >= planes.back() && std::isinf(planes.back()) ? 1 : 0);
  }
};
} // namespace

int depthBand(double distanceM, const std::vector<double>& depths, bool vergenceAxis)
{
  return BandPlanes(depths, vergenceAxis).band(distanceM);
}

void depthBandColor(int band, int bands, double rgb[3])
{
  if (band <= 0)
  {
    rgb[0] = 0.15;
    rgb[1] = 0.3;
    rgb[2] = 1.0; // nearer than the nearest plane: blue
    return;
  }
  if (band >= bands - 1)
  {
    rgb[0] = 1.0;
    rgb[1] = 0.15;
    rgb[2] = 0.1; // beyond the farthest: red
    return;
  }
  // Between planes: hues from cyan through green to yellow, alternating
  // light and dark so that neighbouring bands stay apart.
  const double t = bands > 3 ? (band - 1.0) / (bands - 3.0) : 0.5;
  const double shade = (band % 2) ? 1.0 : 0.62;
  rgb[0] = shade * (0.05 + 0.9 * t);
  rgb[1] = shade * 0.9;
  rgb[2] = shade * (0.85 - 0.8 * t);
}

namespace
{
// Each band's share of n pixels from its count (whole numbers in doubles:
// exact), for depthBandShares and depthBandOverlay alike.
void countsToShares(std::vector<double>& counts, size_t n)
{
  for (double& s : counts)
    s = n ? s / n : 0;
}
} // namespace

std::vector<double> depthBandShares(const PlanarImage& depth, const std::vector<double>& depths, bool vergenceAxis)
{
  std::vector<double> shares(depths.size() + 1, 0.0);
  const size_t n = depth.planeSize();
  const BandPlanes planes(depths, vergenceAxis);
  for (size_t i = 0; i < n; ++i)
  {
    const double d = depth.data[i];
    shares[static_cast<size_t>(planes.band(std::isnan(d) ? INFINITY : d))] += 1;
  }
  countsToShares(shares, n);
  return shares;
}

PlanarImage depthBandOverlay(const PlanarImage& depth, const PlanarImage& scene, const std::vector<double>& depths,
  bool vergenceAxis, std::vector<double>* shares)
{
  const int bands = static_cast<int>(depths.size()) + 1;
  std::vector<int> band(depth.planeSize());
  const BandPlanes planes(depths, vergenceAxis);
  // Each band's colour once; rows in parallel (the view draws this every
  // frame).
  std::vector<std::array<double, 3>> colours(static_cast<size_t>(bands));
  for (int b = 0; b < bands; ++b)
    depthBandColor(b, bands, colours[static_cast<size_t>(b)].data());
  const tbb::blocked_range<int> rows(0, depth.height);
  tbb::parallel_for(rows, [&](const tbb::blocked_range<int>& rs) {
    for (size_t i = static_cast<size_t>(rs.begin()) * depth.width; i < static_cast<size_t>(rs.end()) * depth.width; ++i)
    {
      const double d = depth.data[i];
      band[i] = planes.band(std::isnan(d) ? INFINITY : d);
    }
  });
  if (shares)
  {
    shares->assign(static_cast<size_t>(bands), 0.0);
    for (int b : band)
      (*shares)[static_cast<size_t>(b)] += 1;
    countsToShares(*shares, band.size());
  }
  PlanarImage out(depth.width, depth.height, 3);
  const bool sameSize = scene.width == depth.width && scene.height == depth.height && scene.channels >= 1;
  tbb::parallel_for(rows, [&](const tbb::blocked_range<int>& rs) {
    for (int r = rs.begin(); r < rs.end(); ++r)
      for (int c = 0; c < depth.width; ++c)
      {
        const size_t i = static_cast<size_t>(r) * depth.width + c;
        const bool border = (c + 1 < depth.width && band[i + 1] != band[i]) ||
          (r + 1 < depth.height && band[i + depth.width] != band[i]);
        const std::array<double, 3>& rgb = colours[static_cast<size_t>(std::clamp(band[i], 0, bands - 1))];
        double lum = 0.75;
        if (sameSize)
          lum = scene.channels >= 3
            ? 0.2126 * scene.at(0, r, c) + 0.7152 * scene.at(1, r, c) + 0.0722 * scene.at(2, r, c)
            : scene.at(0, r, c);
        const double f = border ? 0.08 : 0.3 + 0.7 * std::clamp(lum, 0.0, 1.0);
        for (int k = 0; k < 3; ++k)
          out.at(k, r, c) = static_cast<float>(border ? f : rgb[k] * f);
      }
  });
  return out;
}
} // namespace lenssim
