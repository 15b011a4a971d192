// The tiled FFT methods: fft (exact) and lowrank (a K-term PSF basis).
// Tiles aligned to the grid's angular cells; per tile only the nodes whose
// weight is non-zero there, each on the smallest transform that holds the
// tile with its own support's apron; kernel spectra prepared once and reused
// across frames (ConvolutionMethods.h). Gather: one forward transform per
// colour channel, one inverse per node and channel, weighted by the
// receiving pixels. Scatter and layered: the weighted sources transformed
// per node, products summed in the frequency domain. Exact tiles split each
// 2D transform into its row and column passes so that the nodes that differ
// only in their vertical angle share the row pass (nodeGroups).
#include "ConvolutionMethods.h"

#include "LensError.h"
#include "SimdKernels.h"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>

namespace lenssim
{
double buildLowRankBasis(DepthDependentConvolution::Impl& I, int rank)
{
  double bound = 0;
  if (rank < 1)
    throw LensError("--rank " + std::to_string(rank) + ": expected at least 1");
  I.lowRank = true;
  const size_t n = I.g.nodeCount();
  I.K = static_cast<int>(std::min<size_t>(rank, n));
  const size_t S = static_cast<size_t>(I.Sw) * I.Sh;
  I.basis.assign(static_cast<size_t>(I.Cp) * I.K, std::vector<float>(S));
  I.coeff.assign(I.Cp, std::vector<double>(n * I.K));
  bound = 0;
  for (int cp = 0; cp < I.Cp; ++cp)
  {
    // SVD through the Gram matrix of the PSFs (n x n, n = nodes): the
    // left singular vectors are its eigenvectors.
    Eigen::MatrixXd M(n, S);
    for (size_t k = 0; k < n; ++k)
    {
      const float* p = I.g.psf(k, cp);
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
    bound = std::max(bound, channelBound + 1e-5);
  }
  return bound;
}

namespace
{
// The nodes' PSFs (channel cp) cropped to the window (rx, ry), one row each.
Eigen::MatrixXd windowMatrix(
  const DepthDependentConvolution::Impl& I, const std::vector<int>& nodes, int cp, int rx, int ry)
{
  const int w = 2 * rx + 1, h = 2 * ry + 1;
  Eigen::MatrixXd M(static_cast<Eigen::Index>(nodes.size()), static_cast<Eigen::Index>(w) * h);
  for (size_t j = 0; j < nodes.size(); ++j)
  {
    const float* p = I.g.psf(nodes[j], cp);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c)
        M(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(r) * w + c) =
          p[static_cast<size_t>(I.Ry - ry + r) * I.Sw + (I.Rx - rx + c)];
  }
  return M;
}

// With k + 1 terms, the residuals R (one column of Rt per kernel the basis
// stands for): their largest |R|_1 and |sum R|, and the sum of the |R|_1.
// Then those with kept sums (LocalBasis::termSum): the coefficients'
// correction moves a kernel's approximation by (sum R / S) T, with T =
// sum_{l<=k} s_l term_l and S = sum_{l<=k} s_l^2, so its residual is
// R - (sum R / S) T, which sums to zero (up to rounding, which sumMaxKept
// holds). A residual is a column, contiguous, and the kept one an
// expression, not a vector: as rows of R with a vector each, these sums
// were three quarters of making a box basis (180 000 cycles of 240 000).
void recordResiduals(DepthDependentConvolution::Impl::LocalBasis& e, int cp, int k, const Eigen::MatrixXd& Rt,
  const Eigen::VectorXd& T, double S)
{
  for (Eigen::Index j = 0; j < Rt.cols(); ++j)
  {
    const auto r = Rt.col(j);
    const double l1 = r.cwiseAbs().sum(), sum = r.sum();
    e.l1Max[cp][k] = std::max(e.l1Max[cp][k], l1);
    e.sumMax[cp][k] = std::max(e.sumMax[cp][k], std::abs(sum));
    e.l1Sum[cp][k] += l1;
    // Without a term that sums to anything, nothing to keep: as R.
    const double c = S > 0 ? sum / S : 0.0;
    e.l1MaxKept[cp][k] = std::max(e.l1MaxKept[cp][k], (r - c * T).cwiseAbs().sum());
    e.sumMaxKept[cp][k] = std::max(e.sumMaxKept[cp][k], std::abs((r - c * T).sum()));
  }
}

// The term sums for kept sums: s_k, and T and S of recordResiduals.
void addTermSum(DepthDependentConvolution::Impl::LocalBasis& e, int cp, int k, const Eigen::RowVectorXd& term,
  Eigen::VectorXd& T, double& S)
{
  const double sk = term.sum();
  e.termSum[cp][k] = sk;
  T += sk * term.transpose();
  S += sk * sk;
}
} // namespace

std::shared_ptr<DepthDependentConvolution::Impl::LocalBasis> DepthDependentConvolution::Impl::basisSlot(
  const LocalKey& key, bool* made)
{
  std::lock_guard<std::mutex> lock(localMutex);
  // Bases are small (2 n n numbers per channel) but a long sequence of
  // changing depths could make many: start afresh beyond this many.
  if (localBases.size() > 50000)
    localBases.clear();
  auto& slot = localBases[key];
  if (made)
    *made = !slot;
  if (!slot)
  {
    slot = std::make_shared<LocalBasis>();
    static long next = 0;
    slot->id = next++;
  }
  return slot;
}

// Adaptive: the tile's nodes, cropped to its window, as a matrix M (node x
// sample) per channel; its SVD through the Gram matrix M M^T gives the
// orthonormal terms B_k = M^T u_k / s_k, and node j ~ sum_k s_k u_kj B_k.
// The residual R_j of each node at K terms is computed sample by sample from
// M itself, so the bounds are those of the terms the tile convolves with,
// whatever the eigensolver's accuracy (tileTerms says how they are used).
std::shared_ptr<const DepthDependentConvolution::Impl::LocalBasis> DepthDependentConvolution::Impl::localBasis(
  const std::vector<int>& nodes, int rx, int ry, bool* made)
{
  std::shared_ptr<LocalBasis> e = basisSlot(LocalKey{ nodes, rx, ry, {} }, made);
  std::call_once(e->once, [&] {
    const int n = static_cast<int>(nodes.size());
    e->nodes = nodes;
    e->allocate(Cp, n);
    for (int cp = 0; cp < Cp; ++cp)
    {
      const Eigen::MatrixXd M = windowMatrix(*this, nodes, cp, rx, ry);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M * M.transpose());
      for (int j = 0; j < n; ++j)
        e->nodeSum[cp][j] = M.row(j).sum();
      // R = M - sum_{k<K} s_k u_k B_k, term by term (transposed: a node's
      // residual is a column).
      Eigen::MatrixXd Rt = M.transpose();
      Eigen::VectorXd T = Eigen::VectorXd::Zero(M.cols());
      double S = 0;
      for (int k = 0; k < n; ++k)
      {
        const int col = n - 1 - k; // eigenvalues ascend
        const double sigma = std::sqrt(std::max(es.eigenvalues()(col), 0.0));
        const Eigen::VectorXd u = es.eigenvectors().col(col);
        if (sigma > 0)
        {
          const Eigen::RowVectorXd term = (M.transpose() * u / sigma).transpose();
          Rt -= term.transpose() * (sigma * u).transpose();
          addTermSum(*e, cp, k, term, T, S);
          for (int j = 0; j < n; ++j)
          {
            e->mix[cp][static_cast<size_t>(k) * n + j] = u(j) / sigma;
            e->coeff[cp][static_cast<size_t>(j) * n + k] = sigma * u(j);
          }
        }
        recordResiduals(*e, cp, k, Rt, T, S);
      }
    }
  });
  return e;
}

// A box basis. A gather pixel in angular cell (h0, v0) and depth cell d
// mixes the cell's eight nodes with the weights (1 - t or t) of its t_h,
// t_v, t_d, so its PSF P(t_h, t_v, t_d) is multilinear in them; a tile's
// pixels lie in the box of their ranges, and on a tile far smaller than its
// cell, or on one surface, that box is small: the PSFs there differ far less
// than the nodes do. The terms are the SVD of the PSFs at the box's corners
// (at most 8 per depth cell), and a pixel's term weights are its PSF's
// projections on them, sum_j w_j <node_j, term_k>, which lowMaps sums from
// the nodes' coefficients as for a node basis. The residual of a projection
// is linear in the PSF, so multilinear over the box, and its |R|_1 and |sum
// R| are convex along each axis: their largest values over the box are at
// its corners, which l1Max and sumMax hold.
std::shared_ptr<const DepthDependentConvolution::Impl::LocalBasis> DepthDependentConvolution::Impl::boxBasis(
  const std::vector<int>& box, int nh, int nv, int rx, int ry, bool* made)
{
  std::shared_ptr<LocalBasis> e = basisSlot(LocalKey{ {}, rx, ry, box }, made);
  std::call_once(e->once, [&] {
    const int h0 = box[0], v0 = box[1];
    const double step = 1.0 / kBoxSteps;
    const int nd = static_cast<int>(g.nodeCount()) / (nh * nv);
    // Each corner as (node, weight) pairs.
    std::vector<std::vector<std::pair<int, double>>> corners;
    auto ends = [](int lo, int hi) { return lo == hi ? std::vector<int>{ lo } : std::vector<int>{ lo, hi }; };
    for (size_t i = 6; i + 2 < box.size(); i += 3)
    {
      const int d = box[i];
      for (int ta : ends(box[2], box[3]))
        for (int tb : ends(box[4], box[5]))
          for (int tc : ends(box[i + 1], box[i + 2]))
          {
            std::vector<std::pair<int, double>> corner;
            for (int c = 0; c < 2; ++c)
              for (int b = 0; b < 2; ++b)
                for (int a = 0; a < 2; ++a)
                {
                  const double w = (a ? ta * step : 1 - ta * step) * (b ? tb * step : 1 - tb * step) *
                    (c ? tc * step : 1 - tc * step);
                  if (w == 0)
                    continue;
                  if (h0 + a >= nh || v0 + b >= nv || d + c >= nd)
                    throw LensError("internal: a tile's box reaches beyond the grid");
                  corner.emplace_back(((d + c) * nv + v0 + b) * nh + h0 + a, w);
                }
            corners.push_back(std::move(corner));
          }
    }
    for (const auto& corner : corners)
      for (const auto& nw : corner)
        e->nodes.push_back(nw.first);
    std::sort(e->nodes.begin(), e->nodes.end());
    e->nodes.erase(std::unique(e->nodes.begin(), e->nodes.end()), e->nodes.end());
    const int nb = static_cast<int>(e->nodes.size()), m = static_cast<int>(corners.size());
    Eigen::MatrixXd Wc = Eigen::MatrixXd::Zero(m, nb); // corner x node weights
    for (int c = 0; c < m; ++c)
      for (const auto& nw : corners[c])
        Wc(c, std::lower_bound(e->nodes.begin(), e->nodes.end(), nw.first) - e->nodes.begin()) += nw.second;
    const int n = std::min(m, nb);
    e->allocate(Cp, n);
    for (int cp = 0; cp < Cp; ++cp)
    {
      const Eigen::MatrixXd M = windowMatrix(*this, e->nodes, cp, rx, ry);
      const Eigen::MatrixXd P = Wc * M; // the corners' PSFs
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P * P.transpose());
      for (int j = 0; j < nb; ++j)
        e->nodeSum[cp][j] = M.row(j).sum();
      Eigen::MatrixXd Rt = P.transpose(); // a corner's residual is a column
      Eigen::VectorXd T = Eigen::VectorXd::Zero(M.cols());
      double S = 0;
      for (int k = 0; k < n; ++k)
      {
        const int col = m - 1 - k; // eigenvalues ascend
        const double sigma = std::sqrt(std::max(es.eigenvalues()(col), 0.0));
        if (sigma > 1e-12 * std::sqrt(std::max(es.eigenvalues()(m - 1), 0.0)))
        {
          const Eigen::VectorXd u = es.eigenvectors().col(col);
          const Eigen::VectorXd mixK = Wc.transpose() * u / sigma; // term k over the nodes
          const Eigen::RowVectorXd term = mixK.transpose() * M;
          // Projections: the nodes' (what the pixels' term weights sum) and
          // the corners' (what the bound is of), by the same formula.
          const Eigen::VectorXd nodeCoeff = M * term.transpose();
          Rt -= term.transpose() * (P * term.transpose()).transpose();
          addTermSum(*e, cp, k, term, T, S);
          for (int j = 0; j < nb; ++j)
          {
            e->mix[cp][static_cast<size_t>(k) * nb + j] = mixK(j);
            e->coeff[cp][static_cast<size_t>(j) * n + k] = nodeCoeff(j);
          }
        }
        recordResiduals(*e, cp, k, Rt, T, S);
      }
    }
  });
  return e;
}

