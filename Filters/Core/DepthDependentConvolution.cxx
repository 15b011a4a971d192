#include "DepthDependentConvolution.h"

#include "FFTWPlans.h"
#include "LensError.h"
#include "SimdKernels.h"
#include "MemoryLimit.h"

#include <Eigen/Dense>
#include <fftw3.h>
#include <tbb/parallel_for.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <tuple>

namespace lenssim
{
namespace
{
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

inline int clampi(int v, int lo, int hi)
{
  return v < lo ? lo : (v > hi ? hi : v);
}

struct FFTPlans
{
  fftwf_plan forward = nullptr;  // r2c
  fftwf_plan backward = nullptr; // c2r
};

// Measured plans: planning takes a fraction of a second once per size and
// the transforms run markedly faster than with estimated plans.
FFTPlans plansFor(int rows, int cols)
{
  return { fftwPlan(FFTKind::RealToComplex2D, rows, cols, true), fftwPlan(FFTKind::ComplexToReal2D, rows, cols, true) };
}

template <typename T>
struct FFTWBuffer
{
  T* p = nullptr;
  explicit FFTWBuffer(size_t n) { p = static_cast<T*>(fftwf_malloc(sizeof(T) * n)); }
  ~FFTWBuffer() { fftwf_free(p); }
  FFTWBuffer(const FFTWBuffer&) = delete;
  FFTWBuffer& operator=(const FFTWBuffer&) = delete;
};

// Per-frame weights: separable angle weights per column and row, depth
// weights per pixel.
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
};

struct Tile
{
  int x0, y0, w, h;
};

// Layered compositing ends by dividing the premultiplied colour by the
// accumulated coverage: where a blurred foreground edge lets the view through
// to a hole in the layer behind (the unknown background behind it), the
// visible colours fill in, so a constant image stays constant.
inline float normaliseCoverage(float premultiplied, float coverage)
{
  return coverage > 1e-6f ? premultiplied / coverage : premultiplied;
}
} // namespace

const char* blurMethodName(BlurMethod m)
{
  switch (m)
  {
    case BlurMethod::Auto:
      return "auto";
    case BlurMethod::Direct:
      return "direct";
    case BlurMethod::FFT:
      return "fft";
    case BlurMethod::LowRank:
      return "lowrank";
  }
  return "?";
}

const char* blurModeName(BlurMode m)
{
  switch (m)
  {
    case BlurMode::Gather:
      return "gather";
    case BlurMode::Scatter:
      return "scatter";
    case BlurMode::Layered:
      return "layered";
  }
  return "?";
}

BlurMethod parseBlurMethod(const std::string& s)
{
  for (BlurMethod m : { BlurMethod::Auto, BlurMethod::Direct, BlurMethod::FFT, BlurMethod::LowRank })
    if (s == blurMethodName(m))
      return m;
  throw LensError("--method '" + s + "': expected auto, direct, fft or lowrank");
}

BlurMode parseBlurMode(const std::string& s)
{
  for (BlurMode m : { BlurMode::Gather, BlurMode::Scatter, BlurMode::Layered })
    if (s == blurModeName(m))
      return m;
  throw LensError("--mode '" + s + "': expected gather, scatter or layered");
}

std::string supportRangeText(const BlurStats& s)
{
  auto range = [](const std::array<int, 2>& r) {
    return r[0] == r[1] ? std::to_string(r[0]) : std::to_string(r[0]) + "-" + std::to_string(r[1]);
  };
  return range(s.supportWidthPx) + " x " + range(s.supportHeightPx);
}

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

void zDepthToDistance(PlanarImage& depth, const DisplayGeometry& display)
{
  for (int r = 0; r < depth.height; ++r)
  {
    const double yt = display.yTangent(r);
    for (int c = 0; c < depth.width; ++c)
    {
      const double xt = display.xTangent(c);
      float& z = depth.at(0, r, c);
      z = static_cast<float>(z * std::sqrt(1 + xt * xt + yt * yt));
    }
  }
}

void validateDepth(const PlanarImage& depth, int width, int height, const std::string& label)
{
  if (depth.channels != 1)
    throw LensError(label + ": expected a one-channel depth map, found " + std::to_string(depth.channels) +
      " channels");
  if (depth.width != width || depth.height != height)
    throw LensError(label + ": depth map is " + std::to_string(depth.width) + " x " + std::to_string(depth.height) +
      ", the colour image " + std::to_string(width) + " x " + std::to_string(height) + "; they must match");
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
    {
      const float d = depth.at(0, r, c);
      if (std::isnan(d) || !(d > 0.0f))
        throw LensError(label + ": depth at pixel (row " + std::to_string(r) + ", col " + std::to_string(c) +
          ") is " + std::to_string(d) + "; depths are distances in metres > 0 (inf for optical infinity)");
    }
}

// ---------------------------------------------------------------------------
struct DepthDependentConvolution::Impl
{
  const PixelPSFGrid& g;
  DisplayGeometry display;
  int Sw, Sh, Rx, Ry, Cp;
  // Tiles and transforms.
  int N = 0;
  std::vector<Tile> tiles;
  // Kernels: the grid's nodes, or the lowrank basis. Spectra are prepared on
  // first use, once per lens and display, and reused across frames.
  bool lowRank = false;
  int K = 0;                                 // basis terms (lowrank)
  std::vector<std::vector<float>> basis;     // [cp * K + k] -> Sh * Sw picture
  std::vector<std::vector<double>> coeff;    // [cp] -> node * K + k
  // Spectra of the kernels cropped to a tile's support, per transform size:
  // prepared on first use and reused across frames. Entries are shared so a
  // tile keeps what it uses while older entries are evicted.
  struct Spectrum
  {
    std::once_flag once;
    std::vector<std::complex<float>> data;
    size_t lastFrame = 0; // the last frame that used it
  };
  using SpectrumKey = std::tuple<size_t, int, int, int, int, int>; // kernel, cp, rows, cols, ry, rx
  std::mutex spectraMutex;
  std::map<SpectrumKey, std::shared_ptr<Spectrum>> spectra;
  double spectraBytes = 0;
  size_t frame = 0;
  bool evictedThisFrame = false;
  // The cache holds at most twice every kernel's spectrum at the largest
  // transform (what estimateBytes counts): a node serves the tiles of up to
  // four cells, which may want different windows and transform sizes. When a
  // new spectrum does not fit, those the frame has not used go (once per
  // frame); if it still does not fit, it is made for the tile alone.
  double spectraLimit = 0;

