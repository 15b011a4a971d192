#pragma once
// Inside the depth-dependent convolution: what its methods share. Each
// method has its own file behind one small interface, convolve(engine,
// frame): DirectConvolution.cxx (direct, the reference), FFTConvolution.cxx
// (the tiled engine: exact fft, and the terms of lowrank and adaptive),
// LowRankConvolution.cxx (lowrank's basis), AdaptiveConvolution.{h,cxx}
// (adaptive: how each of the tiled engine's tiles runs); the weights are in
// ConvolutionWeights.h, the tiling and the kernel spectra here. Not part of
// the engine's API.
#include "ConvolutionWeights.h"
#include "DepthDependentConvolution.h"
#include "FFTWPlans.h"

#include <fftw3.h>

#include <array>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <tuple>
#include <vector>

namespace lenssim
{
struct FFTPlans
{
  fftwf_plan forward = nullptr;  // r2c
  fftwf_plan backward = nullptr; // c2r
};

// Measured plans: planning takes a fraction of a second once per size and
// the transforms run markedly faster than with estimated plans.
inline FFTPlans plansFor(int rows, int cols)
{
  return { fftwPlan(FFTKind::RealToComplex2D, rows, cols, true), fftwPlan(FFTKind::ComplexToReal2D, rows, cols, true) };
}

// An allocator of 64-byte aligned storage (a cache line; the widest vector).
template <typename T>
struct LineAligned
{
  using value_type = T;
  LineAligned() = default;
  template <typename U>
  LineAligned(const LineAligned<U>&) noexcept
  {
  }
  T* allocate(size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(64))); }
  void deallocate(T* p, size_t) noexcept { ::operator delete(p, std::align_val_t(64)); }
  template <typename U>
  bool operator==(const LineAligned<U>&) const noexcept
  {
    return true;
  }
  template <typename U>
  bool operator!=(const LineAligned<U>&) const noexcept
  {
    return false;
  }
};

// The transform buffers a thread gave back, for its next ones: a tile takes
// a dozen (its block, spectra, column and row passes) of the same few sizes
// as the tile before it, and from the allocator each was a search of its
// bins: the tiles' allocations and frees were 5.6% of an adaptive frame at
// 1024 x 1024 (a profile of BenchConvolution), these buffers a third of it.
// Kept, adaptive ran 1.1 to 1.4% faster at 512 and 1024 (the pool switched
// off and on in one binary), exact fft the same; the tiles' largest maps
// kept here too made no further difference, so they stay vectors.
// Uninitialised, as fftwf_malloc's.
class TransformBufferPool
{
public:
  // A block of at least `bytes` (SIMD-aligned, as fftwf_malloc's; null for
  // none) and its size, to hand back to give.
  static void* take(size_t bytes, size_t& capacity)
  {
    capacity = 0;
    if (bytes == 0)
      return nullptr; // an unused buffer (the passes a tile skips)
    Kept& k = kept();
    size_t best = k.n;
    for (size_t i = 0; i < k.n; ++i)
      if (k.bytes[i] >= bytes && k.bytes[i] <= 2 * bytes && (best == k.n || k.bytes[i] < k.bytes[best]))
        best = i;
    if (best == k.n)
    {
      capacity = bytes;
      return fftwf_malloc(bytes);
    }
    void* p = k.p[best];
    capacity = k.bytes[best];
    k.total -= capacity;
    --k.n;
    k.p[best] = k.p[k.n];
    k.bytes[best] = k.bytes[k.n];
    return p;
  }
  // The bytes this thread keeps (for tests).
  static size_t keptBytes() { return kept().total; }
  static void give(void* p, size_t capacity)
  {
    Kept& k = kept();
    if (p && capacity > 0 && k.n < kMost && k.total + capacity <= kMostBytes)
    {
      k.p[k.n] = p;
      k.bytes[k.n++] = capacity;
      k.total += capacity;
    }
    else
      fftwf_free(p);
  }

private:
  // At most this many, and this much memory, per thread (transforms of
  // 1024 points a side take 4 MB each).
  static constexpr size_t kMost = 32;
  static constexpr size_t kMostBytes = size_t(16) << 20;
  struct Kept
  {
    void* p[kMost] = {};
    size_t bytes[kMost] = {};
    size_t n = 0, total = 0;
    ~Kept()
    {
      for (size_t i = 0; i < n; ++i)
        fftwf_free(p[i]);
    }
  };
  static Kept& kept()
  {
    thread_local Kept k;
    return k;
  }
};