namespace
{
// A tile's nodes (indices into `nodes`) grouped by (h, d): a group's nodes
// differ only in v, so their weights differ only by the row factor row_v(y),
// which the split transforms apply between the column and row passes.
struct NodeGroup
{
  int h, d;
  std::vector<std::pair<size_t, int>> members; // (index in nodes, v)
};
std::vector<NodeGroup> nodeGroups(const std::vector<int>& nodes, int nh, int nv)
{
  // Room reserved up front: a tile's lists are short, but made per tile,
  // and grown a push at a time they were the tile loop's most frequent
  // allocations (with the axes' plans below).
  std::vector<NodeGroup> groups;
  groups.reserve(nodes.size());
  for (size_t k = 0; k < nodes.size(); ++k)
  {
    const int node = nodes[k], h = node % nh, d = node / (nh * nv);
    auto it = std::find_if(groups.begin(), groups.end(), [&](const NodeGroup& g) { return g.h == h && g.d == d; });
    if (it == groups.end())
    {
      it = groups.insert(groups.end(), NodeGroup{ h, d, {} });
      it->members.reserve(static_cast<size_t>(nv));
    }
    it->members.emplace_back(k, (node / nh) % nv);
  }
  return groups;
}

// What exact costs a tile per colour channel, in whole 2D transforms (the
// inverses of gather, the forwards of scatter): a node alone in its (h, d)
// group takes one; a group of m nodes takes m column passes and one row pass
// (convolveTiled). Measured on 96 to 640 point transforms (FFTW, this
// machine): a column pass with its product and row-weighted sum about 0.6 of
// a whole transform, a row pass about 0.4.
double exactTransformCost(const std::vector<NodeGroup>& groups)
{
  double cost = 0;
  for (const NodeGroup& g : groups)
  {
    const double m = static_cast<double>(g.members.size());
    cost += m == 1 ? 1.0 : 0.6 * m + 0.4;
  }
  return cost;
}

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

// One channel's share of that: the fewest terms K < n of basis b (PSF
// channel cp) whose bound for colours of half-range `half` and |mid| `mid`
// stays within `budget` (relative to maxColour), whether they keep sums,
// and the bound; K = n (bound 0) when none does.
struct ChannelTerms
{
  int K = 0;
  bool keepSum = false;
  double bound = 0;
};
// The bound of k terms of basis b (PSF channel cp) for colours of
// half-range `half` and |mid| `mid`, relative to the brightest colour
// (`scale` = 1 / maxColour): the smaller of the plain projections' and, in
// gather with keepSums, the kept sums'; keepSum says which.
ChannelTerms termsBound(const DepthDependentConvolution::Impl::LocalBasis& b, int cp, int k, double half, double mid,
  bool scatter, bool keepSums, double scale)
{
  const double plain =
    scatter ? b.l1Sum[cp][k - 1] : (half * b.l1Max[cp][k - 1] + mid * b.sumMax[cp][k - 1]) * scale;
  const double kept =
    scatter || !keepSums ? plain : (half * b.l1MaxKept[cp][k - 1] + mid * b.sumMaxKept[cp][k - 1]) * scale;
  return { k, kept < plain, std::min(plain, kept) };
}

ChannelTerms channelTerms(const DepthDependentConvolution::Impl::LocalBasis& b, int cp, double half, double mid,
  bool scatter, bool keepSums, double maxColour, double budget)
{
  const double scale = 1.0 / std::max(maxColour, 1e-30);
  for (int k = 1; k < b.n; ++k)
  {
    const ChannelTerms c = termsBound(b, cp, k, half, mid, scatter, keepSums, scale);
    if (c.bound <= budget)
      return c;
  }
  return { b.n, false, 0.0 }; // with all n terms: rounding only
}

// The tile runs on its terms only if they save a fifth of what exact costs
// (`exactCost`, in whole transforms per PSF channel: less than n where the
// passes split, exactTransformCost): the term weights cost about 4 K
// multiply-adds per pixel and channel against the nodes' one, and a basis
// tile looks up its own spectra. Measured before the split (apply, 10
// frames): at 7 of 8 terms BenchConvolution's grid332 ran 7% slower than
// exact; the progressive lens at 1024 (about 8 nodes per tile) ran 10%
// slower allowing 4/5 of the transforms, as fast as exact at 2/3, 6% faster
// at 1/2. Against the split passes (which made exact cheaper per node, but
// a basis term too) a third was too much: on the progressive lens's still
// frame at 1024 allowing 4/5 ran 3% faster at T = 1e-4 and 1e-3 than 2/3,
// 19/20 no faster again; at 512 the same (Benchmarks.md, "Colour axes").
bool termsSave(double terms, double exactCost)
{
  return 5 * terms <= 4 * exactCost;
}

TileTerms tileTerms(const DepthDependentConvolution::Impl::LocalBasis& b, const std::vector<double>& halfRange,
  const std::vector<double>& midAbs, bool scatter, bool keepSums, double maxColour, double budget,
  double exactCost)
{
  TileTerms t;
  const int Cp = static_cast<int>(b.l1Max.size());
  t.channelK.assign(Cp, b.n);
  t.keepSum.assign(Cp, 0);
  int total = 0;
  for (int cp = 0; cp < Cp; ++cp)
  {
    const ChannelTerms c = channelTerms(b, cp, halfRange[cp], midAbs[cp], scatter, keepSums, maxColour, budget);
    t.channelK[cp] = c.K;
    t.keepSum[cp] = c.keepSum;
    t.K = std::max(t.K, c.K);
    t.bound = std::max(t.bound, c.bound);
    total += c.K;
  }
  t.exact = !termsSave(total, Cp * exactCost);
  return t;
}

// Colour axes (adaptive gather, one PSF channel). The blur is linear and the
// same for every colour channel, so a tile may blur any orthonormal
// combination of its channels and turn the results back: blur(A c) = A
// blur(c). Along the principal axes of the tile's colours (the eigenvectors
// of their covariance, the largest variance first) a tile of one or two
// hues, as most of a rendered scene is, has most of its range on the first
// axis and little on the others, and a channel's bound grows with its
// range: the minor axes take fewer terms. An error e_j on axis j is
// sum_j A(j, c) e_j on colour channel c, so the axes' bounds weighted by
// |A(j, c)| must stay within the budget on every channel.
//
// The principal axes of a block's colours (three channels; the block at
// (x0, y0), w x h, clamped to the image), from every fourth row: the axes
// only steer, the bound comes from the colours' ranges along them over every
// sample. The rows of an orthonormal 3 x 3 matrix, the largest variance
// first. (Every third sample, each column clamped, had cost 2% of an
// adaptive frame; every fourth sample of those rows, in double one at a
// time, 0.8 ms of a frame at 1024 x 1024 on one thread: the whole rows, in
// vectors, read the same cache lines.)
Eigen::Matrix3d principalAxes(const PlanarImage& color, int x0, int y0, int w, int h)
{
  // Every fourth row of the block, whole (colorMoments3: its part inside
  // the image, each pixel once).
  const int c0 = std::max(0, x0), c1 = std::min(color.width, x0 + w);
  std::vector<const float*> rows;
  rows.reserve(3 * static_cast<size_t>((std::max(h, 0) + 3) / 4));
  for (int r = 0; r < h && c1 > c0; r += 4)
  {
    const size_t row = static_cast<size_t>(clampi(y0 + r, 0, color.height - 1)) * color.width + c0;
    for (int ch = 0; ch < 3; ++ch)
      rows.push_back(color.channel(ch) + row);
  }
  double m[9] = {};
  colorMoments3(rows.data(), rows.size() / 3, static_cast<size_t>(std::max(0, c1 - c0)), m);
  const double count = std::max<double>(1.0, static_cast<double>(rows.size() / 3) * std::max(0, c1 - c0));
  const double sum[3] = { m[0], m[1], m[2] };
  const double prod[3][3] = { { m[3], m[4], m[5] }, { m[4], m[6], m[7] }, { m[5], m[7], m[8] } };
  Eigen::Matrix3d cov;
  for (int a = 0; a < 3; ++a)
    for (int b = a; b < 3; ++b)
      cov(a, b) = cov(b, a) = prod[a][b] / count - sum[a] / count * (sum[b] / count);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(cov); // closed form for 3 x 3
  // Eigen orders the eigenvalues increasing: reversed, as rows.
  return es.eigenvectors().rowwise().reverse().transpose();
}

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

} // namespace

// The axes' plan: every combination of the axes' options whose weighted
// bounds fit, the cheapest. Each axis's options are kept only where they
// bound less than every cheaper one (a dearer option that bounds no less is
// never needed), so the lists are short; for each choice of the minor axes
// the first axis takes the cheapest of its options that fits what they
// leave on every channel. A fixed share of the budget for the minor axes
// (the cheapest of 5, 10, 20 and 35%, split evenly between them) had cost
// 21% more transforms on the optometry frame at 1024 x 1024, T = 1e-3
// (Benchmarks.md, "The axes' plan").
std::vector<size_t> cheapestAxesPlan(
  const std::array<std::vector<AxisOption>, 3>& options, const double (&absA)[3][3], double budget)
{
  std::array<std::vector<size_t>, 3> useful; // per axis, ascending cost and descending bound
  std::vector<size_t> order;
  for (int j = 0; j < 3; ++j)
  {
    // By cost, ties in their given order: an insertion sort (the lists are
    // a few options long; std::stable_sort took a buffer from the heap
    // every call).
    order.resize(options[j].size());
    for (size_t i = 0; i < order.size(); ++i)
    {
      size_t at = i;
      for (; at > 0 && options[j][i].cost < options[j][order[at - 1]].cost; --at)
        order[at] = order[at - 1];
      order[at] = i;
    }
    useful[j].reserve(order.size());
    for (size_t i : order)
      if (useful[j].empty() || options[j][i].bound < options[j][useful[j].back()].bound)
        useful[j].push_back(i);
    if (useful[j].empty())
      return {};
  }
  std::vector<size_t> best;
  double bestCost = INFINITY;
  const double cheapestFirst = options[0][useful[0].front()].cost;
  for (size_t i1 : useful[1])
    for (size_t i2 : useful[2])
    {
      const AxisOption &o1 = options[1][i1], &o2 = options[2][i2];
      if (o1.cost + o2.cost + cheapestFirst >= bestCost)
        break; // dearer still along useful[2]
      double left = INFINITY; // what every channel leaves the first axis
      bool fits = true;
      for (int c = 0; c < 3; ++c)
      {
        const double minor = absA[1][c] * o1.bound + absA[2][c] * o2.bound;
        if (absA[0][c] > 0)
          left = std::min(left, (budget - minor) / absA[0][c]);
        else
          fits &= minor <= budget;
      }
      for (size_t k = 0; fits && k < useful[0].size(); ++k)
      {
        const AxisOption& o0 = options[0][useful[0][k]];
        if (o0.bound <= left)
        {
          if (o0.cost + o1.cost + o2.cost < bestCost)
          {
            bestCost = o0.cost + o1.cost + o2.cost;
            best = { useful[0][k], i1, i2 };
          }
          break; // the cheapest of the first axis's that fits
        }
      }
    }
  return best;
}

namespace
{
// A tile's plan on its colour axes (cheapestAxesPlan): per axis its options
// (flat where `flatAxis` is given, K terms while they save a fifth of the
// nodes' cost, the nodes), their bounds from the axis's half-range and mid.
AxesTerms axesTerms(const DepthDependentConvolution::Impl::LocalBasis& b, const Eigen::Matrix3d& A,
  const std::vector<double>& half, const std::vector<double>& mid, bool keepSums, double maxColour, double budget,
  double exactCost, const FlatAxis* flatAxis)
{
  const int C = static_cast<int>(A.rows());
  if (C != 3)
    throw LensError("internal: colour axes need three colour channels");
  const double scale = 1.0 / std::max(maxColour, 1e-30);
  std::array<std::vector<AxisOption>, 3> options;
  double absA[3][3];
  for (int j = 0; j < 3; ++j)
  {
    options[j].reserve(static_cast<size_t>(b.n) + 2);
    for (int c = 0; c < 3; ++c)
      absA[j][c] = std::abs(A(j, c)) > 1e-12 ? std::abs(A(j, c)) : 0.0;
    if (flatAxis)
      options[j].push_back({ 0.0, (half[j] * flatAxis->l1 + mid[j] * flatAxis->spread) * scale, 0, false });
    for (int k = 1; k < b.n && termsSave(k, exactCost); ++k)
    {
      const ChannelTerms c = termsBound(b, 0, k, half[j], mid[j], false, keepSums, scale);
      options[j].push_back({ 1.0 + k, c.bound, k, c.keepSum });
    }
    options[j].push_back({ 1.0 + exactCost, 0.0, -1, false });
  }
  AxesTerms t;
  t.K.assign(C, -1);
  t.keepSum.assign(C, 0);
  const std::vector<size_t> plan = cheapestAxesPlan(options, absA, budget);
  if (plan.empty())
  {
    // Nothing fits (only a negative budget could do that: the nodes bound
    // 0): every axis on its nodes.
    t.cost = C * (1.0 + exactCost);
    return t;
  }
  for (int j = 0; j < C; ++j)
  {
    const AxisOption& o = options[j][plan[j]];
    t.K[j] = o.K;
    t.keepSum[j] = o.keepSum;
    t.cost += o.cost;
  }
  for (int c = 0; c < C; ++c)
  {
    double e = 0;
    for (int j = 0; j < C; ++j)
      e += absA[j][c] * options[j][plan[j]].bound;
    t.bound = std::max(t.bound, e);
  }
  return t;
}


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

// A multiply-add of a basis tile's term weights in the spatial
// correlation's vectorised multiply-adds. Set when the weights were summed a
// pixel at a time; since they run in vectors, 0.5 to 4 ran alike on the
// optometry frame at 512 (apply of a still frame, render's pan).
constexpr double kTermWeightWork = 4.0;
// A box basis made after the first frame: its depth ranges in quarters of
// the depth cell (the first frame's in 1 / kBoxSteps). Measured with every
// frame's boxes in such steps (the optometry scene, T = 1e-3: a still frame
// at 1024, render's pan at 512): quarters cost the still frame 5% and the
// pan nothing, sixteenths the pan 5%, 1 / 64 the pan 12%; whole cells cost
// the still frame 11%.
constexpr int kCoarseDepthSteps = 4;

// What a tile on its colour axes costs beyond its transforms, in whole
// transforms: the pass that turns the block's colours, and the term
// weights of the axes' several term sets. Measured: see Benchmarks.md,
// "Colour axes".
constexpr double kAxesCost = 1.0;
// Rows between those counted to estimate a tile's spatial work.
constexpr int kSpatialRowStep = 4;
// Zero-weight gaps up to this many pixels stay inside a spatial run.
constexpr int kSpatialGap = 8;
} // namespace