  Impl(const PixelPSFGrid& grid, const DisplayGeometry& d)
    : g(grid), display(d), Sw(grid.width), Sh(grid.height), Rx(grid.radiusX()), Ry(grid.radiusY()),
      Cp(grid.channels)
  {
  }

  size_t kernelCount() const { return lowRank ? static_cast<size_t>(K) : g.nodeCount(); }

  const float* kernel(size_t k, int cp) const
  {
    return lowRank ? basis[cp * K + k].data() : g.psf(k, cp);
  }

  // The spectrum of kernel k, channel cp, cropped to half-widths (rx, ry)
  // about its centre, on a rows x cols transform.
  std::shared_ptr<const Spectrum> spectrum(size_t k, int cp, int rows, int cols, int ry, int rx)
  {
    const SpectrumKey key{ k, cp, rows, cols, ry, rx };
    const double bytes = 8.0 * rows * (cols / 2 + 1);
    std::shared_ptr<Spectrum> e;
    {
      std::lock_guard<std::mutex> lock(spectraMutex);
      auto it = spectra.find(key);
      if (it != spectra.end())
        e = it->second;
      else
      {
        e = std::make_shared<Spectrum>();
        if (spectraBytes + bytes > spectraLimit && !evictedThisFrame)
        {
          // Entries in use by a tile stay alive through its shared pointer.
          evictedThisFrame = true;
          for (auto i = spectra.begin(); i != spectra.end();)
            if (i->second->lastFrame != frame)
            {
              spectraBytes -= 8.0 * std::get<2>(i->first) * (std::get<3>(i->first) / 2 + 1);
              i = spectra.erase(i);
            }
            else
              ++i;
        }
        if (spectraBytes + bytes <= spectraLimit)
        {
          spectra.emplace(key, e);
          spectraBytes += bytes;
        }
      }
      e->lastFrame = frame;
    }
    std::call_once(e->once, [&] {
      const FFTPlans p = plansFor(rows, cols);
      const size_t nn = static_cast<size_t>(rows) * cols, nc = static_cast<size_t>(rows) * (cols / 2 + 1);
      FFTWBuffer<float> in(nn);
      FFTWBuffer<fftwf_complex> out(nc);
      std::fill(in.p, in.p + nn, 0.0f);
      const float* psf = kernel(k, cp);
      // Kernel centre at index 0, wrapped: K[(kr mod rows), (kc mod cols)] =
      // PSF(Ry + kr, Rx + kc). Scaled by 1/(rows cols) for the unnormalised
      // inverse.
      const float scale = 1.0f / (static_cast<float>(rows) * cols);
      for (int r = Ry - ry; r <= Ry + ry; ++r)
        for (int c = Rx - rx; c <= Rx + rx; ++c)
        {
          const int kr = ((r - Ry) % rows + rows) % rows, kc = ((c - Rx) % cols + cols) % cols;
          in.p[static_cast<size_t>(kr) * cols + kc] = psf[static_cast<size_t>(r) * Sw + c] * scale;
        }
      fftwf_execute_dft_r2c(p.forward, in.p, out.p);
      const auto* o = reinterpret_cast<const std::complex<float>*>(out.p);
      e->data.assign(o, o + nc);
    });
    return e;
  }

  void prepareKernels()
  {
    const double NC = static_cast<double>(N) * (N / 2 + 1);
    spectraLimit = 2 * 8.0 * NC * Cp * kernelCount();
  }

  // Called at the start of a frame.
  void startFrame()
  {
    std::lock_guard<std::mutex> lock(spectraMutex);
    ++frame;
    evictedThisFrame = false;
  }

  // The transform side for a block of n pixels: the smallest of a ladder of
  // fast sizes (each step at most a third larger, so few plans are made),
  // never beyond the engine's transform size N.
  int transformSide(int n) const
  {
    for (int m : { 8, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 112, 128, 160, 192, 224, 256, 320, 384, 448, 512, 640,
           768, 896, 1024, 1280, 1536, 1792, 2048 })
      if (m >= n)
        return std::min(m, N);
    return std::min(fftFriendlySize(n), N);
  }

  // Tiles aligned to the grid's angular cells, each no larger than the
  // transform allows, covering the region (x0, y0, w, h) of the display;
  // tile coordinates are relative to the region.
  std::vector<Tile> planTiles(int tileW, int tileH, int rx0, int ry0, int rw, int rh) const
  {
    auto segments = [](const std::vector<int>& cuts, int n, int maxLen) {
      std::vector<int> b{ 0 };
      for (int c : cuts)
        if (c > b.back() && c < n)
          b.push_back(c);
      b.push_back(n);
      std::vector<std::pair<int, int>> seg;
      for (size_t i = 0; i + 1 < b.size(); ++i)
      {
        const int len = b[i + 1] - b[i];
        const int pieces = (len + maxLen - 1) / maxLen;
        for (int p = 0; p < pieces; ++p)
        {
          const int s = b[i] + static_cast<int>(static_cast<long long>(len) * p / pieces);
          const int e = b[i] + static_cast<int>(static_cast<long long>(len) * (p + 1) / pieces);
          seg.emplace_back(s, e - s);
        }
      }
      return seg;
    };
    std::vector<int> colCuts, rowCuts;
    for (double h : g.hAnglesDeg)
    {
      // First column whose direction is at or right of the node.
      const double xt = std::tan(h * M_PI / 180);
      colCuts.push_back(static_cast<int>(std::ceil(xt / display.pixelTangent() + display.width / 2.0 - 0.5)));
    }
    for (double v : g.vAnglesDeg)
    {
      const double yt = std::tan(v * M_PI / 180);
      rowCuts.push_back(static_cast<int>(std::floor(display.height / 2.0 - yt / display.pixelTangent() - 0.5)) + 1);
    }
    std::sort(rowCuts.begin(), rowCuts.end());
    for (int& c : colCuts)
      c -= rx0;
    for (int& r : rowCuts)
      r -= ry0;
    std::vector<Tile> out;
    for (const auto& [y0, h] : segments(rowCuts, rh, tileH))
      for (const auto& [x0, w] : segments(colCuts, rw, tileW))
        out.push_back({ x0, y0, w, h });
    return out;
  }
};

