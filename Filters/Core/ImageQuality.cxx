#include "ImageQuality.h"

#include "ConvolutionWeights.h"
#include "LensError.h"
#include "PSFMoments.h"

#include <cmath>
#include <limits>

namespace lenssim
{
namespace
{
// scipy.ndimage's "reflect" border: the edge sample repeats (d c b a | a b c d).
inline int reflect(int i, int n)
{
  if (n == 1)
    return 0;
  while (i < 0 || i >= n)
    i = i < 0 ? -i - 1 : 2 * n - i - 1;
  return i;
}

// Separable Gaussian filter in double precision.
std::vector<double> gaussianFilter(const std::vector<double>& in, int w, int h, const std::vector<double>& k)
{
  const int r = static_cast<int>(k.size() / 2);
  std::vector<double> tmp(in.size()), out(in.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
    {
      double s = 0;
      for (int i = -r; i <= r; ++i)
        s += k[static_cast<size_t>(i + r)] * in[static_cast<size_t>(y) * w + reflect(x + i, w)];
      tmp[static_cast<size_t>(y) * w + x] = s;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
    {
      double s = 0;
      for (int i = -r; i <= r; ++i)
        s += k[static_cast<size_t>(i + r)] * tmp[static_cast<size_t>(reflect(y + i, h)) * w + x];
      out[static_cast<size_t>(y) * w + x] = s;
    }
  return out;
}
} // namespace

PlanarImage luma(const PlanarImage& srgb)
{
  if (srgb.channels == 1)
    return srgb;
  if (srgb.channels < 3)
    throw LensError("luma: expected 1 or 3 channels, got " + std::to_string(srgb.channels));
  PlanarImage y(srgb.width, srgb.height, 1);
  const float *r = srgb.channel(0), *g = srgb.channel(1), *b = srgb.channel(2);
  for (size_t i = 0; i < y.planeSize(); ++i)
    y.data[i] = static_cast<float>(0.2125 * r[i] + 0.7154 * g[i] + 0.0721 * b[i]);
  return y;
}

SSIMResult structuralSimilarity(const PlanarImage& a, const PlanarImage& b)
{
  if (a.channels != 1 || b.channels != 1 || a.width != b.width || a.height != b.height)
    throw LensError("structural similarity: expected two one-channel pictures of one size");
  SSIMResult res;
  const int w = a.width, h = a.height;
  if (w < 2 * res.pad + 1 || h < 2 * res.pad + 1)
    throw LensError("structural similarity: a picture of at least 11 x 11 pixels is needed");
  // sigma 1.5, truncate 3.5: radius int(3.5 * 1.5 + 0.5) = 5, 11 taps.
  const double sigma = 1.5;
  const int radius = static_cast<int>(3.5 * sigma + 0.5);
  std::vector<double> k(static_cast<size_t>(2 * radius + 1));
  double sum = 0;
  for (int i = -radius; i <= radius; ++i)
    sum += k[static_cast<size_t>(i + radius)] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& v : k)
    v /= sum;
  const size_t n = a.planeSize();
  std::vector<double> x(n), y(n), xx(n), yy(n), xy(n);
  for (size_t i = 0; i < n; ++i)
  {
    x[i] = a.data[i];
    y[i] = b.data[i];
    xx[i] = x[i] * x[i];
    yy[i] = y[i] * y[i];
    xy[i] = x[i] * y[i];
  }
  const auto ux = gaussianFilter(x, w, h, k), uy = gaussianFilter(y, w, h, k);
  const auto uxx = gaussianFilter(xx, w, h, k), uyy = gaussianFilter(yy, w, h, k), uxy = gaussianFilter(xy, w, h, k);
  const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03; // (K L)^2 with L = 1
  res.map = PlanarImage(w, h, 1);
  double total = 0;
  size_t count = 0;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
    {
      const size_t i = static_cast<size_t>(r) * w + c;
      const double vx = uxx[i] - ux[i] * ux[i], vy = uyy[i] - uy[i] * uy[i], vxy = uxy[i] - ux[i] * uy[i];
      const double s = ((2 * ux[i] * uy[i] + c1) * (2 * vxy + c2)) /
        ((ux[i] * ux[i] + uy[i] * uy[i] + c1) * (vx + vy + c2));
      res.map.data[i] = static_cast<float>(s);
      if (r >= res.pad && r < h - res.pad && c >= res.pad && c < w - res.pad)
      {
        total += s;
        ++count;
      }
    }
  res.mean = total / static_cast<double>(count);
  return res;
}

std::vector<double> bandMeans(const PlanarImage& map, int pad, const std::vector<int>& band, int bands,
  std::vector<size_t>* counts)
{
  std::vector<double> sum(static_cast<size_t>(bands), 0.0);
  std::vector<size_t> n(static_cast<size_t>(bands), 0);
  for (int r = pad; r < map.height - pad; ++r)
    for (int c = pad; c < map.width - pad; ++c)
    {
      const size_t i = static_cast<size_t>(r) * map.width + c;
      const int b = band[i];
      if (b < 0 || b >= bands)
        continue;
      sum[static_cast<size_t>(b)] += map.data[i];
      ++n[static_cast<size_t>(b)];
    }
  std::vector<double> mean(static_cast<size_t>(bands));
  for (size_t b = 0; b < mean.size(); ++b)
    mean[b] = n[b] ? sum[b] / static_cast<double>(n[b]) : std::numeric_limits<double>::quiet_NaN();
  if (counts)
    *counts = n;
  return mean;
}

std::vector<int> distanceBands(const PlanarImage& depth, const std::vector<double>& edges)
{
  std::vector<int> band(depth.planeSize(), -1);
  for (size_t i = 0; i < band.size(); ++i)
  {
    const float d = depth.data[i];
    if (!std::isfinite(d) || d <= 0)
      continue;
    int b = 0;
    while (b < static_cast<int>(edges.size()) && d >= edges[static_cast<size_t>(b)])
      ++b;
    band[i] = b;
  }
  return band;
}

PlanarImage psfRmsRadiusMap(const LensModel& lens, const PlanarImage& depth, const DisplayGeometry& display,
  int channel)
{
  if (depth.width != display.width || depth.height != display.height || depth.channels != 1)
    throw LensError("PSF RMS map: the depth map must be one channel of the display's size");
  // Each node's energy, centroid and second moment about the origin, in arcmin.
  const size_t nodes = lens.nodeCount();
  std::vector<double> energy(nodes), cx(nodes), cy(nodes), m2(nodes);
  for (size_t k = 0; k < nodes; ++k)
  {
    const PSFImage& p = lens.psfs[k];
    const PSFMoments m = psfMoments(p, channel < p.channels ? channel : 0);
    const double arcmin = lens.samplePitchRad(k) * 180.0 / M_PI * 60.0;
    energy[k] = m.sum;
    cx[k] = m.centroidX * arcmin;
    cy[k] = m.centroidY * arcmin;
    m2[k] = (m.rmsRadius * m.rmsRadius) * arcmin * arcmin + cx[k] * cx[k] + cy[k] * cy[k];
  }
  // The engine's own weights (ConvolutionWeights.h): the same nodes, the
  // same weights as the blur used.
  const FrameWeights fw =
    frameWeights(GridAxes{ lens.hAnglesDeg, lens.vAnglesDeg, lens.depths, lens.depthAxis }, display, depth, 0, 0, false);
  PlanarImage out(display.width, display.height, 1);
  NodeWeights nw;
  for (int r = 0; r < display.height; ++r)
    for (int c = 0; c < display.width; ++c)
    {
      fw.expand(c, r, nw);
      double e = 0, sx = 0, sy = 0, s2 = 0;
      for (int k = 0; k < nw.count; ++k)
      {
        const size_t node = static_cast<size_t>(nw.node[k]);
        const double we = nw.weight[k] * energy[node];
        e += we;
        sx += we * cx[node];
        sy += we * cy[node];
        s2 += we * m2[node];
      }
      double v = 0;
      if (e > 0)
      {
        const double mx = sx / e, my = sy / e;
        v = std::sqrt(std::max(0.0, s2 / e - mx * mx - my * my));
      }
      out.data[static_cast<size_t>(r) * display.width + c] = static_cast<float>(v);
    }
  return out;
}
} // namespace lenssim
