#pragma once
// The depth-dependent convolution of paper section 4: every output pixel is
// blurred with the PSF interpolated trilinearly (horizontal angle, vertical
// angle, depth) from the pixel PSF grid. Plain C++.
//
// Methods (Documentation/Convolution.md):
//  - direct: the paper's algorithm as written (per pixel: the 8 enclosing
//    PSFs, trilinear interpolation, convolution). The reference.
//  - fft: the same result through the linear decomposition
//    I = sum_c w_c (color conv PSF_c), on tiles aligned to the angular grid
//    cells, only the nodes whose weight is non-zero in a tile, with PSF
//    spectra prepared once and reused across frames.
//  - lowrank: a K-term PSF basis (SVD of the grid, per channel), K FFT
//    convolutions; an approximation with a stated error bound.
//  - adaptive: fft's tiles, each with the fewest terms of a basis of its own
//    nodes (SVD of the nodes that weigh in the tile) whose proven error bound
//    keeps the frame within a tolerance T; a tile whose terms would not
//    save a fifth of its transforms runs exact. With one PSF for every
//    colour channel a tile may run on the principal axes of its colours,
//    whose minor axes take fewer terms.
// Modes: gather (the paper's: PSF of the receiving pixel), scatter (PSF of the
// source pixel), layered (depth bands composited back to front).
#include "ConvolutionWeights.h"
#include "DisplayGeometry.h"
#include "PixelPSF.h"