DepthDependentConvolution::DepthDependentConvolution(std::shared_ptr<const PixelPSFGrid> grid,
  const DisplayGeometry& display, const BlurOptions& options)
  : mGrid(std::move(grid)), mDisplay(display), mOptions(options)
{
  validateDisplay(display);
  if (display.height < 1)
    throw LensError("display height must be at least 1 pixel");
  if (!mGrid || mGrid->nodeCount() == 0)
    throw LensError("no pixel PSFs");
  mImpl = std::make_unique<Impl>(*mGrid, display);
  Impl& I = *mImpl;
  const double pixels = static_cast<double>(display.width) * display.height;

  // The transform size: the cheapest of a few candidates by a cost model
  // (FFT ~ N^2 log N per transform, about (C + C n) transforms per tile with
  // n nodes in a tile: 8 at most in gather).
  int bestN = options.fftSize;
  double bestCost = std::numeric_limits<double>::infinity();
  const int Smax = std::max(I.Sw, I.Sh);
  if (bestN == 0)
  {
    for (int n : { 32, 48, 64, 80, 96, 128, 160, 192, 256, 320, 384, 512, 640, 768, 1024 })
    {
      if (n < Smax + 8)
        continue;
      I.N = n;
      I.tiles = I.planTiles(n - I.Sw + 1, n - I.Sh + 1, 0, 0, display.width, display.height);
      const double cost = I.tiles.size() * 9.0 * n * n * std::log2(static_cast<double>(n));
      if (cost < bestCost)
      {
        bestCost = cost;
        bestN = n;
      }
    }
    if (bestN == 0)
      bestN = fftFriendlySize(2 * Smax);
  }
  else if (bestN < Smax + 1 || bestN % 2)
  {
    throw LensError("FFT tile size " + std::to_string(bestN) + ": must be even and larger than the PSF support (" +
      std::to_string(Smax) + ")");
  }
  I.N = bestN;
  I.tiles = I.planTiles(I.N - I.Sw + 1, I.N - I.Sh + 1, 0, 0, display.width, display.height);
  bestCost = I.tiles.size() * 9.0 * I.N * I.N * std::log2(static_cast<double>(I.N));

  mMethod = options.method;
  if (mMethod == BlurMethod::Auto)
  {
    // Direct costs about (weights + channels) multiply-adds per PSF sample
    // and pixel, vectorised 8 wide; the FFT model above is in the same units
    // (about 3 ns per N^2 log N unit vs 0.125 ns per direct multiply-add here).
    const double direct = pixels * I.Sw * I.Sh * 11.0 * 0.125;
    const double fft = bestCost * 0.35;
    mMethod = direct <= fft ? BlurMethod::Direct : BlurMethod::FFT;
  }
  if (mMethod == BlurMethod::LowRank)
  {
    if (options.rank < 1)
      throw LensError("--rank " + std::to_string(options.rank) + ": expected at least 1");
    I.lowRank = true;
    const size_t n = mGrid->nodeCount();
    I.K = static_cast<int>(std::min<size_t>(options.rank, n));
    const size_t S = static_cast<size_t>(I.Sw) * I.Sh;
    I.basis.assign(static_cast<size_t>(I.Cp) * I.K, std::vector<float>(S));
    I.coeff.assign(I.Cp, std::vector<double>(n * I.K));
    mLowRankBound = 0;
    for (int cp = 0; cp < I.Cp; ++cp)
    {
      // SVD through the Gram matrix of the PSFs (n x n, n = nodes): the
      // left singular vectors are its eigenvectors.
      Eigen::MatrixXd M(n, S);
      for (size_t k = 0; k < n; ++k)
      {
        const float* p = mGrid->psf(k, cp);
        for (size_t i = 0; i < S; ++i)
          M(k, i) = p[i];
      }
      Eigen::MatrixXd G = M * M.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
      double channelBound = 0;
      Eigen::MatrixXd B(I.K, S);
      for (int k = 0; k < I.K; ++k)
      {
        const int col = static_cast<int>(n) - 1 - k; // eigenvalues ascend
        const double sigma2 = std::max(es.eigenvalues()(col), 0.0);
        Eigen::VectorXd u = es.eigenvectors().col(col);
        if (sigma2 <= 1e-30)
        {
          B.row(k).setZero();
          continue;
        }
        B.row(k) = (M.transpose() * u / std::sqrt(sigma2)).transpose();
        for (size_t i = 0; i < S; ++i)
          I.basis[cp * I.K + k][i] = static_cast<float>(B(k, i));
      }
      // Coefficients by projection (exact least squares on the orthonormal basis).
      Eigen::MatrixXd A = M * B.transpose(); // n x K
      for (size_t c = 0; c < n; ++c)
      {
        double l1 = 0;
        Eigen::RowVectorXd approx = A.row(c) * B;
        for (size_t i = 0; i < S; ++i)
          l1 += std::abs(M(c, i) - approx(i));
        channelBound = std::max(channelBound, l1);
        for (int k = 0; k < I.K; ++k)
          I.coeff[cp][c * I.K + k] = A(c, k);
      }
      // Float basis and rounding add a little: a margin of 1e-5.
      mLowRankBound = std::max(mLowRankBound, channelBound + 1e-5);
    }
  }
  I.prepareKernels();
}

DepthDependentConvolution::~DepthDependentConvolution() = default;

double DepthDependentConvolution::estimateBytes(int channels, int threads) const
{
  const Impl& I = *mImpl;
  const double px = static_cast<double>(mDisplay.width) * mDisplay.height;
  const int C = std::max(channels, I.Cp);
  const int cores = tbb::info::default_concurrency();
  const int T = threads > 0 ? std::min(threads, cores) : cores;
  // Input copies, output, depth and the per-pixel weights and bands.
  double bytes = px * (4.0 * (2 * C + 1) + sizeof(AxisWeight) + 1) + 8.0 * (mDisplay.width + mDisplay.height) * sizeof(AxisWeight);
  const double S = static_cast<double>(I.Sw) * I.Sh;
  if (mMethod == BlurMethod::Direct)
  {
    bytes += 4.0 * C * (mDisplay.width + I.Sw) * (mDisplay.height + I.Sh); // padded planes
    bytes += 4.0 * mGrid->nodeCount() * I.Cp * S;                              // flipped PSFs
    bytes += 4.0 * C * px;                                                  // scatter accumulators
  }
  else
  {
    const double NN = static_cast<double>(I.N) * I.N, NC = static_cast<double>(I.N) * (I.N / 2 + 1);
    bytes += I.spectraLimit; // the spectra cache, at its fullest
    // Per thread: transform buffers, the colour spectra or accumulators, the
    // weight maps of a tile and its results.
    const double nk = I.lowRank ? I.K * I.Cp : 16.0;
    bytes += T * (4.0 * NN + 8.0 * NC * (2 * C + I.Cp) + 4.0 * NN * (nk + 2 * C + 2));
  }
  return bytes;
}

