// Adaptive (`--method adaptive --tolerance T`, AdaptiveConvolution.h): the
// tiles' bases (of their nodes, or of the box of PSFs their pixels mix) and
// their residuals' bounds, how many terms a tile takes, its colour axes,
// and the choice of how each tile runs. The tiled engine
// (FFTConvolution.cxx) runs it.
#include "AdaptiveConvolution.h"

#include "LensError.h"
#include "SimdKernels.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace lenssim
{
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
// holds). With `term` (k's, of Rt.rows() samples), the residuals first lose
// its part, column j w[j] term (the update Eigen's outer product Rt -= term^T
// w^T makes, element for element: the same bits), in the pass that sums
// them: a residual is a column, contiguous, and each column is read twice
// (its sums, then the kept sums), with four sums side by side (vectors). As
// Eigen expressions, the update and four reductions a column had been half
// of making a box basis.
// Two doubles in a vector register (GCC's vector extension: SSE2 on
// baseline x86-64), loaded and stored wherever they lie.
typedef double Double2 __attribute__((vector_size(16)));
typedef long long Long2 __attribute__((vector_size(16)));
inline Double2 load2(const double* p)
{
  Double2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store2(double* p, Double2 v)
{
  std::memcpy(p, &v, sizeof v);
}
inline Double2 abs2(Double2 v)
{
  const Long2 magnitude = { 0x7fffffffffffffffLL, 0x7fffffffffffffffLL };
  return reinterpret_cast<Double2>(reinterpret_cast<Long2>(v) & magnitude);
}
inline double total(Double2 a, Double2 b)
{
  const Double2 s = a + b;
  return s[0] + s[1];
}

void recordResiduals(DepthDependentConvolution::Impl::LocalBasis& e, int cp, int k, Eigen::MatrixXd& Rt,
  const double* term, const double* w, const Eigen::VectorXd& T, double S)
{
  const Eigen::Index n = Rt.rows();
  const double* t = T.data();
  for (Eigen::Index j = 0; j < Rt.cols(); ++j)
  {
    double* r = Rt.col(j).data();
    Double2 a0 = { 0, 0 }, a1 = a0, s0 = a0, s1 = a0;
    Eigen::Index i = 0;
    if (term)
    {
      const Double2 wj = { w[j], w[j] };
      for (; i + 4 <= n; i += 4)
      {
        const Double2 x0 = load2(r + i) - wj * load2(term + i), x1 = load2(r + i + 2) - wj * load2(term + i + 2);
        store2(r + i, x0);
        store2(r + i + 2, x1);
        a0 += abs2(x0);
        a1 += abs2(x1);
        s0 += x0;
        s1 += x1;
      }
      for (Eigen::Index q = i; q < n; ++q)
        r[q] -= w[j] * term[q];
    }
    else
      for (; i + 4 <= n; i += 4)
      {
        const Double2 x0 = load2(r + i), x1 = load2(r + i + 2);
        a0 += abs2(x0);
        a1 += abs2(x1);
        s0 += x0;
        s1 += x1;
      }
    double l1 = total(a0, a1), sum = total(s0, s1);
    for (Eigen::Index q = i; q < n; ++q)
    {
      l1 += std::abs(r[q]);
      sum += r[q];
    }
    e.l1Max[cp][k] = std::max(e.l1Max[cp][k], l1);
    e.sumMax[cp][k] = std::max(e.sumMax[cp][k], std::abs(sum));
    e.l1Sum[cp][k] += l1;
    // Without a term that sums to anything, nothing to keep: as R.
    const double c = S > 0 ? sum / S : 0.0;
    const Double2 c2 = { c, c };
    Double2 k0 = { 0, 0 }, k1 = k0, ks0 = k0, ks1 = k0;
    for (i = 0; i + 4 <= n; i += 4)
    {
      const Double2 x0 = load2(r + i) - c2 * load2(t + i), x1 = load2(r + i + 2) - c2 * load2(t + i + 2);
      k0 += abs2(x0);
      k1 += abs2(x1);
      ks0 += x0;
      ks1 += x1;
    }
    double keptL1 = total(k0, k1), keptSum = total(ks0, ks1);
    for (; i < n; ++i)
    {
      const double x = r[i] - c * t[i];
      keptL1 += std::abs(x);
      keptSum += x;
    }
    e.l1MaxKept[cp][k] = std::max(e.l1MaxKept[cp][k], keptL1);
    e.sumMaxKept[cp][k] = std::max(e.sumMaxKept[cp][k], std::abs(keptSum));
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
        Eigen::RowVectorXd term;
        Eigen::VectorXd w; // term k's weight in each node
        if (sigma > 0)
        {
          term = (M.transpose() * u / sigma).transpose();
          w = sigma * u;
          addTermSum(*e, cp, k, term, T, S);
          for (int j = 0; j < n; ++j)
          {
            e->mix[cp][static_cast<size_t>(k) * n + j] = u(j) / sigma;
            e->coeff[cp][static_cast<size_t>(j) * n + k] = sigma * u(j);
          }
        }
        recordResiduals(*e, cp, k, Rt, sigma > 0 ? term.data() : nullptr, w.data(), T, S);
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
        const bool kept = sigma > 1e-12 * std::sqrt(std::max(es.eigenvalues()(m - 1), 0.0));
        Eigen::RowVectorXd term;
        Eigen::VectorXd cornerCoeff; // term k's weight in each corner
        if (kept)
        {
          const Eigen::VectorXd u = es.eigenvectors().col(col);
          const Eigen::VectorXd mixK = Wc.transpose() * u / sigma; // term k over the nodes
          term = mixK.transpose() * M;
          // Projections: the nodes' (what the pixels' term weights sum) and
          // the corners' (what the bound is of), by the same formula.
          const Eigen::VectorXd nodeCoeff = M * term.transpose();
          cornerCoeff = P * term.transpose();
          addTermSum(*e, cp, k, term, T, S);
          for (int j = 0; j < nb; ++j)
          {
            e->mix[cp][static_cast<size_t>(k) * nb + j] = mixK(j);
            e->coeff[cp][static_cast<size_t>(j) * n + k] = nodeCoeff(j);
          }
        }
        recordResiduals(*e, cp, k, Rt, kept ? term.data() : nullptr, cornerCoeff.data(), T, S);
      }
    }
  });
  return e;
}

