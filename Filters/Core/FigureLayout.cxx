#include "FigureLayout.h"

#include <algorithm>
#include <cmath>

namespace lenssim
{
BandsLayout bandsLayout(int viewW, int viewH, int imageW, int imageH, int entries, int titlePx)
{
  BandsLayout L;
  const int margin = 4;
  // The strip: a third of the width, within what its text needs.
  const int stripW = std::clamp(viewW / 3, std::min(120, viewW / 2), 300);
  const int areaW = std::max(1, viewW - stripW - 3 * margin), areaH = std::max(1, viewH - titlePx - 2 * margin);
  const double scale = std::min(areaW / double(std::max(1, imageW)), areaH / double(std::max(1, imageH)));
  const int w = std::max(1, static_cast<int>(std::floor(imageW * scale))),
            h = std::max(1, static_cast<int>(std::floor(imageH * scale)));
  L.image.x0 = margin + (areaW - w) / 2;
  L.image.x1 = L.image.x0 + w;
  L.image.y0 = titlePx + margin + (areaH - h) / 2;
  L.image.y1 = L.image.y0 + h;
  L.legend.x0 = margin + areaW + margin;
  L.legend.x1 = viewW - margin;
  L.legend.y0 = titlePx + margin;
  // About 18 px a line, never taller than the view.
  L.legend.y1 = std::min(viewH - margin, L.legend.y0 + 18 * std::max(1, entries) + 8);
  return L;
}

PsfSlicesLayout psfSlicesLayout(int nh, int nv, int nd, int psfW, int psfH, int detailPx)
{
  PsfSlicesLayout L;
  const int title = 26, left = 50, below = 62, gap = 2, margin = 14;
  // The mosaic about 360 px on its larger side, in whole-pixel zooms.
  const int n = std::max(nh, nv), psf = std::max(psfW, psfH);
  L.mosaicZoom = std::clamp(360 / std::max(1, n * (psf + gap)), 1, 8);
  L.cell = psf * L.mosaicZoom + gap;
  L.mosaic = { left, title, left + nh * L.cell + gap, title + nv * L.cell + gap };
  for (int h = 0; h < nh; ++h)
    L.columnX.push_back(L.mosaic.x0 + gap + h * L.cell + (psfW * L.mosaicZoom) / 2);
  for (int v = 0; v < nv; ++v)
    L.rowY.push_back(L.mosaic.y0 + gap + (nv - 1 - v) * L.cell + (psfH * L.mosaicZoom) / 2);
  L.scaleBar = { L.mosaic.x0, L.mosaic.y1 + 34, L.mosaic.x0 + 10, L.mosaic.y1 + 40 };
  // Thumbnails: about 40 px each, labels 48 px apart at least.
  const int x0 = L.mosaic.x1 + margin + 10;
  const int detail = std::max(1, detailPx);
  L.thumbZoom = std::clamp(40 / detail, 1, 8);
  const int tw = detail * L.thumbZoom, th = detail * L.thumbZoom, tgap = std::max(8, 52 - tw);
  for (int d = 0; d < nd; ++d)
    L.thumbs.push_back({ x0 + d * (tw + tgap), title + 16, x0 + d * (tw + tgap) + tw, title + 16 + th });
  const int thumbsRight = nd > 0 ? L.thumbs.back().x1 : x0;
  // The picked PSF about 150 px, with room for its label (below the thumbs' labels).
  L.magnifiedZoom = std::clamp(150 / detail, 1, 16);
  const int mw = detail * L.magnifiedZoom, mh = detail * L.magnifiedZoom;
  const int my = title + 16 + th + 56;
  L.magnified = { x0, my, x0 + mw, my + mh };
  L.info = { L.magnified.x1 + 12, my, L.magnified.x1 + 12 + 270, my + std::max(mh, 150) };
  L.width = std::max({ thumbsRight, L.info.x1, L.mosaic.x1 }) + margin;
  L.height = std::max({ L.mosaic.y1 + below, L.info.y1 + margin, L.magnified.y1 + margin });
  return L;
}
} // namespace lenssim