namespace
{
// Clamped access to a colour channel.
struct Channel
{
  const float* p;
  int W, H;
  float at(int r, int c) const { return p[static_cast<size_t>(clampi(r, 0, H - 1)) * W + clampi(c, 0, W - 1)]; }
  // Row r (clamped) from column c0 on, n values with clamping at both ends,
  // into dst: the block fill of the tiled transforms.
  void copyRow(int r, int c0, int n, float* dst) const
  {
    const float* row = p + static_cast<size_t>(clampi(r, 0, H - 1)) * W;
    int i = 0;
    for (; i < n && c0 + i < 0; ++i)
      dst[i] = row[0];
    const int inside = std::min(n, W - c0) - i;
    if (inside > 0)
    {
      std::copy(row + c0 + i, row + c0 + i + inside, dst + i);
      i += inside;
    }
    for (; i < n; ++i)
      dst[i] = row[W - 1];
  }
};
} // namespace

PlanarImage DepthDependentConvolution::apply(
  const PlanarImage& color, const PlanarImage& depth, BlurStats* stats, int threads) const
{
  return applyRegion(color, depth, 0, 0, stats, threads);
}

PlanarImage DepthDependentConvolution::applyRegion(const PlanarImage& color, const PlanarImage& depth, int ox,
  int oy, BlurStats* stats, int threads) const
{
  const auto t0 = Clock::now();
  Impl& I = *mImpl;
  const PixelPSFGrid& g = *mGrid;
  const int W = color.width, H = color.height;
  if (ox < 0 || oy < 0 || W < 1 || H < 1 || ox + W > mDisplay.width || oy + H > mDisplay.height)
    throw LensError("colour image region " + std::to_string(W) + " x " + std::to_string(H) + " at (" +
      std::to_string(ox) + ", " + std::to_string(oy) + ") does not fit the display " +
      std::to_string(mDisplay.width) + " x " + std::to_string(mDisplay.height));
  const bool whole = ox == 0 && oy == 0 && W == mDisplay.width && H == mDisplay.height;
  if (color.channels < 1)
    throw LensError("colour image has no channels");
  validateDepth(depth, W, H, "depth");
  const int C = std::max(color.channels, I.Cp);
  checkMemory(estimateBytes(color.channels, threads),
    "blurring a " + std::to_string(W) + " x " + std::to_string(H) + " frame (" + blurMethodName(mMethod) + ")");

  // --- weights --------------------------------------------------------------
  FrameWeights fw;
  fw.W = W;
  fw.H = H;
  fw.nh = static_cast<int>(g.nh());
  fw.nv = static_cast<int>(g.nv());
  fw.col.resize(W);
  fw.row.resize(H);
  fw.depth.resize(static_cast<size_t>(W) * H);
  size_t angleClamped = 0, depthClamped = 0;
  std::vector<char> colClamped(W), rowClamped(H);
  for (int c = 0; c < W; ++c)
  {
    fw.col[c] = axisWeight(g.hAnglesDeg, std::atan(mDisplay.xTangent(ox + c)) * 180 / M_PI);
    colClamped[c] = fw.col[c].clamped;
  }
  for (int r = 0; r < H; ++r)
  {
    fw.row[r] = axisWeight(g.vAnglesDeg, std::atan(mDisplay.yTangent(oy + r)) * 180 / M_PI);
    rowClamped[r] = fw.row[r].clamped;
  }
  std::vector<char> planeUsed(g.nd(), 0);
  const bool layered = mOptions.mode == BlurMode::Layered;
  if (layered)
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
      if (layered)
        fw.band[static_cast<size_t>(r) * W + c] =
          static_cast<uint8_t>(std::upper_bound(g.depths.begin(), g.depths.end(), z) - g.depths.begin());
    }
  const double weightsSeconds = since(t0);
  const auto t1 = Clock::now();

  PlanarImage out(W, H, C);
  size_t tilesUsed = 0;
  std::vector<char> nodeUsed(g.nodeCount(), 0);
  std::mutex usedMutex;
  // The PSF windows convolved (width, height): the common support unless a
  // method narrows it per pixel or per tile.
  std::array<int, 2> windowMin{ I.Sw, I.Sh }, windowMax{ I.Sw, I.Sh };
  int transformMin = 0;

  auto runParallel = [&](size_t n, const std::function<void(size_t)>& body) {
    // Batches keep progress and abort responsive: about ten of them, each
    // large enough to keep every core busy.
    const size_t cores = static_cast<size_t>(tbb::info::default_concurrency());
    const size_t batch = std::max<size_t>((n + 9) / 10, 4 * cores);
    for (size_t b0 = 0; b0 < n; b0 += batch)
    {
      const size_t b1 = std::min(n, b0 + batch);
      if (mParallelFor)
        mParallelFor(b0, b1, body);
      else
      {
        // More threads than cores only adds TBB warnings; the bits do not
        // depend on it either way.
        const int cores = tbb::info::default_concurrency();
        tbb::task_arena arena(threads > 0 ? std::min(threads, cores) : tbb::task_arena::automatic);
        arena.execute([&] { tbb::parallel_for(b0, b1, [&](size_t i) { body(i); }); });
      }
      if (mProgress && !mProgress(static_cast<double>(b1) / n))
        throw BlurAborted();
    }
  };

  const int Sw = I.Sw, Sh = I.Sh, Rx = I.Rx, Ry = I.Ry;
  const bool fwdScatter = mOptions.mode != BlurMode::Gather;
  // Layered bands, composited back to front: far bands first.
  const int nBands = static_cast<int>(g.nd()) + 1;
  std::vector<int> bandOrder;
  for (int b = 0; b < nBands; ++b)
    bandOrder.push_back(g.depthAxis == DepthAxis::DistanceM ? nBands - 1 - b : b);

  if (mMethod == BlurMethod::Direct)
  {
    // Padded, clamped colour planes and flipped node PSFs make the inner
    // loop a contiguous dot product.
    const int PW = W + Sw - 1, PH = H + Sh - 1;
    std::vector<std::vector<float>> padded(C, std::vector<float>(static_cast<size_t>(PW) * PH));
    for (int ch = 0; ch < C; ++ch)
    {
      Channel src{ color.channel(std::min(ch, color.channels - 1)), W, H };
      for (int r = 0; r < PH; ++r)
        for (int c = 0; c < PW; ++c)
          padded[ch][static_cast<size_t>(r) * PW + c] = src.at(r - Ry, c - Rx);
    }
    const size_t S = static_cast<size_t>(Sw) * Sh;
    std::vector<float> flipped(g.nodeCount() * I.Cp * S);
    for (size_t k = 0; k < g.nodeCount(); ++k)
      for (int cp = 0; cp < I.Cp; ++cp)
      {
        const float* p = g.psf(k, cp);
        float* f = flipped.data() + (k * I.Cp + cp) * S;
        for (size_t i = 0; i < S; ++i)
          f[i] = p[S - 1 - i];
      }
    // The dot product over the centred window of half-widths (rx, ry): the
    // supports of the nodes that weigh on a pixel, within the common one.
    auto dot = [&](const float* kernel, const std::vector<float>& plane, int r, int c, int rx, int ry) {
      double acc = 0;
      const int width = 2 * rx + 1;
      for (int i = Ry - ry; i <= Ry + ry; ++i)
      {
        const float* k = kernel + static_cast<size_t>(i) * Sw + (Rx - rx);
        const float* p = plane.data() + static_cast<size_t>(r + i) * PW + c + (Rx - rx);
        float row = 0.0f;
        for (int j = 0; j < width; ++j)
          row += k[j] * p[j];
        acc += row;
      }
      return acc;
    };
    const bool ownSupports = g.nodeRadiusX.size() == g.nodeCount() && g.nodeRadiusY.size() == g.nodeCount();

    if (!fwdScatter)
    {
      windowMin = { Sw, Sh };
      windowMax = { 0, 0 };
      // The paper's gather: per pixel the 8 enclosing PSFs are interpolated,
      // then the interpolated PSF is convolved with the neighbourhood.
      runParallel(static_cast<size_t>(H), [&](size_t rr) {
        const int r = static_cast<int>(rr);
        std::vector<float> psf(I.Cp * S);
        NodeWeights nw;
        std::vector<char> localUsed(g.nodeCount(), 0);
        std::array<int, 2> rowMin{ Sw, Sh }, rowMax{ 0, 0 };
        for (int c = 0; c < W; ++c)
        {
          fw.expand(c, r, nw);
          std::fill(psf.begin(), psf.end(), 0.0f);
          // The window: the largest own support of the nodes that weigh here.
          int rx = ownSupports ? 0 : Rx, ry = ownSupports ? 0 : Ry;
          for (int k = 0; ownSupports && k < nw.count; ++k)
          {
            rx = std::max(rx, g.nodeRadiusX[nw.node[k]]);
            ry = std::max(ry, g.nodeRadiusY[nw.node[k]]);
          }
          rowMin = { std::min(rowMin[0], 2 * rx + 1), std::min(rowMin[1], 2 * ry + 1) };
          rowMax = { std::max(rowMax[0], 2 * rx + 1), std::max(rowMax[1], 2 * ry + 1) };
          // The paper's step: the trilinear interpolation of the 8 PSFs,
          // over that window only.
          for (int k = 0; k < nw.count; ++k)
          {
            localUsed[nw.node[k]] = 1;
            const float w = nw.weight[k];
            for (int cp = 0; cp < I.Cp; ++cp)
            {
              const float* f = flipped.data() + (static_cast<size_t>(nw.node[k]) * I.Cp + cp) * S;
              float* d = psf.data() + cp * S;
              if (rx == Rx && ry == Ry)
              {
                for (size_t i = 0; i < S; ++i) // the whole support: one flat, vectorised loop
                  d[i] += w * f[i];
                continue;
              }
              const int width = 2 * rx + 1;
              for (int i = Ry - ry; i <= Ry + ry; ++i)
              {
                const float* fr = f + static_cast<size_t>(i) * Sw + (Rx - rx);
                float* dr = d + static_cast<size_t>(i) * Sw + (Rx - rx);
                for (int j = 0; j < width; ++j)
                  dr[j] += w * fr[j];
              }
            }
          }
          for (int ch = 0; ch < C; ++ch)
            out.at(ch, r, c) = static_cast<float>(dot(psf.data() + std::min(ch, I.Cp - 1) * S, padded[ch], r, c, rx, ry));
        }
        std::lock_guard<std::mutex> lock(usedMutex);
        for (size_t k = 0; k < nodeUsed.size(); ++k)
          nodeUsed[k] |= localUsed[k];
        for (int i = 0; i < 2; ++i)
        {
          windowMin[i] = std::min(windowMin[i], rowMin[i]);
          windowMax[i] = std::max(windowMax[i], rowMax[i]);
        }
      });
    }
    else
    {
      // Scatter: each source spreads by its own PSF (sources beyond the
      // border are the clamped edge pixels, with their depth and direction).
      // Computed per receiving pixel, so each output is written once.
      // Layered runs this per depth band with the band's coverage and
      // composites back to front.
      const int bands = layered ? nBands : 1;
      std::vector<std::vector<float>> accum(C, std::vector<float>(static_cast<size_t>(W) * H, 0.0f));
      std::vector<std::vector<float>> accumA(layered ? C : 0, std::vector<float>(static_cast<size_t>(W) * H, 0.0f));
      for (int bi = 0; bi < bands; ++bi)
      {
        const int band = layered ? bandOrder[bi] : -1;
        runParallel(static_cast<size_t>(H), [&](size_t rr) {
          const int r = static_cast<int>(rr);
          NodeWeights nw;
          std::vector<double> L(C), A(I.Cp);
          for (int c = 0; c < W; ++c)
          {
            std::fill(L.begin(), L.end(), 0.0);
            std::fill(A.begin(), A.end(), 0.0);
            for (int i = 0; i < Sh; ++i)
            {
              const int sr = r - (i - Ry); // source row for PSF row i
              for (int j = 0; j < Sw; ++j)
              {
                const int sc = c - (j - Rx);
                const int cr = clampi(sr, 0, H - 1), cc = clampi(sc, 0, W - 1);
                if (layered && fw.band[static_cast<size_t>(cr) * W + cc] != band)
                  continue;
                fw.expand(cc, cr, nw);
                for (int cp = 0; cp < I.Cp; ++cp)
                {
                  double p = 0;
                  for (int k = 0; k < nw.count; ++k)
                    p += nw.weight[k] * g.psf(nw.node[k], cp)[static_cast<size_t>(i) * Sw + j];
                  A[cp] += p;
                  for (int ch = cp; ch < C; ch += (I.Cp == 1 ? 1 : C))
                    L[ch] += p * color.at(std::min(ch, color.channels - 1), cr, cc);
                }
              }
            }
            for (int ch = 0; ch < C; ++ch)
            {
              float& o = accum[ch][static_cast<size_t>(r) * W + c];
              if (layered)
              {
                const double a = std::clamp(A[std::min(ch, I.Cp - 1)], 0.0, 1.0);
                float& oa = accumA[ch][static_cast<size_t>(r) * W + c];
                o = static_cast<float>(L[ch] + (1.0 - a) * o);
                oa = static_cast<float>(a + (1.0 - a) * oa);
              }
              else
                o = static_cast<float>(L[ch]);
            }
          }
        });
      }
      for (int ch = 0; ch < C; ++ch)
        for (size_t i = 0; i < accum[ch].size(); ++i)
          out.channel(ch)[i] = layered ? normaliseCoverage(accum[ch][i], accumA[ch][i]) : accum[ch][i];
      // Nodes used: those of every pixel (sources include the clamped edges).
      NodeWeights nw;
      for (int r = 0; r < H; ++r)
        for (int c = 0; c < W; ++c)
        {
          fw.expand(c, r, nw);
          for (int k = 0; k < nw.count; ++k)
            nodeUsed[nw.node[k]] = 1;
        }
    }
  }
  else
  {
    // --- tiled FFT: exact (fft) or low-rank ----------------------------------
    const int N = I.N;
    const bool lowRank = I.lowRank;
    const int K = I.K;
    // Each tile is convolved over the largest own support of the nodes that
    // weigh in it (at the grid's eps), on the smallest transform that holds
    // the tile with that apron: sharp regions of the field cost less. The
    // low-rank basis mixes every node, so it keeps the common support.
    const bool ownSupports =
      !lowRank && g.nodeRadiusX.size() == g.nodeCount() && g.nodeRadiusY.size() == g.nodeCount();
    I.startFrame();

    const std::vector<Tile> regionTiles =
      whole ? std::vector<Tile>() : I.planTiles(N - Sw + 1, N - Sh + 1, ox, oy, W, H);
    const std::vector<Tile>& tiles = whole ? I.tiles : regionTiles;
    tilesUsed = tiles.size();
    std::vector<std::array<int, 4>> tileShape(tiles.size()); // support w, h; transform rows, cols
    runParallel(tiles.size(), [&](size_t ti) {
      const Tile t = tiles[ti];
      std::vector<char> localUsed(g.nodeCount(), 0);
      // The nodes that weigh in the tile: those of its pixels (gather) or of
      // the sources whose light can reach it within the common support
      // (scatter), clamped edge sources included.
      std::vector<char> present(g.nodeCount(), 0);
      std::vector<int> nodes;
      {
        const int px0 = fwdScatter ? t.x0 - Rx : t.x0, py0 = fwdScatter ? t.y0 - Ry : t.y0;
        const int pw = fwdScatter ? t.w + Sw - 1 : t.w, ph = fwdScatter ? t.h + Sh - 1 : t.h;
        NodeWeights nw;
        for (int r = 0; r < ph; ++r)
          for (int c = 0; c < pw; ++c)
          {
            fw.expand(px0 + c, py0 + r, nw);
            for (int k = 0; k < nw.count; ++k)
              if (!present[nw.node[k]])
              {
                present[nw.node[k]] = 1;
                nodes.push_back(nw.node[k]);
              }
          }
      }
      if (!mOptions.prune)
      {
        // Unpruned: every node of the grid, whether its weight is zero here or not.
        nodes.resize(g.nodeCount());
        for (size_t k = 0; k < nodes.size(); ++k)
          nodes[k] = static_cast<int>(k);
      }
      std::sort(nodes.begin(), nodes.end()); // a fixed order: same bits whatever the schedule
      for (int n : nodes)
        localUsed[n] = 1;
      // The tile's support. A scatter source farther than rx from the tile
      // belongs to a node of support below that distance, so its light stops
      // short of the tile.
      const bool tileSupport = ownSupports && mOptions.prune;
      int rx = tileSupport ? 0 : Rx, ry = tileSupport ? 0 : Ry;
      for (size_t k = 0; tileSupport && k < nodes.size(); ++k)
      {
        rx = std::max(rx, g.nodeRadiusX[nodes[k]]);
        ry = std::max(ry, g.nodeRadiusY[nodes[k]]);
      }
      const int bw = t.w + 2 * rx, bh = t.h + 2 * ry; // block with its apron
      // A circular convolution of the block with a kernel of half-width rx
      // is exact on the tile when the transform is at least bw wide.
      // Unpruned models everything: the common support on the engine's
      // transform in every tile.
      const int NR = mOptions.prune ? I.transformSide(bh) : N, NW = mOptions.prune ? I.transformSide(bw) : N;
      tileShape[ti] = { 2 * rx + 1, 2 * ry + 1, NR, NW };
      const size_t NN = static_cast<size_t>(NR) * NW, NC = static_cast<size_t>(NR) * (NW / 2 + 1);
      const FFTPlans plans = plansFor(NR, NW);
      FFTWBuffer<float> real(NN);
      FFTWBuffer<fftwf_complex> spec(NC);
      std::vector<std::vector<std::complex<float>>> F;
      // Expanded weights of the block's pixels (clamped sources for scatter,
      // the tile itself for gather).
      const int ex0 = fwdScatter ? t.x0 - rx : t.x0, ey0 = fwdScatter ? t.y0 - ry : t.y0;
      const int ew = fwdScatter ? bw : t.w, eh = fwdScatter ? bh : t.h;
      const size_t npix = static_cast<size_t>(ew) * eh;
      // Low-rank weights mix every node, so they are summed once for all
      // basis terms: lowMaps[(ki * Cp + cp) * npix + p].
      std::vector<float> lowMaps(lowRank ? static_cast<size_t>(K) * I.Cp * npix : 0, 0.0f);
      if (lowRank)
      {
        NodeWeights nw;
        for (int r = 0; r < eh; ++r)
          for (int c = 0; c < ew; ++c)
          {
            fw.expand(ex0 + c, ey0 + r, nw);
            const size_t p = static_cast<size_t>(r) * ew + c;
            for (int k = 0; k < nw.count; ++k)
              for (int cp = 0; cp < I.Cp; ++cp)
              {
                const double* a = I.coeff[cp].data() + static_cast<size_t>(nw.node[k]) * K;
                for (int ki = 0; ki < K; ++ki)
                  lowMaps[(static_cast<size_t>(ki) * I.Cp + cp) * npix + p] += static_cast<float>(nw.weight[k] * a[ki]);
              }
          }
      }
      // Kernel list and, per kernel and PSF channel, the weight of each
      // expanded pixel.
      const size_t nk = lowRank ? static_cast<size_t>(K) : nodes.size();
      // Weight maps over the expanded pixels. A node's weight is the product
      // of its column, row and depth factors, filled in one sequential pass
      // per node.
      std::vector<float> nodeMap(lowRank ? 0 : npix), colFactor(ew);
      auto factor = [](const AxisWeight& a, int idx) {
        return (a.i0 == idx ? 1.0f - a.t : 0.0f) + (a.i0 + 1 == idx ? a.t : 0.0f);
      };
      size_t mappedKernel = static_cast<size_t>(-1);
      auto weightMap = [&](size_t ki, int cp) -> const float* {
        if (lowRank)
          return lowMaps.data() + (ki * I.Cp + cp) * npix;
        if (mappedKernel == ki)
          return nodeMap.data();
        const int node = nodes[ki];
        const int hc = node % fw.nh, vc = (node / fw.nh) % fw.nv, dc = node / (fw.nh * fw.nv);
        for (int c = 0; c < ew; ++c)
          colFactor[c] = factor(fw.col[clampi(ex0 + c, 0, W - 1)], hc);
        for (int r = 0; r < eh; ++r)
        {
          const int cr = clampi(ey0 + r, 0, H - 1);
          const float rowFactor = factor(fw.row[cr], vc);
          float* dst = nodeMap.data() + static_cast<size_t>(r) * ew;
          if (rowFactor == 0.0f)
          {
            std::fill(dst, dst + ew, 0.0f);
            continue;
          }
          const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(cr) * W;
          for (int c = 0; c < ew; ++c)
            dst[c] = colFactor[c] == 0.0f ? 0.0f
                                          : rowFactor * colFactor[c] * factor(depthRow[clampi(ex0 + c, 0, W - 1)], dc);
        }
        mappedKernel = ki;
        return nodeMap.data();
      };
      auto kernelSpectrum = [&](size_t ki, int cp) {
        return I.spectrum(lowRank ? ki : static_cast<size_t>(nodes[ki]), cp, NR, NW, ry, rx);
      };
      // Complex products on interleaved float pairs (SimdKernels.h: the
      // processor's widest vector path; std::complex's operator* goes
      // through a NaN-checking library call without -ffast-math).
      auto multiplyInto = [&](const std::complex<float>* a, const std::vector<std::complex<float>>& k,
                            std::complex<float>* dst, bool accumulate) {
        complexMultiply(reinterpret_cast<const float*>(a), reinterpret_cast<const float*>(k.data()),
          reinterpret_cast<float*>(dst), NC, accumulate);
      };
      auto toComplex = [](fftwf_complex* p) { return reinterpret_cast<std::complex<float>*>(p); };

      if (!fwdScatter)
      {
        // Gather: one forward transform per colour channel, then per kernel
        // one inverse per channel, weighted by the receiving pixels.
        F.assign(C, std::vector<std::complex<float>>(NC));
        for (int ch = 0; ch < C; ++ch)
        {
          Channel src{ color.channel(std::min(ch, color.channels - 1)), W, H };
          std::fill(real.p, real.p + NN, 0.0f);
          for (int r = 0; r < bh; ++r)
            src.copyRow(t.y0 - ry + r, t.x0 - rx, bw, real.p + static_cast<size_t>(r) * NW);
          fftwf_execute_dft_r2c(plans.forward, real.p, spec.p);
          std::copy(toComplex(spec.p), toComplex(spec.p) + NC, F[ch].begin());
        }
        std::vector<float> acc(static_cast<size_t>(C) * t.w * t.h, 0.0f);
        for (size_t ki = 0; ki < nk; ++ki)
        {
          for (int ch = 0; ch < C; ++ch)
          {
            const int cp = std::min(ch, I.Cp - 1);
            const float* wmap = weightMap(ki, cp);
            multiplyInto(F[ch].data(), kernelSpectrum(ki, cp)->data, toComplex(spec.p), false);
            fftwf_execute_dft_c2r(plans.backward, spec.p, real.p);
            float* a = acc.data() + static_cast<size_t>(ch) * t.w * t.h;
            for (int r = 0; r < t.h; ++r)
            {
              const float* src = real.p + static_cast<size_t>(r + ry) * NW + rx;
              const float* w = wmap + static_cast<size_t>(r) * t.w;
              multiplyAdd(a + static_cast<size_t>(r) * t.w, w, src, static_cast<size_t>(t.w));
            }
          }
        }
        for (int ch = 0; ch < C; ++ch)
          for (int r = 0; r < t.h; ++r)
            for (int c = 0; c < t.w; ++c)
              out.at(ch, t.y0 + r, t.x0 + c) =
                std::max(0.0f, acc[(static_cast<size_t>(ch) * t.h + r) * t.w + c]);
      }
      else
      {
        // Scatter: per kernel one forward transform of the weighted sources
        // per channel, products summed in the frequency domain, one inverse
        // per channel. Layered: per depth band with its coverage.
        const int bands = layered ? nBands : 1;
        std::vector<std::vector<std::complex<float>>> accL(C, std::vector<std::complex<float>>(NC));
        std::vector<std::vector<std::complex<float>>> accA(layered ? I.Cp : 0, std::vector<std::complex<float>>(NC));
        std::vector<float> result(static_cast<size_t>(C) * t.w * t.h, 0.0f);
        std::vector<float> resultA(layered ? result.size() : 0, 0.0f);
        std::vector<float> bandMask(static_cast<size_t>(bw) * bh, 1.0f);
        for (int bi = 0; bi < bands; ++bi)
        {
          const int band = layered ? bandOrder[bi] : -1;
          if (layered)
          {
            bool any = false;
            for (int r = 0; r < bh; ++r)
              for (int c = 0; c < bw; ++c)
              {
                const int cr = clampi(ey0 + r, 0, H - 1), cc = clampi(ex0 + c, 0, W - 1);
                const bool in = fw.band[static_cast<size_t>(cr) * W + cc] == band;
                bandMask[static_cast<size_t>(r) * bw + c] = in ? 1.0f : 0.0f;
                any |= in;
              }
            if (!any)
              continue;
          }
          for (auto& a : accL)
            std::fill(a.begin(), a.end(), std::complex<float>(0));
          for (auto& a : accA)
            std::fill(a.begin(), a.end(), std::complex<float>(0));
          std::vector<float> wmap(static_cast<size_t>(bw) * bh);
          for (size_t ki = 0; ki < nk; ++ki)
          {
            for (int cp = 0; cp < I.Cp; ++cp)
            {
              bool nonzero = false;
              const float* wk = weightMap(ki, cp);
              for (size_t p = 0; p < wmap.size(); ++p)
              {
                wmap[p] = wk[p] * bandMask[p];
                nonzero |= wmap[p] != 0.0f;
              }
              if (!nonzero)
                continue;
              const auto kernelSpec = kernelSpectrum(ki, cp);
              const auto& ks = kernelSpec->data;
              for (int ch = cp; ch < C; ch += (I.Cp == 1 ? 1 : C))
              {
                Channel src{ color.channel(std::min(ch, color.channels - 1)), W, H };
                std::fill(real.p, real.p + NN, 0.0f);
                for (int r = 0; r < bh; ++r)
                  for (int c = 0; c < bw; ++c)
                    real.p[static_cast<size_t>(r) * NW + c] =
                      wmap[static_cast<size_t>(r) * bw + c] * src.at(ey0 + r, ex0 + c);
                fftwf_execute_dft_r2c(plans.forward, real.p, spec.p);
                multiplyInto(toComplex(spec.p), ks, accL[ch].data(), true);
              }
              if (layered)
              {
                std::fill(real.p, real.p + NN, 0.0f);
                for (int r = 0; r < bh; ++r)
                  for (int c = 0; c < bw; ++c)
                    real.p[static_cast<size_t>(r) * NW + c] = wmap[static_cast<size_t>(r) * bw + c];
                fftwf_execute_dft_r2c(plans.forward, real.p, spec.p);
                multiplyInto(toComplex(spec.p), ks, accA[cp].data(), true);
              }
            }
          }
          std::vector<float> coverage;
          if (layered)
          {
            coverage.assign(static_cast<size_t>(I.Cp) * t.w * t.h, 0.0f);
            for (int cp = 0; cp < I.Cp; ++cp)
            {
              std::copy(accA[cp].begin(), accA[cp].end(), toComplex(spec.p));
              fftwf_execute_dft_c2r(plans.backward, spec.p, real.p);
              for (int r = 0; r < t.h; ++r)
                for (int c = 0; c < t.w; ++c)
                  coverage[(static_cast<size_t>(cp) * t.h + r) * t.w + c] =
                    std::clamp(real.p[static_cast<size_t>(r + ry) * NW + c + rx], 0.0f, 1.0f);
            }
          }
          for (int ch = 0; ch < C; ++ch)
          {
            std::copy(accL[ch].begin(), accL[ch].end(), toComplex(spec.p));
            fftwf_execute_dft_c2r(plans.backward, spec.p, real.p);
            for (int r = 0; r < t.h; ++r)
              for (int c = 0; c < t.w; ++c)
              {
                const float L = std::max(0.0f, real.p[static_cast<size_t>(r + ry) * NW + c + rx]);
                const size_t at = (static_cast<size_t>(ch) * t.h + r) * t.w + c;
                float& o = result[at];
                if (layered)
                {
                  const float a = coverage[(static_cast<size_t>(std::min(ch, I.Cp - 1)) * t.h + r) * t.w + c];
                  o = L + (1.0f - a) * o;
                  resultA[at] = a + (1.0f - a) * resultA[at];
                }
                else
                  o = L;
              }
          }
        }
        for (int ch = 0; ch < C; ++ch)
          for (int r = 0; r < t.h; ++r)
            for (int c = 0; c < t.w; ++c)
            {
              const size_t at = (static_cast<size_t>(ch) * t.h + r) * t.w + c;
              out.at(ch, t.y0 + r, t.x0 + c) = layered ? normaliseCoverage(result[at], resultA[at]) : result[at];
            }
      }
      std::lock_guard<std::mutex> lock(usedMutex);
      for (size_t k = 0; k < nodeUsed.size(); ++k)
        nodeUsed[k] |= localUsed[k];
    });
    windowMin = { Sw, Sh };
    windowMax = { 0, 0 };
    transformMin = N;
    for (const auto& ts : tileShape)
    {
      windowMin = { std::min(windowMin[0], ts[0]), std::min(windowMin[1], ts[1]) };
      windowMax = { std::max(windowMax[0], ts[0]), std::max(windowMax[1], ts[1]) };
      transformMin = std::min({ transformMin, ts[2], ts[3] });
    }
  }

  if (stats)
  {
    stats->method = mMethod;
    stats->weightsSeconds = weightsSeconds;
    stats->convolveSeconds = since(t1);
    stats->totalSeconds = since(t0);
    stats->clampedAngleShare = static_cast<double>(angleClamped) / (static_cast<double>(W) * H);
    stats->clampedDepthShare = static_cast<double>(depthClamped) / (static_cast<double>(W) * H);
    stats->nodesUsed = static_cast<size_t>(std::count(nodeUsed.begin(), nodeUsed.end(), 1));
    stats->planesUsed.clear();
    for (size_t d = 0; d < planeUsed.size(); ++d)
      if (planeUsed[d])
        stats->planesUsed.push_back(d);
    stats->tiles = tilesUsed;
    stats->fftSize = mMethod == BlurMethod::Direct ? 0 : I.N;
    stats->fftSizeMin = mMethod == BlurMethod::Direct ? 0 : transformMin;
    stats->supportWidthPx = { windowMin[0], windowMax[0] };
    stats->supportHeightPx = { windowMin[1], windowMax[1] };
    stats->rank = I.lowRank ? I.K : 0;
    stats->lowRankErrorBound = mLowRankBound;
  }
  return out;
}

} // namespace lenssim