namespace
{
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
// vectors, read the same cache lines.) With them, the samples' variance
// along each axis.
struct PrincipalAxes
{
  Eigen::Matrix3d A;
  double variance[3] = { 0, 0, 0 };
};

PrincipalAxes principalAxes(const PlanarImage& color, int x0, int y0, int w, int h)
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
  PrincipalAxes p;
  p.A = es.eigenvectors().rowwise().reverse().transpose();
  for (int j = 0; j < 3; ++j)
    p.variance[j] = std::max(0.0, es.eigenvalues()(2 - j));
  return p;
}

// The block at (x0, y0), bw x bh (its rows and columns clamped to the
// image), turned onto the axes A (rows) in one call, into planes of the
// transform's NR x NW, zero-padded: each axis's forward transform input.
// lo and hi: each axis's range over the block.
void turnBlockOntoAxes(const PlanarImage& color, int x0, int y0, int bw, int bh, const Eigen::Matrix3d& A, int NR,
  int NW, std::array<std::unique_ptr<FFTWBuffer<float>>, 3>& planes, float (&lo)[3], float (&hi)[3])
{
  const int W = color.width, H = color.height;
  for (auto& plane : planes)
    plane = std::make_unique<FFTWBuffer<float>>(static_cast<size_t>(NR) * NW);
  float m[9];
  for (int j = 0; j < 3; ++j)
  {
    lo[j] = INFINITY;
    hi[j] = -INFINITY;
    for (int ch = 0; ch < 3; ++ch)
      m[3 * j + ch] = static_cast<float>(A(j, ch));
  }
  const bool inside = x0 >= 0 && x0 + bw <= W;
  std::vector<float> clampedRows(inside ? 0 : static_cast<size_t>(3) * bh * bw);
  std::vector<const float*> src(static_cast<size_t>(3) * bh);
  for (int r = 0; r < bh; ++r)
  {
    const int sr = clampi(y0 + r, 0, H - 1);
    for (int ch = 0; ch < 3; ++ch)
    {
      const size_t k = static_cast<size_t>(3) * r + ch;
      if (inside)
        src[k] = color.channel(ch) + static_cast<size_t>(sr) * W + x0;
      else
      {
        float* row = clampedRows.data() + k * bw;
        Channel{ color.channel(ch), W, H }.copyRow(sr, x0, bw, row);
        src[k] = row;
      }
    }
  }
  float* dst[3] = { planes[0]->p, planes[1]->p, planes[2]->p };
  turnColors3(src.data(), static_cast<size_t>(bh), m, dst, static_cast<size_t>(NW), static_cast<size_t>(bw),
    static_cast<size_t>(NW), lo, hi);
  for (int j = 0; j < 3; ++j)
    std::fill(planes[j]->p + static_cast<size_t>(bh) * NW, planes[j]->p + static_cast<size_t>(NR) * NW, 0.0f);
}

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

