#include "DepthDependentConvolution.h"

#include "ConvolutionMethods.h"
#include "FFTWPlans.h"
#include "LensError.h"
#include "MemoryLimit.h"
#include "SimdKernels.h"

#include <fftw3.h>
#include <tbb/parallel_for.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <iomanip>
#include <sstream>
#include <thread>

namespace lenssim
{
namespace
{
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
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
    case BlurMethod::Adaptive:
      return "adaptive";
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
  for (BlurMethod m : { BlurMethod::Auto, BlurMethod::Direct, BlurMethod::FFT, BlurMethod::LowRank, BlurMethod::Adaptive })
    if (s == blurMethodName(m))
      return m;
  throw LensError("--method '" + s + "': expected auto, direct, fft, lowrank or adaptive");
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

void checkToleranceOptions(const std::string& method, bool toleranceGiven)
{
  if (method == "adaptive" && !toleranceGiven)
    throw LensError("--method adaptive needs --tolerance T (the largest error allowed, relative to the brightest "
                    "colour; e.g. 1e-3)");
  if (toleranceGiven && method != "adaptive" && method != "auto")
    throw LensError("--tolerance is for --method adaptive (or auto); --method " + method + " has no tolerance");
}

std::string approximationText(const BlurStats& s)
{
  std::ostringstream o;
  o << std::setprecision(3);
  if (s.method == BlurMethod::LowRank)
    o << "rank " << s.rank << ", error bound " << s.lowRankErrorBound << " x max colour";
  else if (s.method == BlurMethod::Adaptive)
    o << "tolerance " << s.tolerance << ", error bound " << s.adaptiveErrorBound << " x max colour, "
      << std::fixed << std::setprecision(0) << 100 * s.adaptiveTransformShare << "% of fft's kernel transforms ("
      << s.adaptiveBasisTiles << "/" << s.tiles << " tiles on their own basis (" << s.adaptiveAxesTiles
      << " on colour axes, " << s.adaptiveFlatAxes << " flat axes), " << s.adaptiveSpatialTiles << "/"
      << s.tiles << " in space, " << s.adaptiveFlatTiles << "/" << s.tiles << " flat)";
  return o.str();
}

void zDepthToDistance(PlanarImage& depth, const DisplayGeometry& display)
{
  const double pixel = display.pixelTangent();
  for (int r = 0; r < depth.height; ++r)
  {
    const double yt = display.yTangent(r, pixel);
    for (int c = 0; c < depth.width; ++c)
    {
      const double xt = display.xTangent(c, pixel);
      float& z = depth.at(0, r, c);
      z = static_cast<float>(z * std::sqrt(1 + xt * xt + yt * yt));
    }
  }
}

namespace
{
void validateDepthShape(const PlanarImage& depth, int width, int height, const std::string& label)
{
  if (depth.channels != 1)
    throw LensError(label + ": expected a one-channel depth map, found " + std::to_string(depth.channels) +
      " channels");
  if (depth.width != width || depth.height != height)
    throw LensError(label + ": depth map is " + std::to_string(depth.width) + " x " + std::to_string(depth.height) +
      ", the colour image " + std::to_string(width) + " x " + std::to_string(height) + "; they must match");
}
} // namespace

void validateDepth(const PlanarImage& depth, int width, int height, const std::string& label)
{
  validateDepthShape(depth, width, height, label);
  // Each row counted without a branch (badDepthCount); only a row with a
  // bad depth is searched for it. A test and throw per pixel had cost 0.4
  // ms a frame at 1024 x 1024 on one thread. (apply's reader calls it for
  // the file's name; the engine counts bad depths in its weights' pass,
  // FrameWeights::badDepths, and calls it only to name the first.)
  for (int r = 0; r < height; ++r)
  {
    const float* row = depth.channel(0) + static_cast<size_t>(r) * width;
    if (badDepthCount(row, width) == 0)
      continue;
    for (int c = 0; c < width; ++c)
      if (!(row[c] > 0.0f))
        throw LensError(label + ": depth at pixel (row " + std::to_string(r) + ", col " + std::to_string(c) +
          ") is " + messageNumber(row[c]) + "; depths are distances in metres > 0 (inf for optical infinity)");
  }
}

// ---------------------------------------------------------------------------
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

