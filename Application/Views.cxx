#include "Views.h"

#include "ColorImage.h"
#include "DepthBuffer.h"
#include "FigureLayout.h"
#include "PSFMoments.h"
#include "PSFMosaic.h"
#include "WindowCapture.h"
#include "vtkDepthDependentConvolution.h"

#include <vtkCamera.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkImageMapper3D.h>
#include <vtkImageReslice.h>
#include <vtkLegendBoxActor.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPlaneSource.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkProperty2D.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSMPTools.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <memory>
#include <sstream>
#include <utility>

namespace lenssim
{
namespace
{
// "0.4 m", "infinity", and with `diopters` " (2.5 D)" after it.
std::string distanceName(double metres, bool diopters)
{
  std::ostringstream s;
  s << std::setprecision(3);
  if (std::isinf(metres))
    s << "infinity";
  else
    s << metres << " m";
  if (diopters)
    s << " (" << (std::isinf(metres) ? 0.0 : 1.0 / metres) << " D)";
  return s.str();
}
} // namespace

vtkSmartPointer<vtkImageData> pictureToVTK(const PlanarImage& p, bool encoded)
{
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->SetDimensions(p.width, p.height, 1);
  img->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* d = static_cast<unsigned char*>(img->GetScalarPointer());
  // Row by row, each channel's codes first: linear pictures take round(255
  // linearToSrgb(v)) by table (encodeSrgb8Codes), not a pow per sample of
  // every picture of every frame; encoded ones round(255 v), clamped, as
  // std::lround rounds a value >= 0 (half away from zero) without its call.
  // A call per sample (lround, the encoder) was a tenth of `view`.
  // Rows in parallel: the view converts three pictures every frame.
  vtkSMPTools::For(0, p.height, [&](int j0, int j1) {
    std::vector<unsigned char> codes(static_cast<size_t>(3) * p.width);
    for (int j = j0; j < j1; ++j)
    {
      for (int k = 0; k < 3; ++k)
      {
        const float* row = p.channel(std::min(k, p.channels - 1)) + static_cast<size_t>(p.height - 1 - j) * p.width;
        unsigned char* out = codes.data() + static_cast<size_t>(k) * p.width;
        if (!encoded)
          encodeSrgb8Codes(row, static_cast<size_t>(p.width), out);
        else
          for (int i = 0; i < p.width; ++i)
          {
            const double x = std::clamp(static_cast<double>(row[i]), 0.0, 1.0) * 255; // NaN: clamp gives NaN
            const int f = x >= 0 ? static_cast<int>(x) : 0;                            // NaN: 0, as lround's cast here
            out[i] = static_cast<unsigned char>(f + (x - f >= 0.5 ? 1 : 0));
          }
      }
      unsigned char* dst = d + static_cast<size_t>(j) * p.width * 3;
      for (int i = 0; i < p.width; ++i)
        for (int k = 0; k < 3; ++k)
          *dst++ = codes[static_cast<size_t>(k) * p.width + i];
    }
  });
  return img;
}

std::vector<std::string> depthBandLabels(const LensModel& lens)
{
  const bool vergence = lens.depthAxis == DepthAxis::VergenceD;
  std::vector<double> planes;
  for (double d : lens.depths)
    planes.push_back(vergence ? (d > 0 ? 1.0 / d : INFINITY) : d);
  std::sort(planes.begin(), planes.end());
  auto name = [&](double m) { return distanceName(m, vergence); };
  std::vector<std::string> labels;
  labels.push_back("nearer than " + name(planes.front()));
  for (size_t i = 1; i < planes.size(); ++i)
    labels.push_back(name(planes[i - 1]) + " to " + name(planes[i]));
  // With the last plane at infinity nothing lies beyond it: that band stays
  // empty and unlabelled (depthBand puts infinite depths in the band before).
  labels.push_back(std::isinf(planes.back()) ? std::string() : "beyond " + name(planes.back()));
  return labels;
}

struct Views::Parts
{
  struct ImageView
  {
    vtkNew<vtkRenderer> renderer;
    vtkNew<vtkImageActor> actor;
    vtkNew<vtkTextActor> title;
  };
  ImageView original, blurred, bands, psf;
  vtkNew<vtkLegendBoxActor> legend;
  int legendEntries = 1;
  PlanarImage encodedScene; // the distorted frame as 8-bit sRGB values, refilled every frame
  vtkSmartPointer<vtkRenderWindow> snapshotWindow; // Views::snapshot's, made on its first call
  // The PSF view's text actors, kept from frame to frame and refilled: a
  // label whose text and style stay is not rasterised again (new actors for
  // every frame were a tenth of the view's frame).
  std::vector<vtkSmartPointer<vtkTextActor>> psfLabels;
  // The PSF view's picture without what the picked pixel changes (the
  // mosaic of one plane, the scale bar, the frame of the picked PSF), and
  // what it was drawn for.
  PlanarImage psfBase;
  std::shared_ptr<const PixelPSFGrid> psfBaseGrid;
  int psfBasePlane = -1, psfBaseDetail = -1;
  // The depth-band legend's entries as last set (text, then band index).
  std::vector<std::pair<std::string, int>> legendShown;
  vtkNew<vtkTextActor> status;
};

namespace
{
void setupImageView(vtkRenderer* ren, vtkImageActor* actor, vtkTextActor* title, const std::string& text)
{
  actor->InterpolateOff();
  ren->AddActor(actor);
  ren->SetBackground(0.12, 0.12, 0.14);
  title->SetInput(text.c_str());
  title->GetTextProperty()->SetFontSize(16);
  title->GetTextProperty()->SetColor(1, 1, 0.85);
  title->GetTextProperty()->SetBackgroundColor(0, 0, 0);
  title->GetTextProperty()->SetBackgroundOpacity(0.6);
  title->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  title->SetPosition(0.01, 0.955);
  ren->AddViewProp(title);
}

// Fits the parallel camera to show the whole image in the viewport.
void fitImage(vtkRenderer* ren, vtkImageData* img)
{
  int dims[3];
  img->GetDimensions(dims);
  vtkCamera* cam = ren->GetActiveCamera();
  cam->ParallelProjectionOn();
  const double cx = (dims[0] - 1) / 2.0, cy = (dims[1] - 1) / 2.0;
  cam->SetFocalPoint(cx, cy, 0);
  cam->SetPosition(cx, cy, 1000);
  cam->SetViewUp(0, 1, 0);
  double aspect[2];
  ren->GetAspect(aspect);
  const double viewAspect = aspect[0] > 0 ? aspect[0] / aspect[1] : 1.0;
  const double half = std::max(dims[1] / 2.0, dims[0] / 2.0 / viewAspect);
  cam->SetParallelScale(half * 1.02);
  ren->ResetCameraClippingRange();
}
} // namespace

Views::Views(Simulator& sim)
  : mSim(sim), mParts(std::make_unique<Parts>())
{
  Parts& P = *mParts;
  setupImageView(P.original.renderer, P.original.actor, P.original.title, "original");
  setupImageView(P.blurred.renderer, P.blurred.actor, P.blurred.title,
    "blurred through " + sim.lens()->name);
  setupImageView(P.bands.renderer, P.bands.actor, P.bands.title, "depth bands of the lens planes");
  setupImageView(P.psf.renderer, P.psf.actor, P.psf.title, "PSF slices");
  // Legend: in a strip of its own beside the picture (bandsLayout), one
  // entry per band present in the frame; entries are set in update().
  P.legend->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  P.legend->GetPosition2Coordinate()->SetCoordinateSystemToNormalizedViewport();
  P.legend->UseBackgroundOn();
  P.legend->SetBackgroundColor(0.05, 0.05, 0.06);
  P.legend->SetBackgroundOpacity(1.0);
  P.legend->BorderOff();
  P.legend->GetEntryTextProperty()->SetColor(1, 1, 1);
  P.legend->GetEntryTextProperty()->SetFontSize(12);
  P.bands.renderer->AddViewProp(P.legend);
  P.status->GetTextProperty()->SetFontSize(12);
  P.status->GetTextProperty()->SetColor(0.8, 1, 0.8);
  P.status->GetTextProperty()->SetBackgroundColor(0, 0, 0);
  P.status->GetTextProperty()->SetBackgroundOpacity(0.65);
  P.status->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  P.status->SetPosition(0.01, 0.01);
  P.blurred.renderer->AddViewProp(P.status);
  const size_t nd = sim.lens()->nd();
  mPlane = static_cast<int>(nd) - 1;
}

Views::~Views() = default;

vtkRenderer* Views::original() const
{
  return mParts->original.renderer;
}
vtkRenderer* Views::blurred() const
{
  return mParts->blurred.renderer;
}
vtkRenderer* Views::depthBands() const
{
  return mParts->bands.renderer;
}
vtkRenderer* Views::psfSlices() const
{
  return mParts->psf.renderer;
}

vtkLegendBoxActor* Views::depthBandLegend() const
{
  return mParts->legend;
}

void Views::setPlane(int plane)
{
  const int nd = static_cast<int>(mSim.lens()->nd());
  mPlane = ((plane % nd) + nd) % nd;
  updatePSFView();
}

void Views::setPickedPixel(int col, int row)
{
  mPickCol = col;
  mPickRow = row;
  updatePSFView();
}

void Views::setBlurredPicture(const PlanarImage& linear)
{
  auto img = pictureToVTK(linear, false);
  mParts->blurred.actor->SetInputData(img);
  mParts->blurred.actor->Modified();
  fitImage(mParts->blurred.renderer, img);
}

void Views::setBlurredTitle(const std::string& text)
{
  mParts->blurred.title->SetInput(text.c_str());
}

void Views::setStatusText(const std::string& text)
{
  mParts->status->SetInput(text.c_str());
}

void Views::update()
{
  Parts& P = *mParts;
  const SimulatorFrame& f = mSim.lastFrame();
  auto show = [](Parts::ImageView& v, vtkSmartPointer<vtkImageData> img) {
    v.actor->SetInputData(img);
    v.actor->Modified();
    fitImage(v.renderer, img);
  };
  show(P.original, pictureToVTK(f.originalSRGB, true));
  show(P.blurred, pictureToVTK(f.blurred, false));
  // Depth bands over the scene as the lens sees it: the distorted picture
  // where there is one (the depth is over its eye directions), else the
  // original.
  const LensModel& lens = *mSim.lens();
  const bool vergence = lens.depthAxis == DepthAxis::VergenceD;
  const bool distorted =
    f.distorted.width == f.depth.width && f.distorted.height == f.depth.height && f.distorted.channels >= 3;
  if (distorted)
  {
    // As 8-bit sRGB, like the original frame it stands for where there is
    // no lens map (by table: a pow per sample was most of this picture).
    P.encodedScene = f.distorted;
    encodeSrgb8InPlace(P.encodedScene.data.data(), P.encodedScene.data.size());
  }
  std::vector<double> shares;
  const auto overlay = pictureToVTK(
    depthBandOverlay(f.depth, distorted ? P.encodedScene : f.originalSRGB, lens.depths, vergence, &shares), true);
  P.bands.actor->SetInputData(overlay);
  P.bands.actor->Modified();
  const std::vector<std::string> labels = depthBandLabels(lens);
  std::vector<int> present;
  for (size_t b = 0; b < shares.size(); ++b)
    if (shares[b] > 0 && !labels[b].empty())
      present.push_back(static_cast<int>(b));
  std::vector<std::pair<std::string, int>> entries;
  for (int b : present)
  {
    std::ostringstream e;
    e << labels[b] << "  ";
    if (shares[b] < 0.001)
      e << "<0.1%"; // present, if only in a few pixels
    else
      e << std::fixed << std::setprecision(shares[b] < 0.1 ? 1 : 0) << 100 * shares[b] << "%";
    entries.emplace_back(e.str(), b);
  }
  // Set again only when an entry's text changes (the shares are rounded):
  // the legend lays out and rasterises its text anew when set.
  if (entries != P.legendShown)
  {
    vtkNew<vtkPlaneSource> swatch; // a filled square drawn in each entry's colour
    swatch->Update();
    P.legend->SetNumberOfEntries(static_cast<int>(entries.size()));
    for (size_t i = 0; i < entries.size(); ++i)
    {
      double rgb[3];
      depthBandColor(entries[i].second, static_cast<int>(shares.size()), rgb);
      P.legend->SetEntry(static_cast<int>(i), swatch->GetOutput(), entries[i].first.c_str(), rgb);
    }
    P.legendShown = std::move(entries);
  }
  P.legendEntries = std::max<int>(1, static_cast<int>(present.size()));
  layoutBands();
  updatePSFView();
}

void Views::layoutBands()
{
  Parts& P = *mParts;
  vtkImageData* img = P.bands.actor->GetInput();
  vtkRenderer* ren = P.bands.renderer;
  if (!img || !ren->GetRenderWindow())
    return;
  const int* size = ren->GetSize();
  if (size[0] <= 0 || size[1] <= 0)
    return;
  int dims[3];
  img->GetDimensions(dims);
  const BandsLayout L = bandsLayout(size[0], size[1], dims[0], dims[1], P.legendEntries);
  // The parallel camera puts the picture's centre at the image box's
  // centre, at the box's scale (y of the view runs down, the world's up).
  const double wpp = dims[1] / static_cast<double>(L.image.height());
  const double cx = (dims[0] - 1) / 2.0, cy = (dims[1] - 1) / 2.0;
  const double fx = cx + (size[0] / 2.0 - (L.image.x0 + L.image.x1) / 2.0) * wpp;
  const double fy = cy - (size[1] / 2.0 - (L.image.y0 + L.image.y1) / 2.0) * wpp;
  vtkCamera* cam = ren->GetActiveCamera();
  cam->ParallelProjectionOn();
  cam->SetFocalPoint(fx, fy, 0);
  cam->SetPosition(fx, fy, 1000);
  cam->SetViewUp(0, 1, 0);
  cam->SetParallelScale(size[1] / 2.0 * wpp);
  ren->ResetCameraClippingRange();
  P.legend->GetPositionCoordinate()->SetValue(L.legend.x0 / double(size[0]), 1 - L.legend.y1 / double(size[1]));
  P.legend->GetPosition2Coordinate()->SetValue(L.legend.width() / double(size[0]), L.legend.height() / double(size[1]));
}

void Views::updatePSFView()
{
  Parts& P = *mParts;
  auto grid = mSim.blurFilter()->GetPixelPSFGrid();
  if (!grid)
    return;
  const PixelPSFGrid& g = *grid;
  const SimulatorFrame& f = mSim.lastFrame();
  const LensModel& lens = *mSim.lens();
  const DisplayGeometry display = mSim.display();
  // The picked pixel (the centre until one is picked) and the grid
  // direction nearest to it, whose PSFs through all planes the row shows.
  int col = mPickCol, row = mPickRow;
  if (col < 0 || col >= f.depth.width || row < 0 || row >= f.depth.height)
  {
    col = f.depth.width / 2;
    row = f.depth.height / 2;
  }
  const float dist = f.depth.at(0, row, col);
  const auto nodes = interpolationNodes(g, display, col, row, dist);
  auto nearestIndex = [](const std::vector<double>& axis, double x) {
    size_t best = 0;
    for (size_t i = 1; i < axis.size(); ++i)
      if (std::abs(axis[i] - x) < std::abs(axis[best] - x))
        best = i;
    return best;
  };
  const double hDeg = std::atan(display.xTangent(col)) * 180 / M_PI, vDeg = std::atan(display.yTangent(row)) * 180 / M_PI;
  const size_t th = nearestIndex(g.hAnglesDeg, hDeg), tv = nearestIndex(g.vAnglesDeg, vDeg);
  const PlanarImage picked = interpolatedPSF(g, display, col, row, dist);
  // The detail pictures show the PSFs' centre where their energy is: three
  // RMS radii (of the widest shown) and a pixel, not the whole support.
  double widest = psfMoments(picked, 0).rmsRadius;
  for (size_t d = 0; d < g.nd(); ++d)
    widest = std::max(widest, psfMoments(g.psfs[g.nodeIndex(th, tv, d)], 0).rmsRadius);
  const int detailR = std::min(std::min(g.width, g.height) / 2, static_cast<int>(std::ceil(3 * widest)) + 1);
  auto crop = [&](const PlanarImage& p) {
    PlanarImage out(2 * detailR + 1, 2 * detailR + 1, p.channels);
    for (int c = 0; c < p.channels; ++c)
      for (int r = 0; r < out.height; ++r)
        for (int x = 0; x < out.width; ++x)
          out.at(c, r, x) = p.at(c, p.height / 2 - detailR + r, p.width / 2 - detailR + x);
    return out;
  };
  const PsfSlicesLayout L = psfSlicesLayout(static_cast<int>(g.nh()), static_cast<int>(g.nv()),
    static_cast<int>(g.nd()), g.width, g.height, 2 * detailR + 1);
  PlanarImage canvas;
  // A PSF drawn zoomed at (x0, y0): its luminance over its own peak, square
  // root (so that shape shows, not energy), in `tint`.
  auto draw = [&](const PlanarImage& psf, int x0, int y0, int zoom, const float tint[3]) {
    std::vector<float> lum(psf.planeSize(), 0.0f);
    for (int c = 0; c < psf.channels; ++c)
      for (size_t i = 0; i < lum.size(); ++i)
        lum[i] += psf.channel(c)[i] / psf.channels;
    const float peak = *std::max_element(lum.begin(), lum.end());
    for (int r = 0; r < psf.height * zoom; ++r)
      for (int c = 0; c < psf.width * zoom; ++c)
      {
        const float v = peak > 0 ? std::sqrt(std::max(0.0f, lum[static_cast<size_t>(r / zoom) * psf.width + c / zoom]) / peak) : 0;
        for (int k = 0; k < 3; ++k)
          canvas.at(k, y0 + r, x0 + c) = tint[k] * v;
      }
  };
  const float grey[3] = { 1, 1, 1 }, amber[3] = { 1, 0.8f, 0.35f }, cyan[3] = { 0.45f, 0.85f, 1 };
  // The scale bar: whole display pixels, about half a PSF wide.
  const int barPx = g.width >= 21 ? 10 : g.width >= 9 ? 5 : 1;
  if (P.psfBaseGrid != grid || P.psfBasePlane != mPlane || P.psfBaseDetail != detailR)
  {
    // The mosaic and the marks that stay while only the picked pixel moves
    // (the layout depends on the grid, the plane shown and the detail size).
    canvas.reshape(L.width, L.height, 3);
    std::fill(canvas.data.begin(), canvas.data.end(), 0.03f);
    for (size_t v = 0; v < g.nv(); ++v)
      for (size_t h = 0; h < g.nh(); ++h)
        draw(g.psfs[g.nodeIndex(h, v, static_cast<size_t>(mPlane))], L.columnX[h] - g.width * L.mosaicZoom / 2,
          L.rowY[v] - g.height * L.mosaicZoom / 2, L.mosaicZoom, grey);
    for (int r = L.scaleBar.y0; r < L.scaleBar.y1; ++r)
      for (int c = L.scaleBar.x0; c < L.scaleBar.x0 + barPx * L.mosaicZoom; ++c)
        for (int k = 0; k < 3; ++k)
          canvas.at(k, r, c) = 0.95f;
    // The frame of the picked PSF, so that its extent reads.
    for (int c = L.magnified.x0 - 1; c <= L.magnified.x1; ++c)
      for (int r : { L.magnified.y0 - 1, L.magnified.y1 })
        for (int k = 0; k < 3; ++k)
          canvas.at(k, r, c) = 0.35f;
    for (int r = L.magnified.y0 - 1; r <= L.magnified.y1; ++r)
      for (int c : { L.magnified.x0 - 1, L.magnified.x1 })
        for (int k = 0; k < 3; ++k)
          canvas.at(k, r, c) = 0.35f;
    P.psfBase = canvas;
    P.psfBaseGrid = grid;
    P.psfBasePlane = mPlane;
    P.psfBaseDetail = detailR;
  }
  else
    canvas = P.psfBase;
  // What the picked pixel chooses, on a copy of that: its direction's PSFs
  // through the planes and its own PSF.
  for (size_t d = 0; d < g.nd(); ++d)
    draw(crop(g.psfs[g.nodeIndex(th, tv, d)]), L.thumbs[d].x0, L.thumbs[d].y0, L.thumbZoom, amber);
  draw(crop(picked), L.magnified.x0, L.magnified.y0, L.magnifiedZoom, cyan);
  vtkSmartPointer<vtkImageData> img = pictureToVTK(canvas, true);
  P.psf.actor->SetInputData(img);
  fitImage(P.psf.renderer, img);

  // Text, placed at canvas pixels (world x = column, y = height - 1 - row),
  // on the kept actors in turn; every property is set each time, so that an
  // actor shows exactly what a new one would.
  size_t used = 0;
  auto nextLabel = [&]() -> vtkTextActor* {
    if (used == P.psfLabels.size())
    {
      P.psfLabels.push_back(vtkSmartPointer<vtkTextActor>::New());
      P.psf.renderer->AddViewProp(P.psfLabels.back());
    }
    return P.psfLabels[used++];
  };
  auto place = [&](vtkTextActor* t, const std::string& text, double x, double y, int size, int hj, int vj,
                 const double rgb[3], double angle) {
    t->SetInput(text.c_str());
    t->GetTextProperty()->SetFontSize(size);
    t->GetTextProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
    t->GetTextProperty()->SetJustification(hj);
    t->GetTextProperty()->SetVerticalJustification(vj);
    t->GetTextProperty()->SetOrientation(angle);
    t->GetPositionCoordinate()->SetCoordinateSystemToWorld();
    t->GetPositionCoordinate()->SetValue(x, L.height - 1 - y, 0.1);
  };
  auto label = [&](const std::string& text, double x, double y, int size, int hj, const double rgb[3],
                 double angle = 0) { place(nextLabel(), text, x, y, size, hj, VTK_TEXT_CENTERED, rgb, angle); };
  const double text[3] = { 0.92, 0.92, 0.85 }, dim[3] = { 0.7, 0.7, 0.65 };
  const bool vergence = lens.depthAxis == DepthAxis::VergenceD;
  auto planeName = [&](size_t d) {
    const double x = lens.depths[d];
    return distanceName(vergence ? (x > 0 ? 1 / x : INFINITY) : x, true);
  };
  auto degText = [](double a) {
    std::ostringstream s;
    s << std::setprecision(3) << a;
    return s.str();
  };
  for (size_t h = 0; h < g.nh(); ++h)
    label(degText(g.hAnglesDeg[h]), L.columnX[h], L.mosaic.y1 + 9, 11, VTK_TEXT_CENTERED, text);
  for (size_t v = 0; v < g.nv(); ++v)
    label(degText(g.vAnglesDeg[v]), L.mosaic.x0 - 6, L.rowY[v], 11, VTK_TEXT_RIGHT, text);
  label("horizontal angle (deg)", (L.mosaic.x0 + L.mosaic.x1) / 2.0, L.mosaic.y1 + 21, 11, VTK_TEXT_CENTERED, dim);
  label("vertical angle (deg)", 10, (L.mosaic.y0 + L.mosaic.y1) / 2.0, 11, VTK_TEXT_CENTERED, dim, 90);
  const double arcminPerPx = std::atan(2 * std::tan(display.fovHDeg * M_PI / 360) / display.width) * 180 / M_PI * 60;
  {
    std::ostringstream s;
    s << barPx << " px = " << std::setprecision(3) << barPx * arcminPerPx << " arcmin";
    label(s.str(), L.scaleBar.x0 + barPx * L.mosaicZoom + 8, (L.scaleBar.y0 + L.scaleBar.y1) / 2.0, 11, VTK_TEXT_LEFT,
      text);
  }
  label("each PSF on its own peak, square root: shape, not energy", L.mosaic.x0, L.scaleBar.y1 + 12, 10,
    VTK_TEXT_LEFT, dim);
  {
    std::ostringstream s;
    s << "direction (" << degText(g.hAnglesDeg[th]) << ", " << degText(g.vAnglesDeg[tv]) << ") deg through the planes";
    label(s.str(), L.thumbs.front().x0, L.thumbs.front().y0 - 9, 11, VTK_TEXT_LEFT, text);
  }
  for (size_t d = 0; d < g.nd(); ++d)
  {
    const std::string name = planeName(d);
    const size_t cut = name.find(" (");
    const double cx = (L.thumbs[d].x0 + L.thumbs[d].x1) / 2.0;
    label(name.substr(0, cut), cx, L.thumbs[d].y1 + 9, 10, VTK_TEXT_CENTERED, static_cast<int>(d) == mPlane ? text : dim);
    label(name.substr(cut + 2, name.size() - cut - 3), cx, L.thumbs[d].y1 + 21, 10, VTK_TEXT_CENTERED, dim);
  }
  // The picked pixel: where, how far, how wide, and from which nodes.
  const PSFMoments mom = psfMoments(picked, 0);
  std::ostringstream info;
  info << std::setprecision(3);
  info << "pixel (" << col << ", " << row << ") at " << (std::isfinite(dist) ? std::to_string(dist).substr(0, 5) + " m" : std::string("infinity"))
       << "\nRMS radius " << mom.rmsRadius << " px = " << mom.rmsRadius * arcminPerPx << " arcmin\nfrom the nodes (h, v deg; plane): weight";
  int zero = 0;
  for (const InterpolationNode& n : nodes)
  {
    if (n.weight <= 0)
    {
      ++zero;
      continue;
    }
    info << "\n  " << degText(g.hAnglesDeg[n.h]) << ", " << degText(g.vAnglesDeg[n.v]) << "; " << planeName(n.d) << ": "
         << std::fixed << std::setprecision(3) << n.weight << std::defaultfloat << std::setprecision(3);
  }
  if (zero)
    info << "\n  (" << zero << " of the 8 corners weigh 0)";
  mPsfPanelText = info.str();
  place(nextLabel(), mPsfPanelText, L.info.x0, L.info.y0, 10, VTK_TEXT_LEFT, VTK_TEXT_TOP, text, 0);
  {
    std::ostringstream s;
    s << "PSF at the picked pixel (shift+click), centre " << 2 * detailR + 1 << " px";
    label(s.str(), L.magnified.x0, L.magnified.y0 - 10, 11, VTK_TEXT_LEFT, text);
  }
  std::ostringstream t;
  t << "PSF slices: plane " << mPlane << ", " << planeName(static_cast<size_t>(mPlane)) << "; " << g.nh() << " x "
    << g.nv() << " directions (keys [ and ] change the plane)";
  P.psf.title->SetInput(t.str().c_str());
  P.psf.title->GetTextProperty()->SetFontSize(13);
  // Labels the last picture had beyond this one's.
  for (size_t i = used; i < P.psfLabels.size(); ++i)
    P.psf.renderer->RemoveViewProp(P.psfLabels[i]);
  P.psfLabels.resize(used);
}

PlanarImage Views::snapshot(vtkRenderer* view, int width, int height)
{
  // One off-screen window for every snapshot of these views (render writes
  // two, a sweep two per job): a new window is a new GL context, which
  // compiles its shaders again.
  if (!mParts->snapshotWindow)
  {
    mParts->snapshotWindow = vtkSmartPointer<vtkRenderWindow>::New();
    mParts->snapshotWindow->SetOffScreenRendering(1);
    mParts->snapshotWindow->SetMultiSamples(0);
  }
  vtkRenderWindow* win = mParts->snapshotWindow;
  win->SetSize(width, height);
  view->SetViewport(0, 0, 1, 1);
  win->AddRenderer(view);
  vtkImageActor* actor = nullptr;
  vtkPropCollection* props = view->GetViewProps();
  props->InitTraversal();
  for (vtkProp* p = props->GetNextProp(); p; p = props->GetNextProp())
    if (auto* a = vtkImageActor::SafeDownCast(p))
      actor = a;
  if (actor && actor->GetInput())
  {
    // The camera fit needs the viewport's aspect in this window, which a
    // render would compute; computing it directly saves that render.
    view->ComputeAspect();
    if (view == mParts->bands.renderer.Get())
      layoutBands();
    else
      fitImage(view, actor->GetInput());
  }
  win->Render();
  PlanarImage p = captureWindow(win);
  win->RemoveRenderer(view);
  return p;
}
} // namespace lenssim
