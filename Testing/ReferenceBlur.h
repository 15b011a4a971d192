#pragma once
// An independent brute-force reference for the depth-dependent convolution,
// written from the formula in optics-brief.md section 1, in double precision,
// sharing no code with the engine:
//   gather:  I(x) = sum_s color(s) PSF_x(x - s)
//   scatter: I(x) = sum_s color(s) PSF_s(x - s)
// PSF_p is the trilinear interpolation of the 8 enclosing node PSFs at p's
// (horizontal angle, vertical angle, depth coordinate), each axis clamped to
// its end nodes; colour, depth and direction clamp to the nearest edge pixel
// beyond the border. PSF sample (row, col) is the light landing col - cx to
// the right of and row - cy below the source, (cx, cy) the picture's centre.
#include <cmath>
#include <vector>

namespace lenssim::reference
{
struct Grid
{
  std::vector<double> h, v, d; // degrees, degrees, depth coordinate
  bool vergence = false;       // depth coordinate = 1 / distance
  int w = 0, hgt = 0;          // PSF picture size (same for all nodes here)
  std::vector<std::vector<double>> psf; // node (d * nv + v) * nh + h -> hgt * w
};

struct Image
{
  int w = 0, h = 0;
  std::vector<double> px; // one channel, row 0 = top
  double at(int r, int c) const
  {
    r = r < 0 ? 0 : (r >= h ? h - 1 : r);
    c = c < 0 ? 0 : (c >= w ? w - 1 : c);
    return px[r * w + c];
  }
};

// Index below and fraction along one axis, clamped at both ends.
inline void bracket(const std::vector<double>& a, double x, int& i, double& f)
{
  if (a.size() == 1 || x <= a.front())
  {
    i = 0;
    f = 0;
    return;
  }
  if (x >= a.back())
  {
    i = static_cast<int>(a.size()) - 1;
    f = 0;
    return;
  }
  i = 0;
  while (!(x < a[i + 1]))
    ++i;
  f = (x - a[i]) / (a[i + 1] - a[i]);
}

// The interpolated PSF value at picture sample (row, col) for pixel (r, c).
inline double interpolatedPSF(const Grid& g, const Image& depth, double fovDeg, int r, int c, int row, int col)
{
  const int W = depth.w, H = depth.h;
  r = r < 0 ? 0 : (r >= H ? H - 1 : r);
  c = c < 0 ? 0 : (c >= W ? W - 1 : c);
  const double p = 2 * std::tan(fovDeg * M_PI / 360) / W;
  const double ha = std::atan((c + 0.5 - W / 2.0) * p) * 180 / M_PI;
  const double va = std::atan((H / 2.0 - (r + 0.5)) * p) * 180 / M_PI;
  const double dist = depth.at(r, c);
  const double dz = g.vergence ? (std::isinf(dist) ? 0.0 : 1.0 / dist) : dist;
  int ih, iv, id;
  double fh, fv, fd;
  bracket(g.h, ha, ih, fh);
  bracket(g.v, va, iv, fv);
  bracket(g.d, dz, id, fd);
  double s = 0;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int e = 0; e < 2; ++e)
      {
        const double w = (a ? fh : 1 - fh) * (b ? fv : 1 - fv) * (e ? fd : 1 - fd);
        if (w == 0)
          continue;
        const size_t node = ((id + e) * g.v.size() + (iv + b)) * g.h.size() + (ih + a);
        s += w * g.psf[node][row * g.w + col];
      }
  return s;
}

inline Image blur(const Grid& g, const Image& color, const Image& depth, double fovDeg, bool scatter)
{
  Image out{ color.w, color.h, std::vector<double>(color.px.size()) };
  const double cx = (g.w - 1) / 2.0, cy = (g.hgt - 1) / 2.0;
  for (int r = 0; r < color.h; ++r)
    for (int c = 0; c < color.w; ++c)
    {
      double acc = 0;
      for (int row = 0; row < g.hgt; ++row)
        for (int col = 0; col < g.w; ++col)
        {
          // The source whose light lands on (r, c) through this sample.
          const int sr = r - static_cast<int>(std::lround(row - cy));
          const int sc = c - static_cast<int>(std::lround(col - cx));
          const double k = scatter ? interpolatedPSF(g, depth, fovDeg, sr, sc, row, col)
                                   : interpolatedPSF(g, depth, fovDeg, r, c, row, col);
          acc += k * color.at(sr, sc);
        }
      out.px[r * color.w + c] = acc;
    }
  return out;
}
} // namespace lenssim::reference