  // The transform size N (the largest tile's transform): the cheapest of a
  // few candidates by a cost model, FFT ~ N^2 log N per transform and about
  // (C + C n) transforms per tile with n nodes in it (8 at most in gather):
  // 9 N^2 log2 N per tile.
  //
  // Tiles never span an angular cell (planTiles), so a larger N only merges
  // the pieces of a cell: the same nodes on fewer tiles, each with one
  // apron instead of several. Exact and lowrank count each tile at its own
  // transform (the tile and the common support, on transformSide's sizes):
  // on the progressive lens at 1024 x 1024 that takes N = 144 (tiles of one
  // cell) instead of 80 (cells in halves and quarters, 400 tiles instead of
  // 132), and exact fft's convolution ran 11% faster (Benchmarks.md,
  // fifteenth part). Adaptive keeps every tile at N, its former model: its
  // terms and flat tiles follow a tile's colour range, which grows with the
  // tile, and the larger tiles ran it no faster (N = 144: within 2% either
  // way) or 25% slower (160).
  // A tolerance makes auto adaptive; auto's choice between direct and fft
  // needs the cost below.
  mMethod = options.method;
  if (options.tolerance != 0 && !(options.tolerance > 0 && std::isfinite(options.tolerance)))
    throw LensError("--tolerance " + messageNumber(options.tolerance) + ": expected a number > 0");
  if (mMethod == BlurMethod::Auto && options.tolerance > 0)
    mMethod = BlurMethod::Adaptive;
  int bestN = options.fftSize;
  double bestCost = std::numeric_limits<double>::infinity();
  const int Smax = std::max(I.Sw, I.Sh);
  auto tilesCost = [&](int n) {
    if (mMethod == BlurMethod::Adaptive)
      return I.tiles.size() * 9.0 * n * n * std::log2(static_cast<double>(n));
    double cost = 0;
    for (const Tile& t : I.tiles)
    {
      const double rows = I.transformSide(t.h + I.Sh - 1), cols = I.transformSide(t.w + I.Sw - 1);
      cost += 9.0 * rows * cols * 0.5 * std::log2(rows * cols); // N^2 log2 N at rows = cols = N
    }
    return cost;
  };
  if (bestN == 0)
  {
    for (int n : { 32, 48, 64, 80, 96, 112, 128, 144, 160, 192, 224, 256, 320, 384, 512, 640, 768, 1024 })
    {
      if (n < Smax + 8)
        continue;
      I.N = n;
      I.tiles = I.planTiles(n - I.Sw + 1, n - I.Sh + 1, 0, 0, display.width, display.height);
      const double cost = tilesCost(n);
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
  bestCost = tilesCost(I.N);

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
    mLowRankBound = buildLowRankBasis(I, options.rank);
  if (mMethod == BlurMethod::Adaptive)
  {
    if (!(options.tolerance > 0))
      throw LensError("--method adaptive needs --tolerance T > 0 (the largest error allowed, relative to the "
                      "brightest colour)");
    // What is left for the tiles' bases once the crop and rounding have had
    // theirs.
    const double crop = psfCropErrorBound(mGrid->eps);
    I.adaptive = true;
    I.residualBudget = options.tolerance - crop - kRoundingMargin;
    I.spatialTiles = options.spatialTiles;
    I.spatialTransformPointCost = options.spatialTransformPointCost;
    I.flatTiles = options.flatTiles;
    I.boxBases = options.boxBases;
    I.keptSums = options.keptSums;
    I.colorAxes = options.colorAxes;
    I.axesLeastCost = options.axesLeastCost;
    if (I.flatTiles)
      I.prepareWindowSums();
    if (I.residualBudget < 0)
    {
      std::ostringstream m;
      m << "--tolerance " << options.tolerance << " is below what the pixel PSFs already allow: their crop bound "
        << "3 eps = " << crop << " (eps " << mGrid->eps << ") plus the rounding margin " << kRoundingMargin
        << "; give a larger tolerance or prepare the PSFs with a smaller --psf-eps";
      throw LensError(m.str());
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
    // Adaptive's window-sum tables (flat tiles), made once.
    bytes += 8.0 * (I.windowSum.size() + I.windowAbs.size());
  }
  return bytes;
}

PlanarImage DepthDependentConvolution::apply(
  const PlanarImage& color, const PlanarImage& depth, BlurStats* stats, int threads) const
{
  return applyRegion(color, depth, 0, 0, stats, threads);
}

void DepthDependentConvolution::recycle(PlanarImage&& image) const
{
  if (image.data.capacity() == 0)
    return;
  Impl& I = *mImpl;
  std::lock_guard<std::mutex> lock(I.weightsMutex);
  // A frame loop has at most two frames' outputs in flight (one blurred, one
  // being written); more would only hold memory.
  if (I.spareOutputs.size() < 2)
    I.spareOutputs.push_back(std::move(image));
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
  // The depths' values are checked in the weights' pass (badDepths).
  validateDepthShape(depth, W, H, "depth");
  const int C = std::max(color.channels, I.Cp);
  checkMemory(estimateBytes(color.channels, threads),
    "blurring a " + std::to_string(W) + " x " + std::to_string(H) + " frame (" + blurMethodName(mMethod) + ")");

  // The engine's threads for the per-pixel passes outside the tiles (the
  // weights, adaptive's colour ranges): the filter's parallel-for, or an
  // arena of --threads.
  const RowBlocksFor parallelAll = [&](size_t n, const std::function<void(size_t)>& body) {
    if (mParallelFor)
      return mParallelFor(0, n, body);
    const int cores = tbb::info::default_concurrency();
    tbb::task_arena arena(threads > 0 ? std::min(threads, cores) : tbb::task_arena::automatic);
    arena.execute([&] { tbb::parallel_for(size_t(0), n, [&](size_t i) { body(i); }); });
  };
  // The weights' arrays of the last frame, reused (one frame at a time takes
  // them; another at the same time makes its own).
  struct HeldWeights
  {
    Impl& I;
    std::unique_ptr<FrameWeights> fw;
    explicit HeldWeights(Impl& impl) : I(impl)
    {
      std::lock_guard<std::mutex> lock(I.weightsMutex);
      fw = std::move(I.spareWeights);
    }
    ~HeldWeights()
    {
      std::lock_guard<std::mutex> lock(I.weightsMutex);
      I.spareWeights = std::move(fw);
    }
  } held(I);
  if (!held.fw)
    held.fw = std::make_unique<FrameWeights>();
  // Adaptive gather: the colours' range per cell, for each tile's bound
  // (scatter's bound does not depend on the colours). Each band of
  // kRangeCell rows of a channel fills its own cells (cellRanges: in
  // vectors, eight rows at a time): in parallel, the same values whatever
  // the schedule (minima and maxima). NaN colours are passed over (a compare
  // with NaN is false). Made in the weights' pass, a band beside the weights
  // of its rows: a pass of its own over the frame had cost 0.1 to 0.2 ms
  // more a frame at 1024 x 1024.
  const bool colourRanges = mMethod == BlurMethod::Adaptive && mOptions.mode == BlurMode::Gather;
  const int cs = ConvolutionFrame::kRangeCell;
  static_assert(kWeightBlockRows % ConvolutionFrame::kRangeCell == 0, "a block of the weights' rows holds whole bands");
  const int cellsX = colourRanges ? (W + cs - 1) / cs : 0, cellsY = colourRanges ? (H + cs - 1) / cs : 0;
  std::vector<float> cellLo(static_cast<size_t>(cellsX) * cellsY * color.channels, INFINITY);
  std::vector<float> cellHi(cellLo.size(), -INFINITY);
  const auto bandRanges = [&](int r0, int r1) {
    for (int cy = r0 / cs; cy * cs < r1; ++cy)
      for (int ch = 0; ch < color.channels; ++ch)
      {
        const size_t at = (static_cast<size_t>(ch) * cellsY + cy) * cellsX;
        const int b0 = cy * cs, rows = std::min(H, (cy + 1) * cs) - b0;
        cellRanges(color.channel(ch) + static_cast<size_t>(b0) * W, static_cast<size_t>(W), static_cast<size_t>(rows),
          static_cast<size_t>(W), static_cast<size_t>(cs), cellLo.data() + at, cellHi.data() + at);
      }
  };
  frameWeightsInto(*held.fw, GridAxes{ g.hAnglesDeg, g.vAnglesDeg, g.depths, g.depthAxis }, mDisplay, depth, ox, oy,
    mOptions.mode == BlurMode::Layered, parallelAll,
    colourRanges ? std::function<void(int, int)>(bandRanges) : std::function<void(int, int)>());
  if (held.fw->badDepths > 0)
  {
    validateDepth(depth, W, H, "depth"); // names the first
    throw LensError("internal: the weights counted bad depths that validateDepth did not find");
  }
  const FrameWeights& fw = *held.fw;
  const size_t angleClamped = fw.angleClamped, depthClamped = fw.depthClamped;
  const std::vector<char>& planeUsed = fw.planeUsed;
  const double weightsSeconds = since(t0);
  const auto t1 = Clock::now();

  // The output: every method writes each of its samples, so it needs no
  // zeros. A fresh one (12 MB at 1024 x 1024 RGB) was zeroed by the kernel
  // at its first touch and again by the vector, on the calling thread
  // alone; a recycled one of the same size or larger is neither
  // (ARecycledOutputGivesTheSameBits).
  PlanarImage out;
  {
    std::lock_guard<std::mutex> lock(I.weightsMutex);
    if (!I.spareOutputs.empty())
    {
      out = std::move(I.spareOutputs.back());
      I.spareOutputs.pop_back();
    }
  }
  out.reshape(W, H, C);
  size_t tilesUsed = 0;
  std::vector<char> nodeUsed(g.nodeCount(), 0);
  std::mutex usedMutex;
  // The PSF windows convolved (width, height): the common support unless a
  // method narrows it per pixel or per tile.
  std::array<int, 2> windowMin{ I.Sw, I.Sh }, windowMax{ I.Sw, I.Sh };

  auto runParallel = [&](size_t n, const std::function<void(size_t)>& body) {
    // One parallel loop over all the items: the calling thread (which takes
    // part in it) reports progress at each tenth it sees done and notes an
    // abort, after which the items left are skipped. Batches with a barrier
    // between them, as before, left a core idle at the end of each (a new
    // arena each time, too): about 5% of a frame at 512 x 512 spun in TBB.
    const std::thread::id caller = std::this_thread::get_id();
    std::atomic<size_t> done{ 0 };
    std::atomic<bool> aborted{ false };
    size_t reported = 0; // tenths reported, by the calling thread only
    const std::function<void(size_t)> item = [&](size_t i) {
      if (aborted.load(std::memory_order_relaxed))
        return;
      // Once per thread: its arena on 2 MB pages (MemoryLimit.h says why).
      adviseThreadHeap();
      body(i);
      const size_t d = done.fetch_add(1, std::memory_order_relaxed) + 1;
      if (mProgress && std::this_thread::get_id() == caller && d * 10 / n > reported)
      {
        reported = d * 10 / n;
        if (!mProgress(static_cast<double>(d) / n))
          aborted = true;
      }
    };
    if (mParallelFor)
      mParallelFor(0, n, item);
    else
    {
      // More threads than cores only adds TBB warnings; the bits do not
      // depend on it either way.
      const int cores = tbb::info::default_concurrency();
      tbb::task_arena arena(threads > 0 ? std::min(threads, cores) : tbb::task_arena::automatic);
      arena.execute([&] { tbb::parallel_for(size_t(0), n, [&](size_t i) { item(i); }); });
    }
    if (aborted || (mProgress && !mProgress(1.0)))
      throw BlurAborted();
  };
  ConvolutionFrame frame{ color, fw, W, H, C, ox, oy, whole, mOptions.mode, mOptions.prune, runParallel, out, nodeUsed,
    usedMutex };
  frame.windowMin = windowMin;
  frame.windowMax = windowMax;
  if (colourRanges)
  {
    frame.cellsX = cellsX;
    frame.cellsY = cellsY;
    frame.cellLo = std::move(cellLo);
    frame.cellHi = std::move(cellHi);
    float m = 0.0f;
    for (size_t i = 0; i < frame.cellLo.size(); ++i)
      m = std::max({ m, std::fabs(frame.cellLo[i]), std::fabs(frame.cellHi[i]) });
    frame.maxColour = m;
  }
  // Far bands first.
  const int nBands = static_cast<int>(g.nd()) + 1;
  for (int b = 0; b < nBands; ++b)
    frame.bandOrder.push_back(g.depthAxis == DepthAxis::DistanceM ? nBands - 1 - b : b);
  if (mMethod == BlurMethod::Direct)
    convolveDirect(I, frame);
  else
    convolveTiled(I, frame);
  windowMin = frame.windowMin;
  windowMax = frame.windowMax;
  const int transformMin = frame.transformMin;
  tilesUsed = frame.tilesUsed;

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
    stats->tolerance = mMethod == BlurMethod::Adaptive ? mOptions.tolerance : 0;
    stats->adaptiveErrorBound = 0;
    stats->adaptiveTransformShare = 0;
    stats->adaptiveBasisTiles = 0;
    stats->adaptiveSpatialTiles = 0;
    stats->adaptiveFlatTiles = 0;
    stats->adaptiveAxesTiles = 0;
    stats->adaptiveFlatAxes = 0;
    if (mMethod == BlurMethod::Adaptive)
    {
      stats->adaptiveErrorBound = psfCropErrorBound(g.eps) + frame.residualBound + kRoundingMargin;
      stats->adaptiveTransformShare =
        frame.inverseExact > 0 ? static_cast<double>(frame.inverseUsed) / frame.inverseExact : 1.0;
      stats->adaptiveBasisTiles = frame.basisTiles;
      stats->adaptiveSpatialTiles = frame.spatialTiles;
      stats->adaptiveFlatTiles = frame.flatTiles;
      stats->adaptiveAxesTiles = frame.axesTiles;
      stats->adaptiveFlatAxes = frame.flatAxes;
      stats->adaptiveAxesRuledOut = frame.axesRuledOut;
    }
  }
  return out;
}

} // namespace lenssim