namespace
{
// A gather tile's box (ConvolutionMethods.h, LocalKey) before it is coded:
// the ranges of its pixels' t_h, t_v and, per depth cell, t_d.
struct TileRanges
{
  int h0 = 0, v0 = 0;
  float a0 = 1, a1 = 0, b0 = 1, b1 = 0;
  std::vector<float> c0, c1; // per depth cell; c1 < 0: no pixel in it
};

// False where the tile spans more than one angular cell.
bool tileRanges(const FrameWeights& fw, const Tile& t, int W, TileRanges& b)
{
  // Along one angle axis: false where the weights leave the first's cell.
  auto axis = [](const AxisWeight* w, int count, int& i0, float& lo, float& hi) {
    i0 = w[0].i0;
    for (int k = 0; k < count; ++k)
    {
      if (w[k].i0 != i0)
        return false;
      lo = std::min(lo, w[k].t);
      hi = std::max(hi, w[k].t);
    }
    return true;
  };
  if (!axis(fw.col.data() + t.x0, t.w, b.h0, b.a0, b.a1) || !axis(fw.row.data() + t.y0, t.h, b.v0, b.b0, b.b1))
    return false;
  const int nd = static_cast<int>(fw.planeUsed.size());
  b.c0.assign(nd, 1.0f);
  b.c1.assign(nd, -1.0f);
  if (t.w > 0 && t.h > 0)
  {
    // Most tiles lie in one depth cell: its range over the whole tile in one
    // call (blockDepthRange), else row by row.
    const AxisWeight* first = fw.depth.data() + static_cast<size_t>(t.y0) * W + t.x0;
    float l = INFINITY, u = -INFINITY;
    constexpr size_t words = sizeof(AxisWeight) / sizeof(int32_t);
    if (blockDepthRange(&first->i0, &first->t, words, words * static_cast<size_t>(W), static_cast<size_t>(t.h),
          static_cast<size_t>(t.w), &l, &u))
    {
      b.c0[first->i0] = l;
      b.c1[first->i0] = u;
      return true;
    }
  }
  std::vector<int32_t> cells(t.w);
  std::vector<float> ts(t.w);
  for (int r = 0; r < t.h; ++r)
  {
    // Along a row the depth cell changes only at objects' edges: most rows
    // lie in one, and take its range in vectors (splitWeights; one pixel at
    // a time this was a thirtieth of adaptive's work outside FFTW).
    const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(t.y0 + r) * W + t.x0;
    float l = INFINITY, u = -INFINITY;
    if (splitWeights(&depthRow->i0, &depthRow->t, sizeof(AxisWeight) / sizeof(int32_t), static_cast<size_t>(t.w),
          cells.data(), ts.data(), &l, &u))
    {
      const int d = cells[0];
      b.c0[d] = std::min(b.c0[d], l);
      b.c1[d] = std::max(b.c1[d], u);
      continue;
    }
    for (int c = 0; c < t.w;)
    {
      const int d = cells[c];
      l = ts[c];
      u = l;
      for (++c; c < t.w && cells[c] == d; ++c)
      {
        l = std::min(l, ts[c]);
        u = std::max(u, ts[c]);
      }
      b.c0[d] = std::min(b.c0[d], l);
      b.c1[d] = std::max(b.c1[d], u);
    }
  }
  return true;
}

// The box's code, its ranges widened outward to whole steps (a larger box
// only loosens the bound): 1 / kBoxSteps along the angles, 1 / depthSteps
// (a divisor of kBoxSteps) along depth.
std::vector<int> boxCode(const TileRanges& b, int depthSteps)
{
  const int Q = DepthDependentConvolution::Impl::kBoxSteps, f = Q / depthSteps;
  auto lo = [&](float v, int step) { return std::max(0, static_cast<int>(std::floor(v * Q)) / step * step); };
  auto hi = [&](float v, int step) {
    return std::min(Q, (static_cast<int>(std::ceil(v * Q)) + step - 1) / step * step);
  };
  std::vector<int> box{ b.h0, b.v0, lo(b.a0, 1), hi(b.a1, 1), lo(b.b0, 1), hi(b.b1, 1) };
  for (size_t d = 0; d < b.c0.size(); ++d)
    if (b.c1[d] >= 0.0f)
    {
      box.push_back(static_cast<int>(d));
      box.push_back(lo(b.c0[d], f));
      box.push_back(hi(b.c1[d], f));
    }
  return box;
}
} // namespace

namespace
{
// A kernel's spectrum fetched into the cache ahead of its product, the
// prefetches spread over the rows of the work before it. The spectra of a
// still frame at 1024 x 1024 (40 MB of them) stream from memory, and a
// term's product had waited on its spectrum: 1.6 us instead of 0.45 us a
// term. Issued all at once before the forward transforms, the prefetches
// slowed the transforms more than they saved.
struct SpreadPrefetch
{
  const char* p = nullptr;
  size_t bytes = 0, step = 0;
  template <typename V>
  void start(const V& data, int rows)
  {
    p = reinterpret_cast<const char*>(data.data());
    bytes = data.size() * sizeof(data[0]);
    step = (bytes / 64 + static_cast<size_t>(rows) - 1) / static_cast<size_t>(rows) * 64;
  }
  void row(int r) const
  {
    const size_t end = std::min(bytes, (static_cast<size_t>(r) + 1) * step);
    for (size_t b = static_cast<size_t>(r) * step; p && b < end; b += 64)
      __builtin_prefetch(p + b, 0, 3);
  }
};

// A gather tile's sums into the output, negatives (rounding below a dark
// pixel) clamped to 0: row by row through pointers, so that the loop is
// vectorised (through out.at() it ran a compare and a branch per sample, 4%
// of an adaptive frame). max(0, NaN) stays 0, as std::max(0.0f, x) gave.
void storeTile(PlanarImage& out, const Tile& t, const float* acc, int C)
{
  for (int ch = 0; ch < C; ++ch)
    for (int r = 0; r < t.h; ++r)
    {
      const float* __restrict src = acc + (static_cast<size_t>(ch) * t.h + r) * t.w;
      float* __restrict dst = &out.at(ch, t.y0 + r, t.x0);
      for (int c = 0; c < t.w; ++c)
        dst[c] = src[c] > 0.0f ? src[c] : 0.0f;
    }
}

} // namespace