template <typename T>
struct FFTWBuffer
{
  T* p = nullptr;
  size_t capacity = 0;
  explicit FFTWBuffer(size_t n) { p = static_cast<T*>(TransformBufferPool::take(sizeof(T) * n, capacity)); }
  ~FFTWBuffer() { TransformBufferPool::give(p, capacity); }
  FFTWBuffer(const FFTWBuffer&) = delete;
  FFTWBuffer& operator=(const FFTWBuffer&) = delete;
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

// One frame as a method sees it: the inputs and their weights, where the
// result goes, and what the method reports back for the frame's statistics.
struct ConvolutionFrame
{
  const PlanarImage& color;
  const FrameWeights& fw;
  int W, H, C;     // region size, output channels
  int ox, oy;      // region origin in the display
  bool whole;      // the region is the whole display
  BlurMode mode;
  bool prune;
  // Runs body(i) for i < n in parallel batches (progress and abort between them).
  std::function<void(size_t, const std::function<void(size_t)>&)> runParallel;
  PlanarImage& out;
  std::vector<char>& nodeUsed;
  std::mutex& usedMutex;
  // Reported: the PSF windows convolved, the smallest transform, the tiles.
  std::array<int, 2> windowMin{ 0, 0 }, windowMax{ 0, 0 };
  int transformMin = 0;
  size_t tilesUsed = 0;
  // Adaptive: the largest residual bound of a tile's basis, the inverse
  // transforms run and those exact fft would have run, the tiles that ran
  // on their own basis, and those of them on their colour axes.
  double residualBound = 0;
  double maxColour = 0; // adaptive gather: max |colour| of the frame, what the bounds are relative to
  // Adaptive gather: each colour channel's least and greatest value in each
  // kRangeCell x kRangeCell cell of the region, [(ch * cellsY + cy) * cellsX + cx].
  static constexpr int kRangeCell = 16;
  int cellsX = 0, cellsY = 0;
  std::vector<float> cellLo, cellHi;
  size_t inverseUsed = 0, inverseExact = 0, basisTiles = 0, spatialTiles = 0, flatTiles = 0, axesTiles = 0, flatAxes = 0,
         axesRuledOut = 0;
  // Layered: the depth bands (nd + 1) in compositing order, back to front.
  std::vector<int> bandOrder;
  bool layered() const { return mode == BlurMode::Layered; }
  bool scatter() const { return mode != BlurMode::Gather; }
};

// The engine's state across frames: the grid and display, the tiles and
// transform size, the kernels (nodes or the lowrank basis) and their
// spectra, prepared on first use.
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
  // Adaptive: each tile's own basis, by the tile's nodes and window.
  bool adaptive = false;
  double residualBudget = 0; // the tolerance less the crop bound and rounding
  bool spatialTiles = true;  // gather tiles may be convolved in space
  double spatialTransformPointCost = 0.5; // BlurOptions::spatialTransformPointCost
  bool flatTiles = true;     // gather tiles whose colours are flat enough take no convolution
  bool boxBases = true;      // gather tiles inside one angular cell take their box's basis
  bool keptSums = true;      // gather basis tiles may keep each pixel's PSF sum (LocalBasis)
  bool colorAxes = true;     // gather basis tiles may run on their colours' principal axes
  bool axesLeastCost = true; // BlurOptions::axesLeastCost
  // Flat tiles and axes (gather): per node and PSF channel, summed-area
  // tables of the PSF and of |PSF|, (Sw + 1) x (Sh + 1) each, so that a
  // tile's nodes' sums over its window are four lookups each (summed
  // sample by sample per tile they had cost 2% of an adaptive frame).
  std::vector<double> windowSum, windowAbs;
  void prepareWindowSums()
  {
    const size_t stride = static_cast<size_t>(Sw + 1) * (Sh + 1);
    windowSum.assign(g.nodeCount() * Cp * stride, 0.0);
    windowAbs = windowSum;
    for (size_t node = 0; node < g.nodeCount(); ++node)
      for (int cp = 0; cp < Cp; ++cp)
      {
        const float* p = g.psf(node, cp);
        double* s = windowSum.data() + (node * Cp + cp) * stride;
        double* a = windowAbs.data() + (node * Cp + cp) * stride;
        for (int r = 0; r < Sh; ++r)
          for (int c = 0; c < Sw; ++c)
          {
            const size_t at = static_cast<size_t>(r + 1) * (Sw + 1) + c + 1, up = at - (Sw + 1);
            const double v = p[static_cast<size_t>(r) * Sw + c];
            s[at] = v + s[at - 1] + s[up] - s[up - 1];
            a[at] = std::abs(v) + a[at - 1] + a[up] - a[up - 1];
          }
      }
  }
  // The sum and the L1 norm of node's PSF (channel cp) over the window of
  // half-widths (rx, ry) about its centre.
  std::pair<double, double> windowSums(size_t node, int cp, int rx, int ry) const
  {
    const size_t stride = static_cast<size_t>(Sw + 1) * (Sh + 1);
    const size_t x0 = static_cast<size_t>(Rx - rx), x1 = static_cast<size_t>(Rx + rx + 1);
    const size_t y0 = static_cast<size_t>(Ry - ry), y1 = static_cast<size_t>(Ry + ry + 1);
    auto box = [&](const double* t) {
      return t[y1 * (Sw + 1) + x1] - t[y0 * (Sw + 1) + x1] - t[y1 * (Sw + 1) + x0] + t[y0 * (Sw + 1) + x0];
    };
    const size_t at = (node * Cp + cp) * stride;
    return { box(windowSum.data() + at), box(windowAbs.data() + at) };
  }
  // The SVD basis of a tile's n nodes over its window, made once per node
  // set and window; how many terms a tile takes is chosen per frame from its
  // colours (tileTerms in AdaptiveConvolution.cxx).
  //
  // A gather tile inside one angular cell may instead take the basis of its
  // box (boxBasis): the PSFs its pixels actually mix, not its nodes'.
  struct LocalBasis
  {
    std::once_flag once;
    long id = 0; // names its spectra in the cache
    int n = 0;   // terms at most (with n, the kernels it stands for are exact)
    std::vector<int> nodes; // the grid nodes its terms are made of
    // Per PSF channel: term k = sum_j mix[k nodes.size() + j] nodes_j
    // (cropped), and node_j's projection on the terms is sum_k coeff[j n + k]
    // term_k (the first K terms for any K).
    std::vector<std::vector<double>> mix, coeff;
    // Per PSF channel, with k + 1 terms: the largest |R|_1 and |sum R| of
    // what it stands for (a node basis: its nodes; a box basis: its box's
    // corners), and the sum of the |R|_1.
    std::vector<std::vector<double>> l1Max, sumMax, l1Sum;
    // Kept sums (gather): with K terms a kernel P may instead take the
    // coefficients c_k + s_k (sum P - sum_{l<K} c_l s_l) / sum_{l<K} s_l^2,
    // s_k = sum term_k: the least-squares approximation whose sum is P's,
    // so its residual sums to zero. termSum = s_k, nodeSum = sum node_j
    // (cropped), and the largest |R|_1 and |sum R| of those residuals.
    std::vector<std::vector<double>> termSum, nodeSum, l1MaxKept, sumMaxKept;
    // Room for `terms` terms over `nodes`, per PSF channel, zeroed.
    void allocate(int channels, int terms)
    {
      n = terms;
      mix.assign(channels, std::vector<double>(static_cast<size_t>(terms) * nodes.size(), 0.0));
      coeff = mix;
      l1Max.assign(channels, std::vector<double>(terms, 0.0));
      sumMax = l1Max;
      l1Sum = l1Max;
      termSum = l1Max;
      l1MaxKept = l1Max;
      sumMaxKept = l1Max;
      nodeSum.assign(channels, std::vector<double>(nodes.size(), 0.0));
    }
  };
  // A gather tile's box: its angular cell (h0, v0) and the ranges of the
  // pixels' weights toward the cell's far nodes, in 1 / kBoxSteps, widened
  // outward to whole steps: t_h in [a0, a1], t_v in [b0, b1], and per depth
  // cell d the pixels in it have t_d in [c0, c1] (code: h0, v0, a0, a1, b0,
  // b1, then d, c0, c1 per depth cell).
  static constexpr int kBoxSteps = 64;
  using LocalKey = std::tuple<std::vector<int>, int, int, std::vector<int>>; // nodes, rx, ry, box (empty: nodes)
  std::mutex localMutex;
  std::map<LocalKey, std::shared_ptr<LocalBasis>> localBases;
  // Spectra of the kernels cropped to a tile's support, per transform size:
  // prepared on first use and reused across frames. Entries are shared so a
  // tile keeps what it uses while older entries are evicted.
  struct Spectrum
  {
    std::once_flag once;
    // On 64-byte lines, as the transforms' buffers are: the products read
    // it beside them in vectors, and from new[]'s 16-byte alignment half
    // the 32-byte loads (every 64-byte one) crossed a line.
    std::vector<std::complex<float>, LineAligned<std::complex<float>>> data;
    size_t lastFrame = 0; // the last frame that used it
  };
  // basis (-1: a node or the lowrank term; else a tile basis's id), kernel,
  // cp, rows, cols, ry, rx
  using SpectrumKey = std::tuple<long, size_t, int, int, int, int, int>;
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
  // The last frame's weights, for the next frame to fill in place.
  std::mutex weightsMutex;
  std::unique_ptr<FrameWeights> spareWeights;
  // Outputs handed back (recycle): a frame takes one as its output's
  // storage, so that a frame loop writes into memory it already holds.
  std::vector<PlanarImage> spareOutputs;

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
  // about its centre, on a rows x cols transform. With a tile basis, k is its
  // term and `picture` makes the term's Sh x Sw picture.
  std::shared_ptr<const Spectrum> spectrum(size_t k, int cp, int rows, int cols, int ry, int rx,
    const LocalBasis* local = nullptr, const std::function<std::vector<float>()>& picture = {})
  {
    const SpectrumKey key{ local ? local->id : -1L, k, cp, rows, cols, ry, rx };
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
              spectraBytes -= 8.0 * std::get<3>(i->first) * (std::get<4>(i->first) / 2 + 1);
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
      const int half = cols / 2 + 1;
      const fftwf_plan rowPlan = fftwPlan(FFTKind::RealToComplexRow, 1, cols, true);
      const fftwf_plan columnPlan = fftwPlan(FFTKind::ComplexColumnsForward, rows, half, true);
      std::vector<float> made;
      if (local)
        made = picture();
      const float* psf = local ? made.data() : kernel(k, cp);
      // Kernel centre at index 0, wrapped: K[(kr mod rows), (kc mod cols)] =
      // PSF(Ry + kr, Rx + kc). Scaled by 1/(rows cols) for the unnormalised
      // inverse.
      // Only the kernel's 2 ry + 1 rows are non-zero, so the 2D transform's
      // row pass runs on those rows alone (every other row transforms to
      // zeros), then the column pass in place over the entry. FFTW's 2D r2c
      // plan had transformed the rows of zeros too: 21 of 96 rows hold a
      // kernel at adaptive's 1024 x 1024 transforms, and the spectra were
      // the largest part of a first frame's convolution (the same values to
      // float rounding). Each row goes through the row plan's aligned
      // buffers: the entry's rows are not all 16-byte aligned.
      const float scale = 1.0f / (static_cast<float>(rows) * cols);
      FFTWBuffer<float> rowIn(static_cast<size_t>(cols));
      FFTWBuffer<fftwf_complex> rowOut(static_cast<size_t>(half));
      e->data.resize(static_cast<size_t>(rows) * half); // the rows without the kernel: zeros
      for (int r = Ry - ry; r <= Ry + ry; ++r)
      {
        const int kr = r >= Ry ? r - Ry : r - Ry + rows;
        std::fill_n(rowIn.p, cols, 0.0f);
        for (int c = Rx - rx; c <= Rx + rx; ++c)
        {
          const int kc = c >= Rx ? c - Rx : c - Rx + cols;
          rowIn.p[kc] = psf[static_cast<size_t>(r) * Sw + c] * scale;
        }
        fftwf_execute_dft_r2c(rowPlan, rowIn.p, rowOut.p);
        std::copy_n(reinterpret_cast<const std::complex<float>*>(rowOut.p), half,
          e->data.data() + static_cast<size_t>(kr) * half);
      }
      auto* entry = reinterpret_cast<fftwf_complex*>(e->data.data());
      fftwf_execute_dft(columnPlan, entry, entry);
    });
    return e;
  }

  void prepareKernels()
  {
    const double NC = static_cast<double>(N) * (N / 2 + 1);
    spectraLimit = 2 * 8.0 * NC * Cp * kernelCount();
    // Adaptive keeps its tiles' bases too: a few terms per tile; beyond
    // that, spectra are made for the tile alone (slower, same result).
    if (adaptive)
      spectraLimit += 8.0 * NC * Cp * 4.0 * tiles.size();
  }

  // The kept basis of that key, or a new empty one (`made` set) for the
  // caller to fill once.
  std::shared_ptr<LocalBasis> basisSlot(const LocalKey& key, bool* made);
  // Whether an earlier tile or frame made (or is making) the basis of that key.
  bool hasBasis(const LocalKey& key)
  {
    std::lock_guard<std::mutex> lock(localMutex);
    return localBases.count(key) > 0;
  }
  // The basis of a tile's nodes over the window (rx, ry) and its residuals'
  // bounds for every number of terms (AdaptiveConvolution.cxx).
  // `made`: set when this call made it (it was not kept from an earlier tile or frame).
  std::shared_ptr<const LocalBasis> localBasis(const std::vector<int>& nodes, int rx, int ry, bool* made = nullptr);
  // The basis of a tile's box (code as in LocalKey) over the window (rx, ry):
  // the SVD of the PSFs at the box's corners, which every PSF its pixels mix
  // lies between (AdaptiveConvolution.cxx). Its nodes are the cell nodes with a
  // weight at some corner.
  std::shared_ptr<const LocalBasis> boxBasis(const std::vector<int>& box, int nh, int nv, int rx, int ry, bool* made = nullptr);

  // Called at the start of a frame.
  void startFrame()
  {
    std::lock_guard<std::mutex> lock(spectraMutex);
    ++frame;
    evictedThisFrame = false;
  }

  // The transform side for a block of n pixels: the smallest of a ladder of
  // fast sizes (factors 2, 3, 5 and 7; each step at most a fifth larger, so
  // few plans are made), never beyond the engine's transform size N. The
  // steps 56, 72, 120, 144, 240 and 288 came with the exact engine's larger
  // tiles: a block of 130 px took 160 points a side, 144 now (exact fft 1.5
  // to 4% faster on the optometry frame, the 9 x 9 x 8 disk grid and the
  // paper lens, adaptive the same; Benchmarks.md, fifteenth part).
  int transformSide(int n) const
  {
    for (int m : { 8, 12, 16, 20, 24, 32, 40, 48, 56, 64, 72, 80, 96, 112, 120, 128, 144, 160, 192, 224, 240, 256,
           288, 320, 384, 448, 512, 640, 768, 896, 1024, 1280, 1536, 1792, 2048 })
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


// The methods.
void convolveDirect(const DepthDependentConvolution::Impl& I, ConvolutionFrame& f);
void convolveTiled(DepthDependentConvolution::Impl& I, ConvolutionFrame& f);
// Lowrank: the K-term basis of each PSF channel and its coefficients
// (LowRankConvolution.cxx); returns the bound on |error| / max|colour|.
double buildLowRankBasis(DepthDependentConvolution::Impl& I, int rank);

// A tile's nodes (indices into `nodes`) grouped by (h, d): a group's nodes
// differ only in v, so their weights differ only by the row factor row_v(y),
// which the split transforms apply between the column and row passes.
struct NodeGroup
{
  int h, d;
  std::vector<std::pair<size_t, int>> members; // (index in nodes, v)
};
std::vector<NodeGroup> nodeGroups(const std::vector<int>& nodes, int nh, int nv);
// What exact costs a tile per colour channel, in whole 2D transforms
// (FFTConvolution.cxx).
double exactTransformCost(const std::vector<NodeGroup>& groups);

// Which of an axis weight's two nodes weigh, as bits: 1 for node i0 (unless
// t = 1: 1 - t is 0 exactly there only), 2 for i0 + 1 (unless t = 0).
// Without branches: two per pixel, on NaN-aware compares, were 4% of an
// adaptive frame in the node list.
static_assert(sizeof(AxisWeight) % sizeof(int32_t) == 0 && offsetof(AxisWeight, t) == sizeof(int32_t),
  "weighingPlaneBits reads AxisWeight's i0 and t as a strided array of 32-bit words");
inline unsigned weighingPair(const AxisWeight& a)
{
  return static_cast<unsigned>(a.t != 1.0f) | static_cast<unsigned>(a.t != 0.0f) << 1;
}

// A node's factor along one axis: 1 - t for node i0, t for i0 + 1, else 0
// (factorRow, SimdKernels.h, makes a row of them in vectors, the same bits).
inline float nodeFactor(const AxisWeight& a, int idx)
{
  return (a.i0 == idx ? 1.0f - a.t : 0.0f) + (a.i0 + 1 == idx ? a.t : 0.0f);
}
} // namespace lenssim
