#include "PixelPSF.h"

#include "LensError.h"
#include "MemoryLimit.h"

#include <algorithm>
#include <cmath>

namespace lenssim
{
namespace
{
struct Tap
{
  int out; // output index, 0..2R
  double weight;
};

// One axis of the area-weighted resampling: for each input sample the output
// pixels its cell overlaps and the fraction of its energy each receives.
struct AxisMap
{
  int radius = 0;
  std::vector<std::vector<Tap>> taps; // per input sample
};

// An odd count at scale 1: the cells coincide with the pixels (an exact copy).
bool exactCopy(int n, double k)
{
  return n % 2 == 1 && std::abs(k - 1.0) <= 1e-6;
}

// The radius of n samples resampled by k, in double (makePixelPSFs sizes
// the pictures before any is made: it overflows an int long before memory
// runs out).
double resampledRadius(int n, double k)
{
  // The input spans [-n k / 2, n k / 2] pixels about the centre pixel.
  return exactCopy(n, k) ? (n - 1) / 2 : std::max(0.0, std::ceil(n * k / 2.0 - 0.5 - 1e-9));
}

AxisMap axisMap(int n, double k)
{
  AxisMap map;
  map.taps.resize(n);
  map.radius = static_cast<int>(resampledRadius(n, k));
  if (exactCopy(n, k))
  {
    for (int i = 0; i < n; ++i)
    {
      map.taps[i].push_back({ i, 1.0 });
    }
    return map;
  }
  const double c = (n - 1) / 2.0;
  for (int i = 0; i < n; ++i)
  {
    const double lo = (i - c - 0.5) * k, hi = lo + k;
    const int j0 = std::max(-map.radius, static_cast<int>(std::floor(lo + 0.5)) - 1);
    const int j1 = std::min(map.radius, static_cast<int>(std::ceil(hi - 0.5)) + 1);
    for (int j = j0; j <= j1; ++j)
    {
      const double overlap = std::min(hi, j + 0.5) - std::max(lo, j - 0.5);
      if (overlap > 0.0)
      {
        map.taps[i].push_back({ j + map.radius, overlap / k });
      }
    }
  }
  return map;
}
} // namespace

const char* psfScaleName(PSFScale s)
{
  return s == PSFScale::Local ? "local" : "uniform";
}

void pixelScale(double pitchRad, double hDeg, double vDeg, const DisplayGeometry& display,
  PSFScale scale, double& kx, double& ky)
{
  // Formula (1) of the paper in angular form: k = a W / (2 tan(F/2)).
  const double k = pitchRad / display.pixelTangent();
  kx = ky = k;
  if (scale == PSFScale::Local)
  {
    // d(tan t) = dt / cos^2 t: off axis a pixel subtends less angle, so one
    // angular sample spans more pixels.
    const double ch = std::cos(hDeg * M_PI / 180.0), cv = std::cos(vDeg * M_PI / 180.0);
    kx = k / (ch * ch);
    ky = k / (cv * cv);
  }
}

PlanarImage resamplePSF(const PlanarImage& psf, double kx, double ky)
{
  const AxisMap mx = axisMap(psf.width, kx), my = axisMap(psf.height, ky);
  const int ow = 2 * mx.radius + 1, oh = 2 * my.radius + 1;
  PlanarImage out(ow, oh, psf.channels);
  std::vector<double> rows(static_cast<size_t>(psf.height) * ow);
  std::vector<double> acc(static_cast<size_t>(oh) * ow);
  for (int ch = 0; ch < psf.channels; ++ch)
  {
    std::fill(rows.begin(), rows.end(), 0.0);
    std::fill(acc.begin(), acc.end(), 0.0);
    for (int r = 0; r < psf.height; ++r)
    {
      double* dst = rows.data() + static_cast<size_t>(r) * ow;
      for (int i = 0; i < psf.width; ++i)
      {
        const double v = psf.at(ch, r, i);
        if (v != 0.0)
        {
          for (const Tap& t : mx.taps[i])
          {
            dst[t.out] += t.weight * v;
          }
        }
      }
    }
    for (int r = 0; r < psf.height; ++r)
    {
      const double* src = rows.data() + static_cast<size_t>(r) * ow;
      for (const Tap& t : my.taps[r])
      {
        double* dst = acc.data() + static_cast<size_t>(t.out) * ow;
        for (int c = 0; c < ow; ++c)
        {
          dst[c] += t.weight * src[c];
        }
      }
    }
    float* o = out.channel(ch);
    for (size_t i = 0; i < acc.size(); ++i)
    {
      o[i] = static_cast<float>(acc[i]);
    }
  }
  return out;
}

void energySupport(const PlanarImage& psf, double eps, int& rx, int& ry)
{
  const int cx = psf.width / 2, cy = psf.height / 2;
  rx = 0;
  ry = 0;
  std::vector<double> col(psf.width), row(psf.height);
  for (int ch = 0; ch < psf.channels; ++ch)
  {
    std::fill(col.begin(), col.end(), 0.0);
    std::fill(row.begin(), row.end(), 0.0);
    double total = 0;
    for (int r = 0; r < psf.height; ++r)
    {
      for (int c = 0; c < psf.width; ++c)
      {
        const double v = psf.at(ch, r, c);
        col[c] += v;
        row[r] += v;
        total += v;
      }
    }
    const double budget = 0.5 * eps * total;
    auto radius = [budget](const std::vector<double>& m, int centre) {
      int r = centre;
      double removed = 0;
      while (r > 0)
      {
        const double next = removed + m[centre + r] + m[centre - r];
        if (next > budget)
        {
          break;
        }
        removed = next;
        --r;
      }
      return r;
    };
    rx = std::max(rx, radius(col, cx));
    ry = std::max(ry, radius(row, cy));
  }
}

PixelPSFGrid makePixelPSFs(const LensModel& lens, const DisplayGeometry& display,
  const PixelPSFOptions& options)
{
  validateDisplay(display);
  if (!(options.eps >= 0.0 && options.eps < 1.0))
  {
    throw LensError("PSF energy threshold (--psf-eps) " + messageNumber(options.eps) +
      ": expected 0 <= eps < 1");
  }
  PixelPSFGrid grid;
  grid.hAnglesDeg = lens.hAnglesDeg;
  grid.vAnglesDeg = lens.vAnglesDeg;
  grid.depths = lens.depths;
  grid.depthAxis = lens.depthAxis;
  grid.channels = lens.channels();
  grid.eps = options.eps;
  grid.scale = options.scale;
  const size_t n = lens.nodeCount();
  grid.scaleX.resize(n);
  grid.scaleY.resize(n);
  grid.energyKept.resize(n);

  // The resampled pictures' sides, before any is made: a tiny field of view
  // or a huge display makes a sample span thousands of pixels, and the
  // pictures (all kept until the common support is known), the resampling's
  // work arrays and the grid would not fit (`apply --fov-h 1e-5` had ended
  // in std::bad_alloc, an internal error). In double: the side overflows an
  // int long before the memory runs out.
  double resampledBytes = 0, workBytes = 0, largestW = 0, largestH = 0;
  for (size_t node = 0; node < n; ++node)
  {
    size_t h, v, d;
    lens.nodeCoords(node, h, v, d);
    pixelScale(lens.samplePitchRad(node), lens.hAnglesDeg[h], lens.vAnglesDeg[v], display,
      options.scale, grid.scaleX[node], grid.scaleY[node]);
    const PlanarImage& psf = lens.psfs[node];
    const double ow = 2 * resampledRadius(psf.width, grid.scaleX[node]) + 1,
                 oh = 2 * resampledRadius(psf.height, grid.scaleY[node]) + 1;
    resampledBytes += ow * oh * psf.channels * sizeof(float);
    workBytes = std::max(workBytes, (static_cast<double>(psf.height) + oh) * ow * sizeof(double));
    largestW = std::max(largestW, ow);
    largestH = std::max(largestH, oh);
  }
  // The grid's pictures are cropped from them, at most the largest sides each.
  const double gridBytes = static_cast<double>(n) * largestW * largestH * grid.channels * sizeof(float);
  checkMemory(resampledBytes + workBytes + gridBytes,
    "making the lens's PSFs at the pixel size of a display " + std::to_string(display.width) + " px wide over " +
      messageNumber(display.fovHDeg) + " deg (up to " + messageNumber(largestW) + " x " + messageNumber(largestH) +
      " px each; a wider field of view or fewer pixels makes them smaller)");

  std::vector<PlanarImage> resampled(n);
  int rx = 0, ry = 0;
  for (size_t node = 0; node < n; ++node)
  {
    resampled[node] = resamplePSF(lens.psfs[node], grid.scaleX[node], grid.scaleY[node]);
    int nrx, nry;
    energySupport(resampled[node], options.eps, nrx, nry);
    rx = std::max(rx, nrx);
    ry = std::max(ry, nry);
  }
  grid.width = 2 * rx + 1;
  grid.height = 2 * ry + 1;
  grid.psfs.resize(n);
  grid.nodeRadiusX.resize(n);
  grid.nodeRadiusY.resize(n);
  for (size_t node = 0; node < n; ++node)
  {
    const PlanarImage& src = resampled[node];
    PlanarImage dst(grid.width, grid.height, src.channels);
    const int sx = src.width / 2, sy = src.height / 2;
    double kept = 1.0;
    for (int ch = 0; ch < src.channels; ++ch)
    {
      double total = 0, inside = 0;
      for (int r = 0; r < src.height; ++r)
      {
        for (int c = 0; c < src.width; ++c)
        {
          const double v = src.at(ch, r, c);
          total += v;
          const int orow = r - sy + ry, ocol = c - sx + rx;
          if (orow >= 0 && orow < grid.height && ocol >= 0 && ocol < grid.width)
          {
            dst.at(ch, orow, ocol) = static_cast<float>(v);
            inside += v;
          }
        }
      }
      kept = std::min(kept, total > 0 ? inside / total : 0.0);
      // As on load: a sum already within float precision of 1 stays as it
      // is, so that an uncropped identity-scale PSF is an exact copy.
      if (std::abs(inside - 1.0) > 1e-6)
      {
        float* p = dst.channel(ch);
        for (size_t i = 0; i < dst.planeSize(); ++i)
        {
          p[i] = static_cast<float>(p[i] / inside);
        }
      }
    }
    grid.energyKept[node] = kept;
    energySupport(dst, options.eps, grid.nodeRadiusX[node], grid.nodeRadiusY[node]);
    grid.psfs[node] = std::move(dst);
  }
  return grid;
}

} // namespace lenssim
