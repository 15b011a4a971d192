#pragma once
// Where the parts of a figure go, in pixels: computed here, plain C++, so
// that tests can check that nothing covers anything else, and the VTK views
// only place what this says.
#include <vector>

namespace lenssim
{
// [x0, x1) x [y0, y1) in pixels, y downwards from the top.
struct PixelBox
{
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  bool overlaps(const PixelBox& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
  bool inside(const PixelBox& o) const { return x0 >= o.x0 && x1 <= o.x1 && y0 >= o.y0 && y1 <= o.y1; }
};

// The depth-band view: the picture (imageW x imageH) as large as fits on
// the left of a view of viewW x viewH below a title line of titlePx, and a
// legend strip of its own on the right, entries tall.
struct BandsLayout
{
  PixelBox image, legend;
};
BandsLayout bandsLayout(int viewW, int viewH, int imageW, int imageH, int entries, int titlePx = 22);

// The PSF-slices picture: the PSFs of one depth plane by angle on labelled
// axes (left), with a scale bar below; on the right a row of thumbnails, the
// PSFs of one direction through every depth plane, and under it the PSF of
// the picked pixel magnified, with its text beside it.
struct PsfSlicesLayout
{
  int width = 0, height = 0;   // the canvas
  int mosaicZoom = 1;          // canvas px per PSF pixel in the mosaic
  int cell = 0;                // mosaic cell pitch (canvas px)
  PixelBox mosaic;             // nh x nv cells, highest vertical angle on top
  std::vector<int> columnX;    // centre of each horizontal-angle column
  std::vector<int> rowY;       // centre of each vertical-angle row (index v)
  PixelBox scaleBar;           // below the mosaic, its label to the right
  int thumbZoom = 1;
  std::vector<PixelBox> thumbs; // one per depth plane, in the grid's order
  PixelBox magnified;          // the picked pixel's PSF
  int magnifiedZoom = 1;
  PixelBox info;               // its text
};
// `detailPx`: the side of the crop about the PSF centre that the thumbnails
// and the magnified PSF show (where their energy is).
PsfSlicesLayout psfSlicesLayout(int nh, int nv, int nd, int psfW, int psfH, int detailPx);
} // namespace lenssim
