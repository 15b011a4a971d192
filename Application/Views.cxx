#include "Views.h"

#include "ColorImage.h"
#include "DepthBuffer.h"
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
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace lenssim
{
vtkSmartPointer<vtkImageData> pictureToVTK(const PlanarImage& p, bool encoded)
{
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->SetDimensions(p.width, p.height, 1);
  img->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* d = static_cast<unsigned char*>(img->GetScalarPointer());
  for (int j = 0; j < p.height; ++j)
    for (int i = 0; i < p.width; ++i)
      for (int k = 0; k < 3; ++k)
      {
        double v = p.at(std::min(k, p.channels - 1), p.height - 1 - j, i);
        if (!encoded)
          v = linearToSrgb(v);
        *d++ = static_cast<unsigned char>(std::lround(std::clamp(v, 0.0, 1.0) * 255));
      }
  return img;
}

PlanarImage depthBandPicture(const PlanarImage& depth, const LensModel& lens)
{
  const bool vergence = lens.depthAxis == DepthAxis::VergenceD;
  const int bands = static_cast<int>(lens.nd()) + 1;
  PlanarImage out(depth.width, depth.height, 3);
  for (int r = 0; r < depth.height; ++r)
    for (int c = 0; c < depth.width; ++c)
    {
      double rgb[3];
      depthBandColor(depthBand(depth.at(0, r, c), lens.depths, vergence), bands, rgb);
      for (int k = 0; k < 3; ++k)
        out.at(k, r, c) = static_cast<float>(rgb[k]);
    }
  return out;
}

std::vector<std::string> depthBandLabels(const LensModel& lens)
{
  const bool vergence = lens.depthAxis == DepthAxis::VergenceD;
  std::vector<double> planes;
  for (double d : lens.depths)
    planes.push_back(vergence ? (d > 0 ? 1.0 / d : INFINITY) : d);
  std::sort(planes.begin(), planes.end());
  auto name = [&](double m) {
    std::ostringstream s;
    s << std::setprecision(3);
    if (std::isinf(m))
      s << "infinity";
    else
      s << m << " m";
    if (vergence)
      s << " (" << std::setprecision(3) << (std::isinf(m) ? 0.0 : 1.0 / m) << " D)";
    return s.str();
  };
  std::vector<std::string> labels;
  labels.push_back("nearer than " + name(planes.front()));
  for (size_t i = 1; i < planes.size(); ++i)
    labels.push_back(name(planes[i - 1]) + " to " + name(planes[i]));
  if (!std::isinf(planes.back()))
    labels.push_back("beyond " + name(planes.back()));
  else
    labels.push_back("(nothing lies beyond infinity)");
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
  // Legend: one coloured entry per band.
  const std::vector<std::string> labels = depthBandLabels(*sim.lens());
  P.legend->SetNumberOfEntries(static_cast<int>(labels.size()));
  vtkNew<vtkPlaneSource> swatch; // a filled square drawn in each entry's colour
  swatch->Update();
  for (size_t i = 0; i < labels.size(); ++i)
  {
    double rgb[3];
    depthBandColor(static_cast<int>(i), static_cast<int>(labels.size()), rgb);
    P.legend->SetEntry(static_cast<int>(i), swatch->GetOutput(), labels[i].c_str(), rgb);
  }
  P.legend->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  P.legend->GetPositionCoordinate()->SetValue(0.55, 0.02);
  P.legend->GetPosition2Coordinate()->SetValue(0.44, std::min(0.6, 0.06 * labels.size()));
  P.legend->UseBackgroundOn();
  P.legend->SetBackgroundColor(0, 0, 0);
  P.legend->SetBackgroundOpacity(0.7);
  P.legend->GetEntryTextProperty()->SetColor(1, 1, 1);
  P.bands.renderer->AddViewProp(P.legend);
  P.status->GetTextProperty()->SetFontSize(14);
  P.status->GetTextProperty()->SetColor(0.8, 1, 0.8);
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
  show(P.bands, pictureToVTK(depthBandPicture(f.depth, *mSim.lens()), false));
  updatePSFView();
}

void Views::updatePSFView()
{
  Parts& P = *mParts;
  auto grid = mSim.blurFilter()->GetPixelPSFGrid();
  if (!grid)
    return;
  const PixelPSFGrid& g = *grid;
  const SimulatorFrame& f = mSim.lastFrame();
  // Left: the plane's PSFs by angle. Right, top: a slice of the volume of
  // the central direction's PSFs over all planes (x across the PSF, one
  // row per plane), by vtkImageReslice. Right, bottom: the PSF at the
  // picked pixel.
  const PlanarImage mosaic = psfPlaneMosaic(g, static_cast<size_t>(mPlane));
  vtkNew<vtkImageData> volume;
  volume->SetDimensions(g.width, g.height, static_cast<int>(g.nd()));
  volume->AllocateScalars(VTK_FLOAT, 1);
  const size_t ch = g.nh() / 2, cv = g.nv() / 2;
  for (size_t d = 0; d < g.nd(); ++d)
  {
    const float* p = g.psf(g.nodeIndex(ch, cv, d), 0);
    const float peak = *std::max_element(p, p + static_cast<size_t>(g.width) * g.height);
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c)
        volume->SetScalarComponentFromFloat(c, g.height - 1 - r, static_cast<int>(d), 0,
          peak > 0 ? std::sqrt(p[static_cast<size_t>(r) * g.width + c] / peak) : 0.0f);
  }
  vtkNew<vtkImageReslice> reslice;
  reslice->SetInputData(volume);
  // The x-z plane through the PSF's centre row.
  const double axes[16] = { 1, 0, 0, 0, 0, 0, 1, static_cast<double>(g.height / 2), 0, 1, 0, 0, 0, 0, 0, 1 };
  vtkNew<vtkMatrix4x4> m;
  m->DeepCopy(axes);
  reslice->SetResliceAxes(m);
  reslice->SetOutputDimensionality(2);
  reslice->SetInterpolationModeToNearestNeighbor();
  reslice->Update();
  vtkImageData* sl = reslice->GetOutput();
  int sd[3];
  sl->GetDimensions(sd);
  // Magnified so that it reads next to the mosaic: each PSF column 3 px
  // wide, each plane a band about a third of the mosaic's height.
  const int zoom = 3;
  const int rowsPerPlane = std::max(2, mosaic.height / 3 / std::max<int>(1, static_cast<int>(g.nd())));
  PlanarImage slice(sd[0] * zoom, sd[1] * rowsPerPlane, 1);
  for (int j = 0; j < sd[1]; ++j)
    for (int i = 0; i < sd[0]; ++i)
      for (int k = 0; k < rowsPerPlane; ++k)
        for (int z = 0; z < zoom; ++z)
          slice.at(0, (sd[1] - 1 - j) * rowsPerPlane + k, i * zoom + z) = sl->GetScalarComponentAsFloat(i, j, 0, 0);
  int col = mPickCol, row = mPickRow;
  if (col < 0 || col >= f.depth.width || row < 0 || row >= f.depth.height)
  {
    col = f.depth.width / 2;
    row = f.depth.height / 2;
  }
  const PlanarImage pickedRaw = interpolatedPSF(g, mSim.display(), col, row, f.depth.at(0, row, col));
  PlanarImage picked(pickedRaw.width * zoom, pickedRaw.height * zoom, 1);
  for (int r = 0; r < picked.height; ++r)
    for (int c = 0; c < picked.width; ++c)
      picked.at(0, r, c) = pickedRaw.at(0, r / zoom, c / zoom);
  const float pk = *std::max_element(picked.data.begin(), picked.data.begin() + picked.planeSize());
  const int gap = 6;
  const int rightW = std::max(slice.width, picked.width);
  PlanarImage canvas(mosaic.width + gap + rightW, std::max(mosaic.height, slice.height + gap + picked.height), 3);
  std::fill(canvas.data.begin(), canvas.data.end(), 0.03f);
  for (int r = 0; r < mosaic.height; ++r)
    for (int c = 0; c < mosaic.width; ++c)
      for (int k = 0; k < 3; ++k)
        canvas.at(k, r, c) = mosaic.at(0, r, c);
  for (int r = 0; r < slice.height; ++r)
    for (int c = 0; c < slice.width; ++c)
    {
      canvas.at(0, r, mosaic.width + gap + c) = slice.at(0, r, c);
      canvas.at(1, r, mosaic.width + gap + c) = 0.8f * slice.at(0, r, c);
      canvas.at(2, r, mosaic.width + gap + c) = 0.3f * slice.at(0, r, c);
    }
  for (int r = 0; r < picked.height; ++r)
    for (int c = 0; c < picked.width; ++c)
    {
      const float v = pk > 0 ? std::sqrt(picked.at(0, r, c) / pk) : 0.0f;
      canvas.at(0, slice.height + gap + r, mosaic.width + gap + c) = 0.3f * v;
      canvas.at(1, slice.height + gap + r, mosaic.width + gap + c) = 0.8f * v;
      canvas.at(2, slice.height + gap + r, mosaic.width + gap + c) = v;
    }
  vtkSmartPointer<vtkImageData> img = pictureToVTK(canvas, true);
  P.psf.actor->SetInputData(img);
  fitImage(P.psf.renderer, img);
  const LensModel& lens = *mSim.lens();
  std::ostringstream t;
  t << "PSF slices: plane " << mPlane << " (" << lens.depths[mPlane]
    << (lens.depthAxis == DepthAxis::VergenceD ? " D" : " m") << "), " << g.nh() << " x " << g.nv()
    << " directions; right: centre PSF through all planes; below: PSF at pixel (" << col << ", " << row << ")";
  P.psf.title->SetInput(t.str().c_str());
  P.psf.title->GetTextProperty()->SetFontSize(12);
}

PlanarImage Views::snapshot(vtkRenderer* view, int width, int height)
{
  vtkNew<vtkRenderWindow> win;
  win->SetOffScreenRendering(1);
  win->SetSize(width, height);
  win->SetMultiSamples(0);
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
    fitImage(view, actor->GetInput());
  }
  win->Render();
  PlanarImage p = captureWindow(win);
  win->RemoveRenderer(view);
  return p;
}
} // namespace lenssim