void convolveTiled(DepthDependentConvolution::Impl& I, ConvolutionFrame& f)
{
  const PixelPSFGrid& g = I.g;
  const PlanarImage& color = f.color;
  const FrameWeights& fw = f.fw;
  const int W = f.W, H = f.H, C = f.C;
  auto& runParallel = f.runParallel;
  PlanarImage& out = f.out;
  std::vector<char>& nodeUsed = f.nodeUsed;
  std::mutex& usedMutex = f.usedMutex;
  std::array<int, 2>& windowMin = f.windowMin;
  std::array<int, 2>& windowMax = f.windowMax;
  const int Sw = I.Sw, Sh = I.Sh, Rx = I.Rx, Ry = I.Ry;
  const bool fwdScatter = f.scatter(), layered = f.layered();
  const int nBands = static_cast<int>(f.bandOrder.size());
  const std::vector<int>& bandOrder = f.bandOrder;
  // --- tiled FFT: exact (fft) or low-rank ----------------------------------
  const int N = I.N;
  const bool whole = f.whole;
  const int ox = f.ox, oy = f.oy;
  size_t& tilesUsed = f.tilesUsed;
  int& transformMin = f.transformMin;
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
      auto add = [&](int node) {
        if (!present[node])
        {
          present[node] = 1;
          nodes.push_back(node);
        }
      };
      if (fw.planeUsed.size() <= 64)
      {
        // A pixel's nodes are H(c) x V(r) x D(c, r): the columns' angle
        // pairs, the row's, the pixel's depth planes. Per row, the depth
        // planes of the columns that share an angle pair are ORed as bits,
        // then each pair's nodes listed once: the set expand() gives pixel
        // by pixel, at a fraction of the cost.
        std::vector<int> colCode(pw);
        std::vector<int> codes; // i0 * 4 + (bit 0: node i0 weighs, bit 1: i0 + 1 does)
        for (int c = 0; c < pw; ++c)
        {
          const AxisWeight& h = fw.col[clampi(px0 + c, 0, W - 1)];
          const int code = h.i0 * 4 + static_cast<int>(weighingPair(h));
          auto it = std::find(codes.begin(), codes.end(), code);
          colCode[c] = static_cast<int>(it - codes.begin());
          if (it == codes.end())
            codes.push_back(code);
        }
        // The planes of each code, ORed over the rows that share their row
        // node pair (planesV, planesVb: in a tile inside one angular cell,
        // every row), whose nodes are listed once when the pair changes
        // and at the end (row by row, a tenth of the node list's time at
        // 1024 x 1024).
        std::vector<uint64_t> planes(codes.size(), 0);
        int planesV = -1, planesVb = 0;
        auto listNodes = [&] {
          for (size_t k = 0; k < codes.size(); ++k)
          {
            for (int d = 0; d < 64 && planes[k] >> d; ++d)
              if (planes[k] >> d & 1)
                for (int b = 0; b < 2; ++b)
                  for (int a = 0; a < 2; ++a)
                    if ((planesVb >> b & 1) && (codes[k] >> a & 1))
                      add((d * fw.nv + planesV + b) * fw.nh + codes[k] / 4 + a);
            planes[k] = 0;
          }
        };
        // Columns in runs of one code (an angle pair changes at a cell's
        // edge only), so that a row's bits are ORed in a register.
        std::vector<std::array<int, 3>> codeRuns; // first, end, code index
        for (int c = 0; c < pw; ++c)
          if (codeRuns.empty() || codeRuns.back()[2] != colCode[c])
            codeRuns.push_back({ c, c + 1, colCode[c] });
          else
            codeRuns.back()[1] = c + 1;
        const bool inside = px0 >= 0 && px0 + pw <= W; // no clamping along the row
        // Gather: the block's colours (the tile and the common support's
        // apron, every channel) fetched into the cache over these rows, for
        // the passes that read them after the node list (the colour axes,
        // the forward transforms' input).
        const int by0 = std::max(0, t.y0 - Ry), by1 = std::min(H, t.y0 + t.h + Ry);
        const int bx0 = std::max(0, t.x0 - Rx), bx1 = std::min(W, t.x0 + t.w + Rx);
        const int blockRows = fwdScatter ? 0 : std::max(0, by1 - by0);
        for (int r = 0; r < ph; ++r)
        {
          for (int br = r * blockRows / ph; br < (r + 1) * blockRows / ph; ++br)
            for (int ch = 0; ch < color.channels; ++ch)
            {
              const char* q = reinterpret_cast<const char*>(color.channel(ch) + static_cast<size_t>(by0 + br) * W);
              for (int b = bx0 * 4 / 64 * 64; b < bx1 * 4; b += 64)
                __builtin_prefetch(q + b, 0, 3);
            }
          const int cr = clampi(py0 + r, 0, H - 1);
          const AxisWeight& v = fw.row[cr];
          const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(cr) * W;
          const int vb = static_cast<int>(weighingPair(v));
          if (v.i0 != planesV || vb != planesVb)
          {
            listNodes();
            planesV = v.i0;
            planesVb = vb;
          }
          for (const auto& run : codeRuns)
          {
            uint64_t bitsOr = 0;
            if (inside)
            {
              // weighingPair's bits, in vectors (weighingPlaneBits).
              const AxisWeight* w = depthRow + px0 + run[0];
              bitsOr = weighingPlaneBits(&w->i0, &w->t, sizeof(AxisWeight) / sizeof(int32_t),
                static_cast<size_t>(run[1] - run[0]));
            }
            else
              for (int c = run[0]; c < run[1]; ++c)
              {
                const AxisWeight& d = depthRow[clampi(px0 + c, 0, W - 1)];
                bitsOr |= static_cast<uint64_t>(weighingPair(d)) << d.i0;
              }
            planes[run[2]] |= bitsOr;
          }
        }
        listNodes();
      }
      else
      {
        NodeWeights nw;
        for (int r = 0; r < ph; ++r)
          for (int c = 0; c < pw; ++c)
          {
            fw.expand(px0 + c, py0 + r, nw);
            for (int k = 0; k < nw.count; ++k)
              add(nw.node[k]);
          }
      }
    }
    if (!f.prune)
    {
      // Unpruned: every node of the grid, whether its weight is zero here or not.
      nodes.resize(g.nodeCount());
      for (size_t k = 0; k < nodes.size(); ++k)
        nodes[k] = static_cast<int>(k);
    }
    std::sort(nodes.begin(), nodes.end()); // a fixed order: same bits whatever the schedule
    const std::vector<NodeGroup> groups = nodeGroups(nodes, fw.nh, fw.nv);
    for (int n : nodes)
      localUsed[n] = 1;
    // The tile's support. A scatter source farther than rx from the tile
    // belongs to a node of support below that distance, so its light stops
    // short of the tile.
    const bool tileSupport = ownSupports && f.prune;
    int rx = tileSupport ? 0 : Rx, ry = tileSupport ? 0 : Ry;
    for (size_t k = 0; tileSupport && k < nodes.size(); ++k)
    {
      rx = std::max(rx, g.nodeRadiusX[nodes[k]]);
      ry = std::max(ry, g.nodeRadiusY[nodes[k]]);
    }
    // Adaptive: the tile's own basis, when it needs fewer terms than nodes.
    std::shared_ptr<const DepthDependentConvolution::Impl::LocalBasis> local;
    TileTerms terms;
    // Adaptive gather: the tile on its colour axes (axesTerms), its block's
    // colours along them in axisReal, per axis the forward transform's input
    // (the block, zero-padded to the transform: turned straight into it, a
    // copy less per axis).
    bool onAxes = false;
    std::array<std::unique_ptr<FFTWBuffer<float>>, 3> axisReal;
    AxesTerms axes;
    double axisMid[3] = { 0, 0, 0 }; // per axis, the middle of its colours over the block (flat axes)
    Eigen::Matrix3f axesMatrix;
    bool spatial = false;                // adaptive gather: the tile convolved in space
    // Adaptive gather: the tile's colours are flat enough that every pixel
    // gets the window's mid colour (per colour channel) times the middle of
    // its nodes' PSF sums over the tile's window (flatSum, per PSF
    // channel): no convolution at all.
    bool flat = false;
    double flatBound = 0;
    // The nodes' largest |PSF|_1 and half the range of their sums over the
    // window (PSF channel 0), for flat colour axes (FlatAxis); flatAxes:
    // measured (flat tiles on), so an axis may be flat.
    FlatAxis flatAxis;
    bool flatAxes = false;
    std::vector<double> flatMid(C, 0.0), flatSum(I.Cp, 0.0);
    // Spatial: the column runs [c0, c1) each (group, row) weighs on, those of
    // (group gi, row r) at runs[runStart[gi * t.h + r] ...  runStart[gi * t.h + r + 1]).
    std::vector<std::array<int, 2>> runs;
    std::vector<size_t> runStart;
    std::vector<std::array<int, 2>> groupWindow; // spatial: each group's half-widths (x, y)
    if (I.adaptive)
    {
      // The colours the tile's pixels gather from (the tile and its apron):
      // their range per PSF channel decides how many terms the bound allows.
      std::vector<double> halfRange(I.Cp, 0.0), midAbs(I.Cp, 0.0);
      if (!fwdScatter)
        for (int ch = 0; ch < C; ++ch)
        {
          const int cp = std::min(ch, I.Cp - 1);
          // Reads beyond the region clamp to its border, so the range over
          // the block is the range over the block's part inside the region;
          // the frame's cells that cover it give a range that holds it (a
          // wider range only loosens the bound). Scanning the pixels here
          // cost a fifth of a paper-lens tile.
          const int cs = ConvolutionFrame::kRangeCell, ci = std::min(ch, color.channels - 1);
          const int r0 = std::max(0, t.y0 - ry) / cs, r1 = (std::min(H, t.y0 + t.h + ry) - 1) / cs;
          const int c0 = std::max(0, t.x0 - rx) / cs, c1 = (std::min(W, t.x0 + t.w + rx) - 1) / cs;
          float lo = INFINITY, hi = -INFINITY;
          for (int r = r0; r <= r1; ++r)
            for (int c = c0; c <= c1; ++c)
            {
              const size_t at = (static_cast<size_t>(ci) * f.cellsY + r) * f.cellsX + c;
              lo = std::min(lo, f.cellLo[at]);
              hi = std::max(hi, f.cellHi[at]);
            }
          halfRange[cp] = std::max(halfRange[cp], 0.5 * (static_cast<double>(hi) - lo));
          midAbs[cp] = std::max(midAbs[cp], 0.5 * std::abs(static_cast<double>(hi) + lo));
          flatMid[ch] = 0.5 * (static_cast<double>(hi) + lo);
        }
      if (!fwdScatter && f.prune && I.flatTiles)
      {
        // A pixel's exact value is sum_y colour(y) P(x - y), P the convex
        // mix of its nodes' PSFs over the tile's window; with the colours
        // mid + e there, |e| <= halfRange, it is mid sum P + sum_y e(y) P(x -
        // y), and sum P lies between the smallest and the largest of the
        // nodes' sums. So mid times the middle of those sums is within
        // halfRange max_j |PSF_j|_1 + |mid| (largest - smallest sum) / 2 of
        // it: one value for the whole tile.
        double worst = 0;
        for (int cp = 0; cp < I.Cp; ++cp)
        {
          double l1 = 0, sumLo = INFINITY, sumHi = -INFINITY;
          for (size_t k = 0; k < nodes.size(); ++k)
          {
            const auto [sum, abs] = I.windowSums(static_cast<size_t>(nodes[k]), cp, rx, ry);
            sumLo = std::min(sumLo, sum);
            sumHi = std::max(sumHi, sum);
            l1 = std::max(l1, abs);
          }
          flatSum[cp] = 0.5 * (sumLo + sumHi);
          if (cp == 0 && !nodes.empty())
          {
            flatAxis = { l1, 0.5 * (sumHi - sumLo) };
            flatAxes = true;
          }
          worst = std::max(worst,
            (halfRange[cp] * l1 + midAbs[cp] * 0.5 * (sumHi - sumLo)) / std::max(f.maxColour, 1e-30));
        }
        flat = !nodes.empty() && worst <= I.residualBudget;
        flatBound = worst;
      }
      const int NRt = I.transformSide(t.h + 2 * ry), NWt = I.transformSide(t.w + 2 * rx);
      // One whole transform of the tile's size, in the units of spatialWork
      // (multiply-adds): measured, see BlurOptions::spatialTransformPointCost.
      const double transformWork = I.spatialTransformPointCost * NRt * NWt * std::log2(static_cast<double>(NRt) * NWt);
      const double exactCost = exactTransformCost(groups); // per channel, the split inverses
      const double exactTransforms = C * (1.0 + exactCost); // and a forward
      const double exactWork = exactTransforms * transformWork;
      // Gather: the tile convolved in space (exact over its window) where
      // that costs less than its transforms. Its work is the pixels each
      // (h, d) group weighs on, row by row, times the window's taps.
      double spatialWork = 0;
      if (!flat && !fwdScatter && f.prune && I.spatialTiles)
      {
        // Each group's own window: the largest own support of its nodes
        // (within the tile's), so a sharp group convolves fewer taps.
        groupWindow.assign(groups.size(), { rx, ry });
        for (size_t gi = 0; tileSupport && gi < groups.size(); ++gi)
        {
          groupWindow[gi] = { 0, 0 };
          for (const auto& m : groups[gi].members)
            groupWindow[gi] = { std::max(groupWindow[gi][0], g.nodeRadiusX[nodes[m.first]]),
              std::max(groupWindow[gi][1], g.nodeRadiusY[nodes[m.first]]) };
        }
        // A pixel weighs on a group of every column node that weighs at its
        // column (its own depth plane and row node are among the group's), so
        // the narrowest group window's taps times those pixels bound the
        // spatial work from below: where the bound already costs what the
        // transforms do, the estimate (bits, counts, runs) is not made. At
        // 1024 with the progressive lens no tile goes to space.
        size_t minTaps = std::numeric_limits<size_t>::max();
        std::vector<int> columnNodes;
        columnNodes.reserve(groups.size());
        for (size_t gi = 0; gi < groups.size(); ++gi)
        {
          minTaps = std::min(minTaps, static_cast<size_t>(2 * groupWindow[gi][0] + 1) * (2 * groupWindow[gi][1] + 1));
          if (std::find(columnNodes.begin(), columnNodes.end(), groups[gi].h) == columnNodes.end())
            columnNodes.push_back(groups[gi].h);
        }
        size_t weighing = 0;
        for (int c = 0; c < t.w; ++c)
          for (int h : columnNodes)
            weighing += nodeFactor(fw.col[t.x0 + c], h) != 0.0f;
        const double leastWork = static_cast<double>(C) * minTaps * weighing * t.h;
        if (!groups.empty() && leastWork >= exactWork)
          spatialWork = leastWork;
        else
        {
          runs.clear();
          runStart.assign(groups.size() * t.h + 1, 0);
          // Per row and depth plane of the tile's groups, the columns where
          // the plane weighs, as bits (word w, bit b: column 64 w + b), made
          // once for all the groups: a group weighs in row r at the columns
          // of (its column node's columns) & (its plane's columns in r), so
          // counts are popcounts and runs come from the set bits, words at a
          // time (a scan with a branch per pixel and group cost a tenth of
          // the frame at 512).
          const int words = (t.w + 63) / 64;
          std::vector<int> slotOf(fw.planeUsed.size(), -1);
          int slots = 0;
          for (const NodeGroup& gr : groups)
            if (slotOf[gr.d] < 0)
              slotOf[gr.d] = slots++;
          std::vector<uint64_t> planeCols(static_cast<size_t>(t.h) * slots * words, 0);
          auto planeRow = [&](int r, int d) {
            return planeCols.data() + (static_cast<size_t>(r) * slots + slotOf[d]) * words;
          };
          // Every kSpatialRowStep-th row from `first` (the estimate's), or with
          // step 1 the others.
          auto fillRows = [&](int first, int step) {
            for (int r = first; r < t.h; r += step)
            {
              if (step == 1 && r % kSpatialRowStep == 0)
                continue; // filled for the estimate
              const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(t.y0 + r) * W + t.x0;
              uint64_t* rowCols = planeCols.data() + static_cast<size_t>(r) * slots * words;
              for (int c = 0; c < t.w; ++c)
              {
                const AxisWeight& a = depthRow[c];
                const uint64_t bit = uint64_t(1) << (c & 63);
                // Every plane that weighs in the tile is some group's.
                const unsigned pair = weighingPair(a);
                const int s0 = pair & 1 ? slotOf[a.i0] : -1;
                const int s1 = pair & 2 ? slotOf[a.i0 + 1] : -1;
                if (s0 >= 0)
                  rowCols[static_cast<size_t>(s0) * words + (c >> 6)] |= bit;
                if (s1 >= 0)
                  rowCols[static_cast<size_t>(s1) * words + (c >> 6)] |= bit;
              }
            }
          };
          fillRows(0, kSpatialRowStep); // the estimate's rows; the others only for the runs
          // Per group, the columns its column node weighs at.
          std::vector<uint64_t> colBits(groups.size() * words, 0);
          for (size_t gi = 0; gi < groups.size(); ++gi)
            for (int c = 0; c < t.w; ++c)
              if (nodeFactor(fw.col[t.x0 + c], groups[gi].h) != 0.0f)
                colBits[gi * words + (c >> 6)] |= uint64_t(1) << (c & 63);
          auto rowWeighs = [&](const NodeGroup& gr, int r) {
            bool any = false;
            for (const auto& m : gr.members)
              any |= nodeFactor(fw.row[t.y0 + r], m.second) != 0.0f;
            return any;
          };
          // Every weighing pixel is in a run, so the taps times their count
          // are at most the spatial work. Counted on every kSpatialRowStep-th
          // row and scaled: where that already costs a quarter more than the
          // exact transforms, the runs are not made. An estimate only
          // decides how much to look; whichever way a tile goes, it stays
          // within its bound.
          double countedWork = 0;
          int sampledRows = 0;
          for (int r = 0; r < t.h; r += kSpatialRowStep)
            ++sampledRows;
          for (size_t gi = 0; gi < groups.size(); ++gi)
          {
            const NodeGroup& gr = groups[gi];
            const uint64_t* cols = colBits.data() + gi * words;
            size_t count = 0;
            for (int r = 0; r < t.h; r += kSpatialRowStep)
            {
              if (!rowWeighs(gr, r))
                continue;
              const uint64_t* plane = planeRow(r, gr.d);
              for (int w = 0; w < words; ++w)
                count += static_cast<size_t>(__builtin_popcountll(cols[w] & plane[w]));
            }
            countedWork += static_cast<double>(2 * groupWindow[gi][0] + 1) * (2 * groupWindow[gi][1] + 1) * count;
          }
          countedWork *= static_cast<double>(t.h) / std::max(sampledRows, 1);
          const bool runsNeeded = C * countedWork < 1.25 * exactWork;
          if (!runsNeeded)
            spatialWork = countedWork;
          else
            fillRows(1, 1);
          std::vector<uint64_t> weighs(words);
          for (size_t gi = 0; runsNeeded && gi < groups.size(); ++gi)
          {
            const NodeGroup& gr = groups[gi];
            const uint64_t* cols = colBits.data() + gi * words;
            const double taps = static_cast<double>(2 * groupWindow[gi][0] + 1) * (2 * groupWindow[gi][1] + 1);
            for (int r = 0; r < t.h; ++r)
            {
              runStart[gi * t.h + r] = runs.size();
              if (!rowWeighs(gr, r))
                continue;
              const uint64_t* plane = planeRow(r, gr.d);
              for (int w = 0; w < words; ++w)
                weighs[w] = cols[w] & plane[w];
              // The first column at or after c that weighs (set) or does not
              // (clear), or t.w: a stretch of weighing columns is passed in
              // one step.
              auto find = [&](int c, bool set) {
                for (int w = c >> 6; w < words; ++w)
                {
                  uint64_t m = set ? weighs[w] : ~weighs[w];
                  if (w == c >> 6)
                    m &= ~uint64_t(0) << (c & 63);
                  if (m != 0)
                    return std::min(64 * w + __builtin_ctzll(m), t.w);
                }
                return t.w;
              };
              // A pixel weighs on two depth planes, so in a row that crosses
              // objects a group weighs on some stretches only. Gaps shorter
              // than kSpatialGap are run through (zero weights): a run's own
              // cost is about that many pixels.
              for (int c = find(0, true); c < t.w;)
              {
                int last = find(c, false) - 1, n = find(last + 1, true);
                while (n < t.w && n - last <= kSpatialGap)
                {
                  last = find(n, false) - 1;
                  n = find(last + 1, true);
                }
                runs.push_back({ c, last + 1 });
                spatialWork += taps * (last + 1 - c);
                c = n;
              }
            }
          }
          runStart.back() = runs.size();
          spatialWork *= C;
        }
      }
      // A basis costs at least a forward and one term per channel.
      spatial = !flat && !fwdScatter && f.prune && I.spatialTiles && spatialWork < exactWork;
      if (!flat && !(spatial && spatialWork < 2.0 * C * transformWork))
      {
        bool made = false;
        TileRanges ranges;
        if (I.boxBases && !fwdScatter && f.prune && tileRanges(fw, t, W, ranges))
        {
          // The box in fine depth steps is the tightest; after the first
          // frame a moving scene's depths leave it, and the box in coarse
          // steps, kept from an earlier frame, serves (measured on a pan,
          // Benchmarks.md: fine steps alone made a basis per tile and frame).
          using Key = DepthDependentConvolution::Impl::LocalKey;
          const std::vector<int> fine = boxCode(ranges, DepthDependentConvolution::Impl::kBoxSteps);
          std::vector<int> code = fine;
          if (I.frame > 1 && !I.hasBasis(Key{ {}, rx, ry, fine }))
            code = boxCode(ranges, kCoarseDepthSteps);
          local = I.boxBasis(code, fw.nh, fw.nv, rx, ry, &made);
        }
        else
          local = I.localBasis(nodes, rx, ry, &made);
        terms = tileTerms(*local, halfRange, midAbs, fwdScatter, I.keptSums, f.maxColour, I.residualBudget,
          exactCost);
        // The basis's transforms: per colour channel a forward and its terms.
        double basisTransforms = 0;
        for (int ch = 0; ch < C; ++ch)
          basisTransforms += 1.0 + terms.channelK[std::min(ch, I.Cp - 1)];
        if (!terms.exact && made && I.frame > 1)
        {
          // After the first frame, a basis made now is a node set the
          // frames before did not have (a moving camera changes a tile's
          // depth planes): it pays for its terms' spectra in this frame too
          // (a forward transform per term and PSF channel), and a pan would
          // pay them every frame. Charged, it must still save a third.
          double spectra = 0;
          for (int cp = 0; cp < I.Cp; ++cp)
            spectra += terms.channelK[cp];
          if (3 * (basisTransforms + spectra) > 2 * exactTransforms)
            terms.exact = true;
        }
        // On its colour axes a tile costs at least a forward and a term (on
        // the first axis; per axis where none may be flat), and kAxesCost: a
        // tile that costs less cannot gain.
        const double rgbCost = terms.exact ? exactTransforms : basisTransforms;
        if (I.colorAxes && !fwdScatter && f.prune && I.Cp == 1 && C == 3 && color.channels == 3 &&
          rgbCost > (flatAxes ? 2.0 : 2.0 * C) + kAxesCost)
        {
          // The tile on its colour axes (principalAxes): the block's colours
          // along them, and the terms each axis takes.
          const int bw0 = t.w + 2 * rx, bh0 = t.h + 2 * ry;
          const Eigen::Matrix3d A = principalAxes(color, t.x0 - rx, t.y0 - ry, bw0, bh0);
          for (auto& plane : axisReal)
            plane = std::make_unique<FFTWBuffer<float>>(static_cast<size_t>(NRt) * NWt);
          float m[9], lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
          for (int j = 0; j < 3; ++j)
            for (int ch = 0; ch < 3; ++ch)
              m[3 * j + ch] = static_cast<float>(A(j, ch));
          // The block's rows (clamped to the image), turned in one call.
          const bool inside = t.x0 - rx >= 0 && t.x0 - rx + bw0 <= W;
          std::vector<float> clampedRows(inside ? 0 : static_cast<size_t>(3) * bh0 * bw0);
          std::vector<const float*> src(static_cast<size_t>(3) * bh0);
          for (int r = 0; r < bh0; ++r)
          {
            const int sr = clampi(t.y0 - ry + r, 0, H - 1);
            for (int ch = 0; ch < 3; ++ch)
            {
              const size_t k = static_cast<size_t>(3) * r + ch;
              if (inside)
                src[k] = color.channel(ch) + static_cast<size_t>(sr) * W + (t.x0 - rx);
              else
              {
                float* row = clampedRows.data() + k * bw0;
                Channel{ color.channel(ch), W, H }.copyRow(sr, t.x0 - rx, bw0, row);
                src[k] = row;
              }
            }
          }
          float* dst[3] = { axisReal[0]->p, axisReal[1]->p, axisReal[2]->p };
          turnColors3(src.data(), static_cast<size_t>(bh0), m, dst, static_cast<size_t>(NWt), static_cast<size_t>(bw0),
            static_cast<size_t>(NWt), lo, hi);
          for (int j = 0; j < 3; ++j)
            std::fill(axisReal[j]->p + static_cast<size_t>(bh0) * NWt, axisReal[j]->p + static_cast<size_t>(NRt) * NWt,
              0.0f);
          std::vector<double> half(3), mid(3);
          for (int j = 0; j < 3; ++j)
          {
            half[j] = 0.5 * (static_cast<double>(hi[j]) - lo[j]);
            mid[j] = 0.5 * std::abs(static_cast<double>(hi[j]) + lo[j]);
          }
          AxesTerms at = axesTerms(*local, A, half, mid, I.keptSums, f.maxColour, I.residualBudget, exactCost,
            flatAxes ? &flatAxis : nullptr);
          bool anyTerms = false;
          int mostAxisTerms = 0;
          for (int k : at.K)
          {
            anyTerms |= k >= 0;
            mostAxisTerms = std::max(mostAxisTerms, k);
          }
          // Charged as the channels' own bases are (above), and for the
          // extra term weights and the pass over the block: measured,
          // kAxesCost.
          double cost = at.cost + kAxesCost;
          if (made && I.frame > 1)
            cost += mostAxisTerms;
          if (anyTerms && cost < rgbCost)
          {
            onAxes = true;
            axes = std::move(at);
            for (int j = 0; j < 3; ++j)
              axisMid[j] = 0.5 * (static_cast<double>(hi[j]) + lo[j]);
            axesMatrix = A.cast<float>();
            terms.exact = false;
            basisTransforms = axes.cost + kAxesCost;
          }
        }
        if (terms.exact)
          local.reset();
        else if (spatial)
        {
          // Its term weights: per pixel 4 multiply-adds per map (K Cp maps; on
          // colour axes at most the axes' terms together), in short loops
          // (the profile at 512: a fifth of the frame for a tenth of its tiles).
          int weightMaps = terms.K * I.Cp;
          if (onAxes)
          {
            weightMaps = 0;
            for (int k : axes.K)
              weightMaps += std::max(k, 0);
          }
          const double termWeights = kTermWeightWork * 4.0 * weightMaps * t.w * t.h;
          if (basisTransforms * transformWork + termWeights <= spatialWork)
            spatial = false;
          else
          {
            local.reset();
            onAxes = false;
          }
        }
      }
    }
    const bool basisTile = lowRank || local;
    // Each colour channel's terms (gather; on the colour axes, each axis's):
    // -1 runs the nodes (exact); scatter runs every PSF channel on its own.
    std::vector<int> channelTermsK(C, -1);
    std::vector<char> channelKeep(C, 0);
    for (int ch = 0; local && ch < C; ++ch)
    {
      const int cp = std::min(ch, I.Cp - 1);
      channelTermsK[ch] = !onAxes ? terms.channelK[cp] : axes.K[ch];
      channelKeep[ch] = !onAxes ? terms.keepSum[cp] : axes.keepSum[ch];
    }
    // The term sets whose weights the tile's pixels need: a PSF channel, its
    // terms and whether they keep sums. Without colour axes, set cp serves
    // PSF channel cp (every term up to the most any channel takes: lowrank
    // and scatter read them by PSF channel); on them, the axes that take the
    // same terms share a set.
    struct TermSet
    {
      int cp, K;
      bool keep;
      size_t column; // its first column among the maps
    };
    std::vector<TermSet> termSets;
    termSets.reserve(static_cast<size_t>(C + I.Cp));
    std::vector<int> channelSet(C, -1);
    size_t KC = 0; // the maps' columns, all sets together
    if (basisTile && !onAxes)
      for (int cp = 0; cp < I.Cp; ++cp)
      {
        const bool keep = local && static_cast<size_t>(cp) < terms.keepSum.size() && terms.keepSum[cp];
        termSets.push_back({ cp, local ? terms.K : K, keep, KC });
        KC += static_cast<size_t>(termSets.back().K);
      }
    for (int ch = 0; ch < C; ++ch)
    {
      if (onAxes && channelTermsK[ch] > 0) // a flat axis (0) needs no weights
      {
        const auto it = std::find_if(termSets.begin(), termSets.end(),
          [&](const TermSet& ts) { return ts.K == channelTermsK[ch] && ts.keep == (channelKeep[ch] != 0); });
        channelSet[ch] = static_cast<int>(it - termSets.begin());
        if (it == termSets.end())
        {
          termSets.push_back({ 0, channelTermsK[ch], channelKeep[ch] != 0, KC });
          KC += static_cast<size_t>(channelTermsK[ch]);
        }
      }
      else if (basisTile && !onAxes)
        channelSet[ch] = std::min(ch, I.Cp - 1);
    }
    const int bw = t.w + 2 * rx, bh = t.h + 2 * ry; // block with its apron
    // A circular convolution of the block with a kernel of half-width rx
    // is exact on the tile when the transform is at least bw wide.
    // Unpruned models everything: the common support on the engine's
    // transform in every tile.
    // (The colour axes were turned into transforms of this shape: NRt, NWt.)
    const int NR = f.prune ? I.transformSide(bh) : N, NW = f.prune ? I.transformSide(bw) : N;
    tileShape[ti] = { 2 * rx + 1, 2 * ry + 1, NR, NW };
    const size_t NN = static_cast<size_t>(NR) * NW, NC = static_cast<size_t>(NR) * (NW / 2 + 1);
    const FFTPlans plans = plansFor(NR, NW);
    FFTWBuffer<float> real(NN);
    FFTWBuffer<fftwf_complex> spec(NC);
    std::vector<std::unique_ptr<FFTWBuffer<fftwf_complex>>> F; // gather: the block's spectrum per colour channel
    F.reserve(static_cast<size_t>(C));
    // Expanded weights of the block's pixels (clamped sources for scatter,
    // the tile itself for gather).
    const int ex0 = fwdScatter ? t.x0 - rx : t.x0, ey0 = fwdScatter ? t.y0 - ry : t.y0;
    const int ew = fwdScatter ? bw : t.w, eh = fwdScatter ? bh : t.h;
    const size_t npix = static_cast<size_t>(ew) * eh;
    // The kernels: the basis's terms or the nodes.
    bool exactChannels = !basisTile; // some channel runs the nodes
    int mostTerms = local ? terms.K : K;
    if (onAxes)
    {
      mostTerms = 0;
      for (int k : channelTermsK)
      {
        exactChannels |= k < 0;
        mostTerms = std::max(mostTerms, k);
      }
    }
    const size_t nk = basisTile ? static_cast<size_t>(mostTerms) : nodes.size();
    // Term ki's spectrum (lowrank's or the tile basis's), or (term false) node ki's.
    auto lookUpSpectrum = [&](size_t ki, int cp, bool term) {
      if (!term || !local)
        return I.spectrum(term ? ki : static_cast<size_t>(nodes[ki]), cp, NR, NW, ry, rx);
      // Term ki of the tile's basis, over the tile's window (made only when
      // the cache lacks it; handed over by reference, which std::function
      // holds without an allocation).
      const auto makePicture = [&] {
        std::vector<double> term(static_cast<size_t>(2 * rx + 1) * (2 * ry + 1), 0.0);
        const size_t n = local->nodes.size();
        for (size_t j = 0; j < n; ++j)
        {
          const double m = local->mix[cp][ki * n + j];
          const float* p = g.psf(local->nodes[j], cp);
          for (int r = -ry; r <= ry; ++r)
            for (int c = -rx; c <= rx; ++c)
              term[static_cast<size_t>(r + ry) * (2 * rx + 1) + (c + rx)] +=
                m * p[static_cast<size_t>(Ry + r) * Sw + (Rx + c)];
        }
        std::vector<float> picture(static_cast<size_t>(Sw) * Sh, 0.0f);
        for (int r = -ry; r <= ry; ++r)
          for (int c = -rx; c <= rx; ++c)
            picture[static_cast<size_t>(Ry + r) * Sw + (Rx + c)] =
              static_cast<float>(term[static_cast<size_t>(r + ry) * (2 * rx + 1) + (c + rx)]);
        return picture;
      };
      return I.spectrum(ki, cp, NR, NW, ry, rx, local.get(), std::cref(makePicture));
    };
    // Each kernel's spectrum looked up once per tile: the colour channels
    // (or axes) take the same one, and each lookup takes the cache's lock
    // and searches its map (shared by the threads).
    std::vector<std::shared_ptr<const DepthDependentConvolution::Impl::Spectrum>> termSpectra, nodeSpectra;
    auto kernelSpectrum = [&](size_t ki, int cp, bool term) -> const DepthDependentConvolution::Impl::Spectrum* {
      auto& memo = term ? termSpectra : nodeSpectra;
      const size_t at = ki * static_cast<size_t>(I.Cp) + static_cast<size_t>(cp);
      if (memo.size() <= at)
        memo.resize(std::max(at + 1, (term ? nk : nodes.size()) * static_cast<size_t>(I.Cp)));
      if (!memo[at])
        memo[at] = lookUpSpectrum(ki, cp, term);
      return memo[at].get();
    };
    // Low-rank weights mix every node, so they are summed once for all
    // basis terms: lowMaps[(set's column + ki) * npix + p]. Every sample is
    // written below before it is read: not zeroed first.
    const std::unique_ptr<float[]> lowMapsBuffer(KC > 0 ? new float[KC * npix] : nullptr);
    float* const lowMaps = lowMapsBuffer.get();
    if (KC > 0)
    {
      // Per pixel, its nodes' coefficient rows (the sets' columns, in float)
      // summed with its weights, then spread to the term maps.
      std::vector<int> rowOf(g.nodeCount(), -1); // -1: the node weighs nothing in the tile
      std::vector<float> coeffRows(nodes.size() * KC);
      // Each tile node's row among the basis's nodes (a box basis's nodes
      // include every node that weighs in the tile).
      std::vector<size_t> localRow(local ? nodes.size() : 0);
      for (size_t j = 0; j < localRow.size(); ++j)
      {
        const auto it = std::lower_bound(local->nodes.begin(), local->nodes.end(), nodes[j]);
        if (it == local->nodes.end() || *it != nodes[j])
          throw LensError("internal: a tile node is missing from its basis");
        localRow[j] = static_cast<size_t>(it - local->nodes.begin());
      }
      // Kept sums: per set that takes them, S = sum_{l<K} s_l^2 (0: not
      // kept); each node's first K coefficients then move along the term
      // sums so that its approximation sums as the node does. Without
      // colour axes a PSF channel's set holds the most terms of any channel
      // but keeps the sum of its own channel's.
      std::vector<double> keptS(termSets.size(), 0.0);
      std::vector<int> keptK(termSets.size(), 0);
      for (size_t si = 0; local && si < termSets.size(); ++si)
        if (termSets[si].keep)
        {
          const int cp = termSets[si].cp;
          keptK[si] = !onAxes ? terms.channelK[cp] : termSets[si].K;
          for (int l = 0; l < keptK[si]; ++l)
            keptS[si] += local->termSum[cp][l] * local->termSum[cp][l];
        }
      for (size_t j = 0; j < nodes.size(); ++j)
      {
        rowOf[nodes[j]] = static_cast<int>(j);
        for (size_t si = 0; si < termSets.size(); ++si)
        {
          const TermSet& ts = termSets[si];
          const int cp = ts.cp;
          const bool keep = keptS[si] > 0;
          double delta = 0;
          if (keep)
          {
            const double* c = local->coeff[cp].data() + localRow[j] * local->n;
            const double* sk = local->termSum[cp].data();
            double dot = 0;
            for (int l = 0; l < keptK[si]; ++l)
              dot += c[l] * sk[l];
            delta = (local->nodeSum[cp][localRow[j]] - dot) / keptS[si];
          }
          for (int ki = 0; ki < ts.K; ++ki)
            coeffRows[j * KC + ts.column + static_cast<size_t>(ki)] = static_cast<float>(local
                ? local->coeff[cp][localRow[j] * local->n + ki] +
                    (keep && ki < keptK[si] ? local->termSum[cp][ki] * delta : 0.0)
                : I.coeff[cp][static_cast<size_t>(nodes[j]) * K + ki]);
        }
      }
      std::vector<float> sum(KC);
      // A gather tile inside one angular cell (every column between the same
      // two angle nodes, every row too): per row, the two rows of nodes are
      // mixed once for each column node and depth plane, so a pixel sums 4
      // rows instead of 8 (then weights by column and depth).
      bool oneCell = !fwdScatter;
      const int h0 = fw.col[clampi(ex0, 0, W - 1)].i0, v0 = fw.row[clampi(ey0, 0, H - 1)].i0;
      for (int c = 0; oneCell && c < ew; ++c)
        oneCell = fw.col[clampi(ex0 + c, 0, W - 1)].i0 == h0;
      for (int r = 0; oneCell && r < eh; ++r)
        oneCell = fw.row[clampi(ey0 + r, 0, H - 1)].i0 == v0;
      if (oneCell)
      {
        const int nd = static_cast<int>(fw.planeUsed.size());
        // Coefficient row of node (h, v, d); a node missing from the tile
        // weighs nothing anywhere in it: zeros.
        const std::vector<float> zeros(KC, 0.0f);
        auto rowFor = [&](int h, int v, int d) -> const float* {
          if (h >= fw.nh || v >= fw.nv || d >= nd)
            return zeros.data();
          const int row = rowOf[static_cast<size_t>((d * fw.nv + v) * fw.nh + h)];
          return row < 0 ? zeros.data() : coeffRows.data() + static_cast<size_t>(row) * KC;
        };
        // mixed[(d * 2 + a) * KC + i]: column node h0 + a, plane d, this row.
        std::vector<float> mixed(static_cast<size_t>(nd) * 2 * KC);
        std::vector<char> planeInTile(nd, 0);
        for (int n : nodes)
          planeInTile[n / (fw.nh * fw.nv)] = 1;
        // Per column of the block: t_h; per column of a row: the depth cell and t_d.
        std::vector<float> colT(ew), depthT(ew);
        // Per stretch, each map's coefficients and row (bilinearRows).
        std::vector<float> mapA0(KC), mapDA(KC), mapDB(KC), mapDD(KC);
        std::vector<float*> mapRow(KC);
        std::vector<int32_t> cellOf(ew);
        for (int c = 0; c < ew; ++c)
          colT[c] = fw.col[clampi(ex0 + c, 0, W - 1)].t;
        // The first term's spectrum, over these rows (each next term's comes
        // over the rows of the term before).
        SpreadPrefetch firstTerm;
        for (int ch = 0; local && ch < C; ++ch)
          if (channelTermsK[ch] > 0)
          {
            firstTerm.start(kernelSpectrum(0, std::min(ch, I.Cp - 1), true)->data, eh);
            break;
          }
        for (int r = 0; r < eh; ++r)
        {
          firstTerm.row(r);
          const int cr = clampi(ey0 + r, 0, H - 1);
          const float tv = fw.row[cr].t;
          for (int d = 0; d < nd; ++d)
            if (planeInTile[d])
              for (int a = 0; a < 2; ++a)
              {
                const float* top = rowFor(h0 + a, v0, d);
                const float* bottom = rowFor(h0 + a, v0 + 1, d);
                float* m = mixed.data() + (static_cast<size_t>(d) * 2 + a) * KC;
                for (size_t i = 0; i < KC; ++i)
                  m[i] = (1.0f - tv) * top[i] + tv * bottom[i];
              }
          // A pixel in depth cell d mixes A = mixed(d) and B = mixed(d + 1):
          // (1 - t_d) ((1 - t_h) A_0 + t_h A_1) + t_d ((1 - t_h) B_0 + t_h B_1),
          // along the row's stretches of one depth cell, every map of a
          // stretch in one call (bilinearRows: in vectors; a pixel at a time
          // with short loops over the maps cost more than the basis saved).
          const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(cr) * W;
          // (A gather tile lies inside the region: its columns need no clamp.)
          bool oneDepthCell = true;
          if (ex0 >= 0 && ex0 + ew <= W)
          {
            const AxisWeight* src = depthRow + ex0;
            oneDepthCell = splitWeights(&src->i0, &src->t, sizeof(AxisWeight) / sizeof(int32_t), static_cast<size_t>(ew),
              cellOf.data(), depthT.data(), nullptr, nullptr);
          }
          else
            for (int c = 0; c < ew; ++c)
            {
              const AxisWeight& dw = depthRow[clampi(ex0 + c, 0, W - 1)];
              cellOf[c] = dw.i0;
              depthT[c] = dw.t;
              oneDepthCell &= dw.i0 == cellOf[0];
            }
          for (int c = 0; c < ew;)
          {
            const int d = cellOf[c];
            int end = c + 1;
            if (oneDepthCell)
              end = ew; // most rows: one stretch, not scanned for its end
            while (end < ew && cellOf[end] == d)
              ++end;
            const float* A0 = mixed.data() + static_cast<size_t>(d) * 2 * KC;
            const float* A1 = A0 + KC;
            const float* B0 = d + 1 < nd ? A0 + 2 * KC : zeros.data();
            const float* B1 = d + 1 < nd ? A0 + 3 * KC : zeros.data();
            for (size_t i = 0; i < KC; ++i)
            {
              mapA0[i] = A0[i];
              mapDA[i] = A1[i] - A0[i];
              mapDB[i] = B0[i] - A0[i];
              mapDD[i] = (B1[i] - B0[i]) - mapDA[i];
              mapRow[i] = lowMaps + i * npix + static_cast<size_t>(r) * ew + c;
            }
            bilinearRows(mapRow.data(), KC, colT.data() + c, depthT.data() + c, static_cast<size_t>(end - c),
              mapA0.data(), mapDA.data(), mapDB.data(), mapDD.data());
            c = end;
          }
        }
      }
      NodeWeights nw;
      for (int r = 0; !oneCell && r < eh; ++r)
        for (int c = 0; c < ew; ++c)
        {
          fw.expand(ex0 + c, ey0 + r, nw);
          std::fill(sum.begin(), sum.end(), 0.0f);
          for (int k = 0; k < nw.count; ++k)
          {
            const float w = nw.weight[k];
            const float* a = coeffRows.data() + static_cast<size_t>(rowOf[nw.node[k]]) * KC;
            for (size_t i = 0; i < KC; ++i)
              sum[i] += w * a[i];
          }
          const size_t p = static_cast<size_t>(r) * ew + c;
          for (size_t i = 0; i < KC; ++i)
            lowMaps[i * npix + p] = sum[i];
        }
    }
    // Weight maps over the expanded pixels. A node's weight is the product
    // of its column, row and depth factors, filled in one sequential pass
    // per node.
    std::vector<float> nodeMap(exactChannels ? npix : 0), colFactor(ew);
    size_t mappedKernel = static_cast<size_t>(-1);
    // Term ki's weights in term set `set`, or (term false) node ki's.
    auto weightMap = [&](size_t ki, int set, bool term) -> const float* {
      if (term)
        return lowMaps + (termSets[set].column + ki) * npix;
      if (mappedKernel == ki)
        return nodeMap.data();
      const int node = nodes[ki];
      const int hc = node % fw.nh, vc = (node / fw.nh) % fw.nv, dc = node / (fw.nh * fw.nv);
      for (int c = 0; c < ew; ++c)
        colFactor[c] = nodeFactor(fw.col[clampi(ex0 + c, 0, W - 1)], hc);
      for (int r = 0; r < eh; ++r)
      {
        const int cr = clampi(ey0 + r, 0, H - 1);
        const float rowFactor = nodeFactor(fw.row[cr], vc);
        float* dst = nodeMap.data() + static_cast<size_t>(r) * ew;
        if (rowFactor == 0.0f)
        {
          std::fill(dst, dst + ew, 0.0f);
          continue;
        }
        const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(cr) * W;
        for (int c = 0; c < ew; ++c)
          dst[c] = colFactor[c] == 0.0f ? 0.0f
                                        : rowFactor * colFactor[c] * nodeFactor(depthRow[clampi(ex0 + c, 0, W - 1)], dc);
      }
      mappedKernel = ki;
      return nodeMap.data();
    };
    // Complex products on interleaved float pairs (SimdKernels.h: the
    // processor's widest vector path; std::complex's operator* goes
    // through a NaN-checking library call without -ffast-math).
    auto multiplyInto = [&](const std::complex<float>* a, const decltype(DepthDependentConvolution::Impl::Spectrum::data)& k,
                          std::complex<float>* dst, bool accumulate) {
      complexMultiply(reinterpret_cast<const float*>(a), reinterpret_cast<const float*>(k.data()),
        reinterpret_cast<float*>(dst), NC, accumulate);
    };
    auto toComplex = [](fftwf_complex* p) { return reinterpret_cast<std::complex<float>*>(p); };

    if (flat)
    {
      // Adaptive's flat tile: one value per colour channel.
      for (int ch = 0; ch < C; ++ch)
      {
        const float v = std::max(0.0f, static_cast<float>(flatMid[ch] * flatSum[std::min(ch, I.Cp - 1)]));
        for (int r = 0; r < t.h; ++r)
          std::fill_n(&out.at(ch, t.y0 + r, t.x0), t.w, v);
      }
    }
    else if (!fwdScatter && spatial)
    {
      // Adaptive's spatial tile: out = sum over the (h, d) groups of
      // col_h(x) depth_d(x, y) (A_hd(y) * colour)(x, y), where the group's
      // kernel on row y, A_hd(y) = sum_v row_v(y) node_hvd, is mixed once per
      // row; the correlation runs along the row's columns the group weighs
      // on (weightedCorrelateAdd). The same sum as exact fft's gather over
      // the same window, without the transforms.
      std::vector<float> block(static_cast<size_t>(C) * bw * bh);
      for (int ch = 0; ch < C; ++ch)
      {
        Channel src{ color.channel(std::min(ch, color.channels - 1)), W, H };
        for (int r = 0; r < bh; ++r)
          src.copyRow(t.y0 - ry + r, t.x0 - rx, bw, block.data() + (static_cast<size_t>(ch) * bh + r) * bw);
      }
      std::vector<float> acc(static_cast<size_t>(C) * t.w * t.h, 0.0f), flipped, mixed, wrow(t.w);
      std::vector<const float*> rowPtr;
      for (size_t gi = 0; gi < groups.size(); ++gi)
      {
        const NodeGroup& gr = groups[gi];
        const int gx = groupWindow[gi][0], gy = groupWindow[gi][1];
        const int kw = 2 * gx + 1, kh = 2 * gy + 1;
        const size_t taps = static_cast<size_t>(kw) * kh;
        // The group's nodes over its window, flipped: the correlation's taps.
        flipped.resize(gr.members.size() * I.Cp * taps);
        for (size_t m = 0; m < gr.members.size(); ++m)
          for (int cp = 0; cp < I.Cp; ++cp)
          {
            const float* p = g.psf(nodes[gr.members[m].first], cp);
            float* q = flipped.data() + (m * I.Cp + cp) * taps;
            for (int i = 0; i < kh; ++i)
              for (int jj = 0; jj < kw; ++jj)
                q[static_cast<size_t>(i) * kw + jj] = p[static_cast<size_t>(Ry + gy - i) * Sw + (Rx + gx - jj)];
          }
        mixed.resize(I.Cp * taps);
        rowPtr.resize(kh);
        for (int c = 0; c < t.w; ++c)
          colFactor[c] = nodeFactor(fw.col[t.x0 + c], gr.h);
        for (int r = 0; r < t.h; ++r)
        {
          const size_t first = runStart[gi * t.h + r], end = runStart[gi * t.h + r + 1];
          if (first == end)
            continue;
          const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(t.y0 + r) * W + t.x0;
          for (size_t k = first; k < end; ++k)
            for (int c = runs[k][0]; c < runs[k][1]; ++c)
              wrow[c] = colFactor[c] * nodeFactor(depthRow[c], gr.d);
          std::fill(mixed.begin(), mixed.end(), 0.0f);
          for (size_t m = 0; m < gr.members.size(); ++m)
          {
            const float rowFactor = nodeFactor(fw.row[t.y0 + r], gr.members[m].second);
            if (rowFactor != 0.0f)
              for (int cp = 0; cp < I.Cp; ++cp)
                scaleAdd(mixed.data() + cp * taps, rowFactor, flipped.data() + (m * I.Cp + cp) * taps, taps);
          }
          // Output (r, c) reads block rows r + ry - gy + i, columns c + rx - gx + j.
          for (int ch = 0; ch < C; ++ch)
            for (size_t k = first; k < end; ++k)
            {
              const int c0 = runs[k][0], c1 = runs[k][1];
              for (int i = 0; i < kh; ++i)
                rowPtr[i] = block.data() + (static_cast<size_t>(ch) * bh + r + ry - gy + i) * bw + c0 + rx - gx;
              weightedCorrelateAdd(acc.data() + (static_cast<size_t>(ch) * t.h + r) * t.w + c0, wrow.data() + c0,
                mixed.data() + std::min(ch, I.Cp - 1) * taps, kw, kh, rowPtr.data(), static_cast<size_t>(c1 - c0));
            }
        }
      }
      storeTile(out, t, acc.data(), C);
    }
    else if (!fwdScatter)
    {
      // Gather: one forward transform per colour channel, then per kernel
      // one inverse per channel, weighted by the receiving pixels.
      // Transformed straight into FFTW-aligned buffers (the plan's
      // alignment); only the padding beyond the block is zeroed.
      // On colour axes, the block's colours along them (made for the plan);
      // a flat axis is not transformed.
      for (int ch = 0; ch < C; ++ch)
      {
        if (onAxes && channelTermsK[ch] == 0)
        {
          F.emplace_back();
          continue;
        }
        F.push_back(std::make_unique<FFTWBuffer<fftwf_complex>>(NC));
        if (onAxes)
        {
          // Turned into the transform's shape for the plan.
          fftwf_execute_dft_r2c(plans.forward, axisReal[ch]->p, F.back()->p);
          continue;
        }
        Channel src{ color.channel(std::min(ch, color.channels - 1)), W, H };
        for (int r = 0; r < bh; ++r)
        {
          float* row = real.p + static_cast<size_t>(r) * NW;
          src.copyRow(t.y0 - ry + r, t.x0 - rx, bw, row);
          std::fill(row + bw, row + NW, 0.0f);
        }
        std::fill(real.p + static_cast<size_t>(bh) * NW, real.p + NN, 0.0f);
        fftwf_execute_dft_r2c(plans.forward, real.p, F.back()->p);
      }
      std::vector<float> acc(static_cast<size_t>(C) * t.w * t.h, 0.0f);
      // A flat axis: its mid value times the middle of the PSF sums (FlatAxis).
      for (int ch = 0; onAxes && ch < C; ++ch)
        if (channelTermsK[ch] == 0)
          std::fill_n(acc.data() + static_cast<size_t>(ch) * t.w * t.h, static_cast<size_t>(t.w) * t.h,
            static_cast<float>(axisMid[ch] * flatSum[0]));
      // One kernel on a whole 2D inverse, weighted by the receiving pixels.
      auto inverseWhole = [&](size_t ki, int ch, bool term) {
        const int cp = std::min(ch, I.Cp - 1);
        const float* wmap = weightMap(ki, channelSet[ch], term);
        multiplyInto(toComplex(F[ch]->p), kernelSpectrum(ki, cp, term)->data, toComplex(spec.p), false);
        fftwf_execute_dft_c2r(plans.backward, spec.p, real.p);
        float* a = acc.data() + static_cast<size_t>(ch) * t.w * t.h;
        for (int r = 0; r < t.h; ++r)
        {
          const float* src = real.p + static_cast<size_t>(r + ry) * NW + rx;
          const float* w = wmap + static_cast<size_t>(r) * t.w;
          multiplyAdd(a + static_cast<size_t>(r) * t.w, w, src, static_cast<size_t>(t.w));
        }
      };
      if (local)
      {
        // A tile basis's term on the split inverse: the column pass, then
        // the row pass on the tile's rows only (a whole 2D inverse also
        // transforms the apron's rows). The column pass writes aligned rows
        // (ComplexColumnsBackwardPadded) that the row plan takes in place.
        const int NWc = NW / 2 + 1, S = paddedColumns(NWc);
        const fftwf_plan columnPlan = fftwPlan(FFTKind::ComplexColumnsBackwardPadded, NR, NWc, true);
        const fftwf_plan rowPlan = fftwPlan(FFTKind::ComplexToRealRow, 1, NW, true);
        FFTWBuffer<fftwf_complex> columns(static_cast<size_t>(NR) * S);
        FFTWBuffer<float> rowOut(static_cast<size_t>(NW));
        for (size_t ki = 0; ki < nk; ++ki)
          for (int ch = 0; ch < C; ++ch)
          {
            const int cp = std::min(ch, I.Cp - 1);
            // A channel's basis may end sooner; on colour axes one may run the nodes.
            if (static_cast<int>(ki) >= channelTermsK[ch])
              continue;
            const float* wmap = weightMap(ki, channelSet[ch], true);
            multiplyInto(toComplex(F[ch]->p), kernelSpectrum(ki, cp, true)->data, toComplex(spec.p), false);
            fftwf_execute_dft(columnPlan, spec.p, columns.p);
            float* a = acc.data() + static_cast<size_t>(ch) * t.w * t.h;
            // The next term's spectrum, over the rows of the first axis
            // that takes this term, if an axis takes the next.
            SpreadPrefetch next;
            bool firstAxis = true, nextNeeded = false;
            for (int c = 0; c < C; ++c)
            {
              firstAxis &= c >= ch || static_cast<int>(ki) >= channelTermsK[c];
              nextNeeded |= static_cast<int>(ki) + 1 < channelTermsK[c];
            }
            if (firstAxis && nextNeeded)
              next.start(kernelSpectrum(ki + 1, cp, true)->data, t.h);
            for (int r = 0; r < t.h; ++r)
            {
              next.row(r);
              fftwf_execute_dft_c2r(rowPlan, columns.p + static_cast<size_t>(r + ry) * S, rowOut.p);
              multiplyAdd(a + static_cast<size_t>(r) * t.w, wmap + static_cast<size_t>(r) * t.w, rowOut.p + rx,
                static_cast<size_t>(t.w));
            }
          }
      }
      else if (basisTile)
      {
        for (size_t ki = 0; ki < nk; ++ki)
          for (int ch = 0; ch < C; ++ch)
            inverseWhole(ki, ch, true);
      }
      if (exactChannels)
      {
        // Exact: a pixel's weight of node (h, v, d) is col_h(x) row_v(y)
        // depth_d(x, y), and a 2D inverse is a pass over the columns (along
        // y) then one over the rows (along x). row_v(y) is constant along a
        // row, so it commutes with the row pass: the nodes that differ only
        // in v are summed, weighted by row_v, between the passes, and share
        // one row pass (on the tile's rows only). A node alone in its
        // (h, d) group takes the whole 2D inverse.
        const int NWc = NW / 2 + 1;
        const int S = (NWc + 7) / 8 * 8; // row stride of the sums: aligned rows for the row plan
        bool split = false;
        for (const NodeGroup& gr : groups)
          split |= gr.members.size() > 1;
        const fftwf_plan columnPlan = split ? fftwPlan(FFTKind::ComplexColumnsBackward, NR, NWc, true) : nullptr;
        const fftwf_plan rowPlan = split ? fftwPlan(FFTKind::ComplexToRealRow, 1, NW, true) : nullptr;
        FFTWBuffer<fftwf_complex> sums(split ? static_cast<size_t>(t.h) * S : 0);
        FFTWBuffer<float> rowOut(split ? static_cast<size_t>(NW) : 0);
        std::vector<float> groupMap(split ? npix : 0), rowFactors;
        std::vector<char> groupRow(split ? t.h : 0); // the group weighs somewhere in row r
        for (size_t gi = 0; gi < groups.size(); ++gi)
        {
          const NodeGroup& gr = groups[gi];
          if (gr.members.size() == 1)
          {
            for (int ch = 0; ch < C; ++ch)
              if (channelTermsK[ch] < 0)
                inverseWhole(gr.members[0].first, ch, false);
            continue;
          }
          // The group's weight without the row factor: col_h(x) depth_d(x, y).
          {
            const int hc = gr.h, dc = gr.d;
            // A gather tile lies inside the region: no clamping.
            for (int c = 0; c < t.w; ++c)
              colFactor[c] = nodeFactor(fw.col[t.x0 + c], hc);
            for (int r = 0; r < t.h; ++r)
            {
              const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(t.y0 + r) * W + t.x0;
              // colFactor[c] * nodeFactor(depthRow[c], dc), in vectors.
              groupRow[r] = factorRow(groupMap.data() + static_cast<size_t>(r) * t.w, colFactor.data(), &depthRow->i0,
                &depthRow->t, sizeof(AxisWeight) / sizeof(int32_t), static_cast<size_t>(t.w), dc);
            }
          }
          // A row where the group weighs nothing (its depth plane is not
          // there: a receding floor crosses planes row by row, an object's
          // edge leaves rows of the wall behind) takes no row pass, and its
          // sum is not made: it would only add zeros.
          // Each node's row factors, once for all colour channels.
          rowFactors.resize(gr.members.size() * t.h);
          for (size_t m = 0; m < gr.members.size(); ++m)
            for (int r = 0; r < t.h; ++r)
              rowFactors[m * t.h + r] = nodeFactor(fw.row[t.y0 + r], gr.members[m].second);
          for (int ch = 0; ch < C; ++ch)
          {
            if (channelTermsK[ch] >= 0) // on its tile basis
              continue;
            const int cp = std::min(ch, I.Cp - 1);
            float* sum = reinterpret_cast<float*>(sums.p);
            std::fill(sum, sum + 2 * static_cast<size_t>(t.h) * S, 0.0f);
            for (size_t m = 0; m < gr.members.size(); ++m)
            {
              const size_t ki = gr.members[m].first;
              const float* rowFactor = rowFactors.data() + m * t.h;
              const auto kernelSpec = kernelSpectrum(ki, cp, false);
              multiplyInto(toComplex(F[ch]->p), kernelSpec->data, toComplex(spec.p), false);
              fftwf_execute_dft(columnPlan, spec.p, spec.p);
              const float* b = reinterpret_cast<const float*>(spec.p);
              // The group's next node's spectrum, over this one's rows.
              SpreadPrefetch next;
              if (m + 1 < gr.members.size())
                next.start(kernelSpectrum(gr.members[m + 1].first, cp, false)->data, t.h);
              for (int r = 0; r < t.h; ++r)
              {
                next.row(r);
                const float v = rowFactor[r];
                if (v == 0.0f || !groupRow[r])
                  continue;
                scaleAdd(sum + 2 * static_cast<size_t>(r) * S, v, b + 2 * static_cast<size_t>(r + ry) * NWc,
                  2 * static_cast<size_t>(NWc));
              }
            }
            float* a = acc.data() + static_cast<size_t>(ch) * t.w * t.h;
            // The next group's first node's spectrum (of a group that
            // splits: a node alone takes a whole inverse), over the row
            // passes, after the last channel here that runs the nodes.
            SpreadPrefetch next;
            bool lastChannel = true;
            for (int c = ch + 1; c < C; ++c)
              lastChannel &= channelTermsK[c] >= 0;
            for (size_t gn = gi + 1; lastChannel && gn < groups.size(); ++gn)
              if (groups[gn].members.size() > 1)
              {
                next.start(kernelSpectrum(groups[gn].members[0].first, cp, false)->data, t.h);
                break;
              }
            for (int r = 0; r < t.h; ++r)
            {
              next.row(r);
              if (!groupRow[r])
                continue;
              fftwf_execute_dft_c2r(rowPlan, sums.p + static_cast<size_t>(r) * S, rowOut.p);
              multiplyAdd(a + static_cast<size_t>(r) * t.w, groupMap.data() + static_cast<size_t>(r) * t.w, rowOut.p + rx,
                static_cast<size_t>(t.w));
            }
          }
        }
      }
      if (onAxes)
      {
        // Back from the colour axes: colour channel c = sum_j A(j, c) axis j,
        // row by row straight into the output, clamped as storeTile does
        // (through a tile-sized buffer and storeTile it was a pass more over
        // the tile; a clamping pass after the turn read each row again).
        const size_t tilePixels = static_cast<size_t>(t.w) * t.h;
        float back[9];
        for (int c = 0; c < 3; ++c)
          for (int j = 0; j < 3; ++j)
            back[3 * c + j] = axesMatrix(j, c);
        std::vector<const float*> src(static_cast<size_t>(3) * t.h);
        for (int r = 0; r < t.h; ++r)
          for (int j = 0; j < 3; ++j)
            src[static_cast<size_t>(3) * r + j] = acc.data() + j * tilePixels + static_cast<size_t>(r) * t.w;
        float* dst[3] = { &out.at(0, t.y0, t.x0), &out.at(1, t.y0, t.x0), &out.at(2, t.y0, t.x0) };
        turnColors3Clamped(src.data(), static_cast<size_t>(t.h), back, dst, static_cast<size_t>(out.width),
          static_cast<size_t>(t.w));
      }
      else
        storeTile(out, t, acc.data(), C);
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
        // One kernel's weighted sources on a whole 2D forward transform.
        auto forwardWhole = [&](size_t ki, int cp) {
          bool nonzero = false;
          const float* wk = weightMap(ki, cp, basisTile);
          for (size_t p = 0; p < wmap.size(); ++p)
          {
            wmap[p] = wk[p] * bandMask[p];
            nonzero |= wmap[p] != 0.0f;
          }
          if (!nonzero)
            return;
          const auto kernelSpec = kernelSpectrum(ki, cp, basisTile);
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
        };
        if (basisTile)
        {
          for (size_t ki = 0; ki < nk; ++ki)
            for (int cp = 0; cp < I.Cp; ++cp)
              if (!local || static_cast<int>(ki) < terms.channelK[cp])
                forwardWhole(ki, cp);
        }
        else
        {
          // Exact: the split of gather's inverse, mirrored. A source's weight
          // of node (h, v, d) is col_h(x) row_v(y) depth_d(x, y) (and the
          // band's mask); a 2D forward is a pass over the rows (along x)
          // then one over the columns, and row_v(y) commutes with the row
          // pass. So the sources weighted by col_h depth_d take one row pass
          // per (h, d) group, and each node of the group scales its rows by
          // row_v before its own column pass and product.
          const int NWc = NW / 2 + 1;
          bool split = false;
          for (const NodeGroup& gr : groups)
            split |= gr.members.size() > 1;
          const fftwf_plan rowPlan = split ? fftwPlan(FFTKind::RealToComplexRow, 1, NW, true) : nullptr;
          const fftwf_plan columnPlan = split ? fftwPlan(FFTKind::ComplexColumnsForward, NR, NWc, true) : nullptr;
          FFTWBuffer<float> rowIn(split ? static_cast<size_t>(NW) : 0);
          FFTWBuffer<fftwf_complex> rowOut(split ? static_cast<size_t>(NWc) : 0);
          std::vector<std::complex<float>> rows(split ? static_cast<size_t>(bh) * NWc : 0); // the row pass of the block
          std::vector<float> groupMap(split ? wmap.size() : 0), rowFactors;
          std::vector<char> weighs;
          auto* specC = toComplex(spec.p);
          for (const NodeGroup& gr : groups)
          {
            if (gr.members.size() == 1)
            {
              for (int cp = 0; cp < I.Cp; ++cp)
                forwardWhole(gr.members[0].first, cp);
              continue;
            }
            bool any = false;
            for (int c = 0; c < bw; ++c)
              colFactor[c] = nodeFactor(fw.col[clampi(ex0 + c, 0, W - 1)], gr.h);
            for (int r = 0; r < bh; ++r)
            {
              const AxisWeight* depthRow = fw.depth.data() + static_cast<size_t>(clampi(ey0 + r, 0, H - 1)) * W;
              for (int c = 0; c < bw; ++c)
              {
                const size_t p = static_cast<size_t>(r) * bw + c;
                groupMap[p] = colFactor[c] * nodeFactor(depthRow[clampi(ex0 + c, 0, W - 1)], gr.d) * bandMask[p];
                any |= groupMap[p] != 0.0f;
              }
            }
            if (!any)
              continue;
            // Each node's row factors over the block, and whether it weighs
            // there at all, once for every picture.
            rowFactors.resize(gr.members.size() * bh);
            weighs.assign(gr.members.size(), 0);
            for (size_t m = 0; m < gr.members.size(); ++m)
              for (int r = 0; r < bh; ++r)
              {
                rowFactors[m * bh + r] = nodeFactor(fw.row[clampi(ey0 + r, 0, H - 1)], gr.members[m].second);
                weighs[m] |= rowFactors[m * bh + r] != 0.0f;
              }
            // The group's row pass of one picture (a colour channel's
            // weighted sources, or the weights alone for the coverage);
            // then per node: rows scaled by row_v, column pass, product.
            auto transformGroup = [&](const float* colour, int cp, std::vector<std::complex<float>>& acc) {
              for (int r = 0; r < bh; ++r)
              {
                const float* m = groupMap.data() + static_cast<size_t>(r) * bw;
                if (colour)
                {
                  Channel src{ colour, W, H };
                  src.copyRow(ey0 + r, ex0, bw, rowIn.p);
                  for (int c = 0; c < bw; ++c)
                    rowIn.p[c] *= m[c];
                }
                else
                  std::copy(m, m + bw, rowIn.p);
                std::fill(rowIn.p + bw, rowIn.p + NW, 0.0f);
                fftwf_execute_dft_r2c(rowPlan, rowIn.p, rowOut.p);
                std::copy(toComplex(rowOut.p), toComplex(rowOut.p) + NWc, rows.begin() + static_cast<size_t>(r) * NWc);
              }
              for (size_t m = 0; m < gr.members.size(); ++m)
              {
                if (!weighs[m])
                  continue;
                const size_t ki = gr.members[m].first;
                for (int r = 0; r < bh; ++r)
                {
                  const float v = rowFactors[m * bh + r];
                  const std::complex<float>* srow = rows.data() + static_cast<size_t>(r) * NWc;
                  std::complex<float>* drow = specC + static_cast<size_t>(r) * NWc;
                  for (int i = 0; i < NWc; ++i)
                    drow[i] = v * srow[i];
                }
                std::fill(specC + static_cast<size_t>(bh) * NWc, specC + NC, std::complex<float>(0));
                fftwf_execute_dft(columnPlan, spec.p, spec.p);
                multiplyInto(specC, kernelSpectrum(ki, cp, false)->data, acc.data(), true);
              }
            };
            for (int cp = 0; cp < I.Cp; ++cp)
            {
              for (int ch = cp; ch < C; ch += (I.Cp == 1 ? 1 : C))
                transformGroup(color.channel(std::min(ch, color.channels - 1)), cp, accL[ch]);
              if (layered)
                transformGroup(nullptr, cp, accA[cp]);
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
    if (I.adaptive)
    {
      // Per-kernel transforms, counted per colour channel.
      f.inverseExact += nodes.size() * C;
      for (int ch = 0; ch < C; ++ch)
        f.inverseUsed += spatial || flat ? 0 : local && channelTermsK[ch] >= 0 ? channelTermsK[ch] : nodes.size();
      f.axesTiles += onAxes;
      for (int ch = 0; onAxes && ch < C; ++ch)
        f.flatAxes += channelTermsK[ch] == 0;
      f.spatialTiles += spatial;
      f.flatTiles += flat;
      if (flat)
        f.residualBound = std::max(f.residualBound, flatBound);
      if (local)
      {
        ++f.basisTiles;
        f.residualBound = std::max(f.residualBound, !onAxes ? terms.bound : axes.bound);
      }
    }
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
} // namespace lenssim
