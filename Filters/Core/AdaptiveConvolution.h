#pragma once
// Adaptive (`--method adaptive --tolerance T`): how each tile of the tiled
// engine (FFTConvolution.cxx) runs within the tolerance. Per tile, from its
// nodes and the colours it gathers: flat (no convolution), in space, on the
// fewest terms of its own basis (of its nodes, or of the box of PSFs its
// pixels mix), on its colour axes, or exact; the proven bound of each is
// in Documentation/Convolution.md. chooseAdaptiveTile decides; the tiled
// engine runs what it decided. Internal, as ConvolutionMethods.h.
#include "ConvolutionMethods.h"

#include <Eigen/Dense>

#include <array>
#include <memory>
#include <vector>

namespace lenssim
{
// How many terms of its basis a tile takes, per PSF channel, and the bound
// they give (relative to the frame's max |colour| M).
//
// Gather: a pixel's error is its colours over the tile's window convolved
// with R, the convex mix of its nodes' residuals. With the colours in
// [lo, hi] there (the tile and its apron), write them mid + d with |d| <=
// (hi - lo) / 2: the error is at most (hi - lo) / 2 |R|_1 + |mid| |sum R|, a
// convex function of R, so at most its largest value at a node, and at most
// (hi - lo) / 2 max_j |R_j|_1 + |mid| max_j |sum R_j|. A flat tile (hi = lo)
// needs few terms; a tile spanning black to white, (|R|_1 + |sum R|) / 2.
// Scatter: a pixel receives every node's light once, at most M sum_j |R_j|_1.
// Gather with kept sums (`keepSums`): a channel's K terms may take the
// coefficients that keep each PSF's sum (LocalBasis::termSum), whose
// residuals sum to zero, where their bound is the smaller: the |mid| term
// then vanishes and only the range costs. The bound's proof is unchanged:
// those coefficients are linear in the PSF too, so a pixel's residual is
// the convex mix of its nodes' (or multilinear over its box's corners).
struct TileTerms
{
  std::vector<int> channelK; // per PSF channel; n: that channel is exact
  std::vector<char> keepSum; // per PSF channel: its terms take kept-sum coefficients
  int K = 0;                 // the most of any channel
  double bound = 0;
  bool exact = true; // the bases save too little: run the nodes
};

// A tile's plan on its colour axes: per axis -1 (exact: the nodes) or its
// terms, whether they keep sums, the bound on every colour channel, and the
// cost in whole transforms per tile (forwards included).
struct AxesTerms
{
  std::vector<int> K; // 0: the axis is flat (FlatAxis), no transform at all
  std::vector<char> keepSum;
  double bound = 0;
  double cost = 0;
};

// An axis is flat where its colours vary so little over the block that
// every pixel may take the axis's mid value times the middle of the tile's
// PSF sums (the flat tile's bound, per axis): half l1 + |mid| spread, with
// l1 the largest |PSF|_1 of the tile's nodes over its window and spread
// half the range of their sums. Along the principal axes a tile of two
// colours and their blends varies along the first only: the other two are
// constant, and take neither a forward nor an inverse transform.
struct FlatAxis
{
  double l1 = 0, spread = 0;
};

// How a tile runs, as chooseAdaptiveTile decided. Where nothing is set (no
// basis, not flat, not in space) it runs exact, as fft.
struct AdaptiveTile
{
  AdaptiveTile(int C, int Cp)
    : flatMid(static_cast<size_t>(C), 0.0)
    , flatSum(static_cast<size_t>(Cp), 0.0)
  {
  }
  // The tile's own basis, when it needs fewer terms than nodes.
  std::shared_ptr<const DepthDependentConvolution::Impl::LocalBasis> local;
  TileTerms terms;
  // Gather: the tile on its colour axes (axesTerms), its block's colours
  // along them in axisReal, per axis the forward transform's input (the
  // block, zero-padded to the transform: turned straight into it, a copy
  // less per axis).
  bool onAxes = false;
  bool axesRuledOut = false; // its axes lost before its block was turned (BlurOptions::axesLeastCost)
  std::array<std::unique_ptr<FFTWBuffer<float>>, 3> axisReal;
  AxesTerms axes;
  double axisMid[3] = { 0, 0, 0 }; // per axis, the middle of its colours over the block (flat axes)
  Eigen::Matrix3f axesMatrix;
  bool spatial = false; // gather: the tile convolved in space
  // Gather: the tile's colours are flat enough that every pixel gets the
  // window's mid colour (per colour channel, flatMid) times the middle of
  // its nodes' PSF sums over the tile's window (flatSum, per PSF channel):
  // no convolution at all. flatBound: that bound.
  bool flat = false;
  double flatBound = 0;
  std::vector<double> flatMid, flatSum;
  // Spatial: the column runs [c0, c1) each (group, row) weighs on, those of
  // (group gi, row r) at runs[runStart[gi * t.h + r] ...  runStart[gi * t.h + r + 1]).
  std::vector<std::array<int, 2>> runs;
  std::vector<size_t> runStart;
  std::vector<std::array<int, 2>> groupWindow; // spatial: each group's half-widths (x, y)
};

// How adaptive runs tile t of frame f: `nodes` are those that weigh in it
// (sorted), `groups` them by (h, d) (nodeGroups), (rx, ry) its window;
// `tileSupport`: the window is the largest own support of its nodes (each
// node's own support is known and the frame prunes). Makes (or finds) the
// tile's basis in the engine's cache.
AdaptiveTile chooseAdaptiveTile(DepthDependentConvolution::Impl& I, const ConvolutionFrame& f, const Tile& t,
  const std::vector<int>& nodes, const std::vector<NodeGroup>& groups, int rx, int ry, bool tileSupport);

// Adaptive's colour axes: one way to run an axis, its cost in transforms
// and the bound on its error it gives (relative to the brightest colour);
// K: -1 the nodes, 0 flat, else that many terms.
struct AxisOption
{
  double cost = 0, bound = 0;
  int K = -1;
  bool keepSum = false;
};
// The cheapest choice of one option per axis whose bounds, weighted by
// absA[j][c] = |A(j, c)|, stay within `budget` on every colour channel c:
// the index of each axis's choice in its list, or an empty vector where no
// choice fits.
std::vector<size_t> cheapestAxesPlan(
  const std::array<std::vector<AxisOption>, 3>& options, const double (&absA)[3][3], double budget);
} // namespace lenssim