AdaptiveTile chooseAdaptiveTile(DepthDependentConvolution::Impl& I, const ConvolutionFrame& f, const Tile& t,
  const std::vector<int>& nodes, const std::vector<NodeGroup>& groups, int rx, int ry, bool tileSupport)
{
  const PixelPSFGrid& g = I.g;
  const PlanarImage& color = f.color;
  const FrameWeights& fw = f.fw;
  const int W = f.W, H = f.H, C = f.C;
  const bool fwdScatter = f.scatter();
  AdaptiveTile tile(C, I.Cp);
  // The decision fills the tile's fields through these names (references,
  // which the lambdas below may capture; structured bindings may not be).
  auto& local = tile.local;
  TileTerms& terms = tile.terms;
  bool& onAxes = tile.onAxes;
  auto& axisReal = tile.axisReal;
  AxesTerms& axes = tile.axes;
  double* const axisMid = tile.axisMid;
  Eigen::Matrix3f& axesMatrix = tile.axesMatrix;
  bool& spatial = tile.spatial;
  bool& flat = tile.flat;
  double& flatBound = tile.flatBound;
  std::vector<double>& flatMid = tile.flatMid;
  std::vector<double>& flatSum = tile.flatSum;
  auto& runs = tile.runs;
  auto& runStart = tile.runStart;
  auto& groupWindow = tile.groupWindow;
  // The nodes' largest |PSF|_1 and half the range of their sums over the
  // window (PSF channel 0), for flat colour axes (FlatAxis); flatAxes:
  // measured (flat tiles on), so an axis may be flat.
  FlatAxis flatAxis;
  bool flatAxes = false;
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
      const PrincipalAxes pa = principalAxes(color, t.x0 - rx, t.y0 - ry, bw0, bh0);
      const Eigen::Matrix3d& A = pa.A;
      // Before the block is turned (a pass over it and three planes of the
      // transform's size, which a tile whose axes lose throws away: on
      // random colours every tile, and adaptive ran 10% slower than fft
      // where it ran exact), the cheapest the axes could be: an axis's
      // colours over the block span at least those of the samples, whose
      // half-range is at least their standard deviation, and each
      // option's bound grows with the half-range and the mid (taken as 0
      // here), so the plan on these can only be cheaper than the real
      // one. Where even it costs what the channels do, the axes lose. The
      // moments are summed in float along each row (up to n / 8 terms a
      // lane: a relative error of about 1e-5 for n = 1024), so a variance
      // may be off by some 1e-4 of the brightest colour squared, more than
      // a nearly flat axis's own: it is lowered by 1e-3 of that first.
      const double slack = 1e-3 * f.maxColour * f.maxColour;
      std::vector<double> leastHalf(3), noMid(3, 0.0);
      for (int j = 0; j < 3; ++j)
        leastHalf[j] = std::sqrt(std::max(0.0, pa.variance[j] - slack));
      tile.axesRuledOut = I.axesLeastCost &&
        axesTerms(*local, A, leastHalf, noMid, I.keptSums, f.maxColour, I.residualBudget, exactCost,
          flatAxes ? &flatAxis : nullptr)
              .cost +
            kAxesCost >=
          rgbCost;
      if (!tile.axesRuledOut)
      {
        float lo[3], hi[3];
        turnBlockOntoAxes(color, t.x0 - rx, t.y0 - ry, bw0, bh0, A, NRt, NWt, axisReal, lo, hi);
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
  return tile;
}
} // namespace lenssim