#include <array>
#include <functional>
#include <stdexcept>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace lenssim
{
enum class BlurMethod
{
  Auto,
  Direct,
  FFT,
  LowRank,
  Adaptive
};
enum class BlurMode
{
  Gather,
  Scatter,
  Layered
};
const char* blurMethodName(BlurMethod m);
const char* blurModeName(BlurMode m);
BlurMethod parseBlurMethod(const std::string& s); // throws LensError
BlurMode parseBlurMode(const std::string& s);

struct BlurOptions
{
  BlurMethod method = BlurMethod::Auto;
  BlurMode mode = BlurMode::Gather;
  int rank = 8;     // lowrank: basis terms per channel
  int fftSize = 0;  // 0 = choose; else the tile transform size (even)
  // Model only what the frame requires: transform only the nodes whose
  // weight is non-zero somewhere in a tile (default). Off, every node of the
  // grid is transformed in every tile: the same result, for measuring what
  // pruning saves and testing that it is exact.
  bool prune = true;
  // adaptive: the largest |error| / max|colour| allowed against the exact
  // blur of the lens's uncropped PSFs, the crop bound (3 eps) included; > 0.
  // With auto, a tolerance selects adaptive.
  double tolerance = 0;
  // adaptive gather: a tile may be convolved in space (exact over its
  // window) where that costs less than its transforms (default). Off, every
  // tile runs on transforms: for measuring what it saves and testing the
  // bases alone.
  bool spatialTiles = true;
  // adaptive gather: what one point of a tile's transform costs (a whole r2c
  // or c2r with its product and weighting, per log2 of its size) in the
  // spatial correlation's multiply-adds: how space and transforms are
  // weighed. Measured on the optometry frame: 2 was best when the bases
  // were dearer; since the colour axes and their plan, apply of the still
  // frame at T = 1e-3 (7 interleaved runs a value) ran at 512 x 512 0.0064 s
  // at 2 (15 of 72 tiles in space), 0.0060 at 0.5 (none) and no faster below,
  // at 256 x 256 (5 x 5 windows) 0.0021 at 2 (33 in space) and 0.0020 at 0.5
  // (3); render's pan at 512 blurred in 0.0083 s at 2, 0.0077 at 0.5
  // (Benchmarks.md, "The axes' plan"). The tests of the spatial tiles raise
  // it to send tiles there.
  double spatialTransformPointCost = 0.5;
  // adaptive gather: a tile whose colours (over its window) are flat enough
  // for the tolerance takes no convolution: each pixel gets the window's mid
  // colour times its PSF's sum (default); so may a basis tile's colour axis
  // (no transform on it). Off: for testing the others.
  bool flatTiles = true;
  // adaptive gather: a tile inside one angular cell takes the basis of the
  // PSFs its pixels mix (their box of weights; default) rather than of its
  // nodes. Off: for measuring what it saves and testing the node bases.
  bool boxBases = true;
  // adaptive gather: a basis tile's term weights may keep each pixel's PSF
  // sum (its residual then sums to zero: a tile's mean colour costs no
  // error, only its range does), where that bound is the smaller (default).
  // Off: plain projections, for measuring what it saves.
  bool keptSums = true;
  // adaptive gather, one PSF for every colour channel: a basis tile may run
  // on the principal axes of its colours (blur is linear and the same for
  // each channel), where its minor axes, having little range, take fewer
  // terms (default). Off: for measuring what it saves.
  bool colorAxes = true;
  // adaptive gather, with colorAxes: a tile turns its block onto its axes
  // only where the cheapest plan its sampled colours allow beats its own
  // channels (default): the same decisions, without the pass and three
  // transform-sized planes where the axes lose. Off: for testing that.
  bool axesLeastCost = true;
};

// Float rounding in the FFT paths and the float basis, added to the bounds of
// lowrank and adaptive: a measured margin (exact fft against direct at eps 0
// differs by about 1e-6 of the brightest colour), not a proven one.
constexpr double kRoundingMargin = 1e-5;

// The bound on what the PSF energy threshold costs: the common crop drops at
// most eps of each PSF's energy and renormalises (the kernels move by at
// most 2 eps in L1), and the window a pixel (direct) or a tile (fft) is
// convolved over, the own supports of the nodes that weigh there, drops at
// most eps more without renormalising; so the blurred image moves by at most
// 3 eps * max|colour|. That argument is exact for gather (one convex mix of
// node PSFs per pixel). In scatter and layered a pixel sums the kernels of
// different sources, so the strict bound is that times the number of
// distinct nodes whose light reaches it; the tests hold the measured error
// within 3 eps on random scenes and on a lens whose blur varies tenfold.
inline double psfCropErrorBound(double eps)
{
  return 3.0 * eps;
}

// The PSF threshold a tolerance T chooses when none is given: the crop then
// takes a twentieth of T (3 eps = T / 20), the tiles' bases the rest less
// rounding. The lens's PSFs have compact cores, so a smaller eps widens the
// windows little and leaves the bases more room: measured (adaptive, the
// optometry frame at 1024, Benchmarks.md), T / 60 ran 7% faster than T / 6
// at T = 1e-3 and 1e-2, 3% at 1e-4; T / 333 only 1% faster than T / 100.
inline double psfEpsForTolerance(double tolerance)
{
  return tolerance / 60.0;
}
// A command line's --method and --tolerance together: adaptive needs a
// tolerance, the exact methods and lowrank take none. Throws LensError.
void checkToleranceOptions(const std::string& method, bool toleranceGiven);

// What a frame used and how long each stage took.
struct BlurStats
{
  BlurMethod method = BlurMethod::Direct; // the method that ran (auto resolved)
  double weightsSeconds = 0;
  double convolveSeconds = 0;
  double totalSeconds = 0;
  double clampedAngleShare = 0; // pixels whose direction lies outside the grid's angles
  double clampedDepthShare = 0; // pixels whose depth lies outside the grid's depths
  size_t nodesUsed = 0;         // distinct nodes with non-zero weight somewhere
  std::vector<size_t> planesUsed;
  size_t tiles = 0;
  // The PSF windows convolved, in pixels (smallest and largest width and
  // height): per pixel for direct gather, per tile for fft (the own supports
  // of the nodes that weigh there), the common support otherwise.
  std::array<int, 2> supportWidthPx{ 0, 0 }, supportHeightPx{ 0, 0 };
  int fftSize = 0;    // the largest tile transform side
  int fftSizeMin = 0; // the smallest
  int rank = 0;
  double lowRankErrorBound = 0; // lowrank: max |error| / max |colour| bound
  // adaptive: the tolerance asked for and the bound the frame met (crop,
  // largest tile residual and rounding margin: |error| / max|colour|); the
  // inverse transforms run as a share of what exact fft runs, and the tiles
  // that ran on their own basis (the rest ran exact).
  double tolerance = 0;
  double adaptiveErrorBound = 0;
  double adaptiveTransformShare = 0;
  size_t adaptiveBasisTiles = 0;
  size_t adaptiveSpatialTiles = 0; // gather tiles convolved in space (exact over their window)
  size_t adaptiveFlatTiles = 0;    // gather tiles flat enough to take no convolution
  size_t adaptiveAxesTiles = 0;    // basis tiles that ran on their colour axes
  size_t adaptiveFlatAxes = 0;     // their axes flat enough to take no transform (all such tiles together)
  size_t adaptiveAxesRuledOut = 0; // basis tiles whose axes lost before their block was turned (axesLeastCost)
};

// The PSF windows a frame used, in pixels, for people: "21 x 23" or
// "9-21 x 9-23" (smallest-largest width x height).
std::string supportRangeText(const BlurStats& stats);
// What an approximate method promised and met, for people: lowrank's rank
// and bound, adaptive's tolerance, bound and share of exact fft's kernel
// transforms ("" for the exact methods).
std::string approximationText(const BlurStats& stats);

// Converts a z-depth map (distance along the view axis) into distance along
// each pixel's ray, in place: d = z sqrt(1 + xt^2 + yt^2).
void zDepthToDistance(PlanarImage& depth, const DisplayGeometry& display);

// Checks a depth map against the colour image: one channel, same size, every
// value > 0 (inf allowed), no NaN. Throws LensError naming `label` and the
// first bad pixel.
void validateDepth(const PlanarImage& depth, int width, int height, const std::string& label);

struct BlurAborted : std::runtime_error
{
  BlurAborted() : std::runtime_error("blur aborted") {}
};

class DepthDependentConvolution
{
public:
  // `display` must match the frames' size (width x height) and field of view.
  DepthDependentConvolution(std::shared_ptr<const PixelPSFGrid> grid, const DisplayGeometry& display,
    const BlurOptions& options);
  ~DepthDependentConvolution();

  // Blurs one frame: colour (linear, any channel count; with a 3-channel PSF
  // grid a 1-channel image becomes 3), depth (distance along the ray, m).
  // `threads` 0 = all cores. The output is the same bit for bit whatever the
  // thread count.
  PlanarImage apply(const PlanarImage& color, const PlanarImage& depth, BlurStats* stats = nullptr,
    int threads = 0) const;
  // The same for a region of the display: colour and depth hold the pixels
  // from (ox, oy) on; every pixel of the region is computed, colour clamping
  // at the region's border. Pixels at least the PSF radius inside it (or
  // whose region border is the image border) equal the whole-frame result:
  // that is how the VTK filter serves padded update extents. For fft "equal"
  // is to rounding at eps = 0 and within psfCropErrorBound(eps) otherwise:
  // the region's tiles hold other pixels, so their windows may differ.
  // Direct is tiling-free and equals it to rounding.
  PlanarImage applyRegion(const PlanarImage& color, const PlanarImage& depth, int ox, int oy,
    BlurStats* stats = nullptr, int threads = 0) const;
  // Gives back an output of apply() the caller is done with: the next
  // frame writes into its storage (no allocation, no page faults, no zeros;
  // every sample of an output is computed, so its old values never show).
  // For frame loops; optional.
  void recycle(PlanarImage&& image) const;

  // About how many bytes apply() needs for a frame of the display's size with
  // `channels` colour channels on `threads` threads (0 = all cores),
  // spectra included. apply() refuses up front when it exceeds the memory
  // limit (LensIO/MemoryLimit.h).
  double estimateBytes(int channels, int threads = 0) const;

  // The method auto resolves to, for this grid and display.
  BlurMethod resolvedMethod() const { return mMethod; }
  const PixelPSFGrid& grid() const { return *mGrid; }
  const DisplayGeometry& display() const { return mDisplay; }
  // Lowrank: the bound on |error| / max|colour| (sum of the largest L1
  // residual of any node's PSF, per channel maximum).
  double lowRankErrorBound() const { return mLowRankBound; }

  // Progress and abort: called on the calling thread at each tenth of the
  // tiles or rows it sees done, and at the end, with the fraction done;
  // returning false abandons the frame (the items not started are skipped,
  // apply then throws BlurAborted).
  void setProgressCallback(std::function<bool(double)> cb) { mProgress = std::move(cb); }

  // How the work items of a frame's pass run in parallel: the default uses TBB
  // (limited to `threads`); the VTK filter plugs in vtkSMPTools. Items write
  // disjoint outputs, so any scheduler gives the same bits.
  using ParallelFor = std::function<void(size_t begin, size_t end, const std::function<void(size_t)>& body)>;
  void setParallelFor(ParallelFor pf) { mParallelFor = std::move(pf); }

  struct Impl;

private:
  std::shared_ptr<const PixelPSFGrid> mGrid;
  DisplayGeometry mDisplay;
  BlurOptions mOptions;
  BlurMethod mMethod;
  double mLowRankBound = 0;
  std::function<bool(double)> mProgress;
  ParallelFor mParallelFor;
  std::unique_ptr<Impl> mImpl;
};

} // namespace lenssim
