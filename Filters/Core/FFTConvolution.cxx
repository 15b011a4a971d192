// The tiled FFT methods: fft (exact), lowrank (a K-term PSF basis:
// LowRankConvolution.cxx) and the tiles adaptive runs (how each runs:
// AdaptiveConvolution.cxx).
// Tiles aligned to the grid's angular cells; per tile only the nodes whose
// weight is non-zero there, each on the smallest transform that holds the
// tile with its own support's apron; kernel spectra prepared once and reused
// across frames (ConvolutionMethods.h). Gather: one forward transform per
// colour channel, one inverse per node and channel, weighted by the
// receiving pixels. Scatter and layered: the weighted sources transformed
// per node, products summed in the frequency domain. Exact tiles split each
// 2D transform into its row and column passes so that the nodes that differ
// only in their vertical angle share the row pass (nodeGroups).
#include "AdaptiveConvolution.h"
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

// The nodes that weigh in tile t, sorted (a fixed order: the same bits
// whatever the schedule): those of its pixels (gather) or of the sources
// whose light can reach it within the common support (scatter), clamped
// edge sources included; unpruned, every node of the grid.
std::vector<int> tileNodes(const DepthDependentConvolution::Impl& I, const ConvolutionFrame& f, const Tile& t)
{
  const PixelPSFGrid& g = I.g;
  const PlanarImage& color = f.color;
  const FrameWeights& fw = f.fw;
  const int W = f.W, H = f.H, Sw = I.Sw, Sh = I.Sh, Rx = I.Rx, Ry = I.Ry;
  const bool fwdScatter = f.scatter();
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
  std::sort(nodes.begin(), nodes.end());
  return nodes;
}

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
    const std::vector<int> nodes = tileNodes(I, f, t);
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
    // Adaptive: how the tile runs (AdaptiveConvolution.cxx); otherwise, or
    // where it decides nothing else, exact.
    AdaptiveTile adaptiveTile =
      I.adaptive ? chooseAdaptiveTile(I, f, t, nodes, groups, rx, ry, tileSupport) : AdaptiveTile(C, I.Cp);
    const auto& local = adaptiveTile.local;
    const TileTerms& terms = adaptiveTile.terms;
    const bool onAxes = adaptiveTile.onAxes;
    const auto& axisReal = adaptiveTile.axisReal;
    const AxesTerms& axes = adaptiveTile.axes;
    const double* const axisMid = adaptiveTile.axisMid;
    const Eigen::Matrix3f& axesMatrix = adaptiveTile.axesMatrix;
    const bool spatial = adaptiveTile.spatial, flat = adaptiveTile.flat;
    const double flatBound = adaptiveTile.flatBound;
    const std::vector<double>& flatMid = adaptiveTile.flatMid;
    const std::vector<double>& flatSum = adaptiveTile.flatSum;
    const auto& runs = adaptiveTile.runs;
    const auto& runStart = adaptiveTile.runStart;
    const auto& groupWindow = adaptiveTile.groupWindow;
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
      f.axesRuledOut += adaptiveTile.axesRuledOut;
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
