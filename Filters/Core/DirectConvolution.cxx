// The direct method: the paper's algorithm as written, the reference the
// others are tested against. Gather: per pixel the 8 enclosing PSFs are
// interpolated and the mix is convolved with the neighbourhood. Scatter and
// layered: each source spreads by its own PSF, computed per receiving pixel.
#include "ConvolutionMethods.h"

#include <algorithm>

namespace lenssim
{
void convolveDirect(const DepthDependentConvolution::Impl& I, ConvolutionFrame& f)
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
} // namespace lenssim
