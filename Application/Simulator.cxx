#include "Simulator.h"

#include "ColorImage.h"
#include "LensError.h"
#include "LensSource.h"
#include "vtkDepthDependentConvolution.h"
#include "vtkDistortionWarp.h"
#include "WindowCapture.h"
#include "vtkZBufferToDistance.h"

#include <vtkCamera.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSMPTools.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

namespace lenssim
{
namespace
{
double since(std::chrono::steady_clock::time_point t)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
} // namespace

struct Simulator::Pipeline
{
  vtkNew<vtkRenderWindow> window;
  vtkNew<vtkRenderer> renderer;
  vtkNew<vtkWindowToImageFilter> color;
  vtkNew<vtkWindowToImageFilter> zbuffer;
  vtkNew<vtkZBufferToDistance> distance;
  vtkNew<vtkDistortionWarp> warp;
  vtkNew<vtkDepthDependentConvolution> blur;
};

Simulator::Simulator(const SimulatorOptions& o, std::vector<std::string>* warnings)
  : mOptions(o), mP(std::make_unique<Pipeline>())
{
  if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192)
    throw LensError("--size " + std::to_string(o.width) + "x" + std::to_string(o.height) +
      ": expected 16 to 8192 pixels a side");
  if (!(o.fovH > 1 && o.fovH < 170))
    throw LensError("--fov-h " + messageNumber(o.fovH) + ": expected more than 1 and less than 170 degrees");
  mLens = o.lensModel ? o.lensModel : std::make_shared<const LensModel>(loadLens(o.lens, warnings));
  Pipeline& P = *mP;
  // The scene first: it may bring its own field of view (a scene file's
  // camera, a model's file camera), which the margin below depends on.
  P.window->AddRenderer(P.renderer);
  mScene = buildScene(o.scene, P.renderer, P.window);
  if (warnings)
    for (const auto& imp : mScene.imports)
    {
      for (const auto& w : imp.texturesMissing)
        warnings->push_back(imp.file + ": " + w + "; the material's colour is used");
      for (const auto& w : imp.warnings)
        warnings->push_back(imp.file + ": " + w);
    }
  if (!o.fovGiven && mScene.fovHDeg > 0)
    mOptions.fovH = mScene.fovHDeg;
  // With distortion the scene is rendered over a wider field at the same
  // pixel pitch (a margin of whole pixels each side), so that every eye
  // direction finds its object and the original is an exact crop.
  if (o.distortion && mLens->deviation)
    mMargin = vtkDistortionWarp::MarginFor(*mLens, o.width, o.height, mOptions.fovH);
  const DisplayGeometry rendered = marginGeometry(display(), mMargin);
  P.window->SetOffScreenRendering(o.offScreen ? 1 : 0);
  P.window->SetSize(rendered.width, rendered.height);
  P.window->SetMultiSamples(0); // the z-buffer must be the scene's own depth
  vtkCamera* cam = P.renderer->GetActiveCamera();
  const double* eye = o.eyeGiven ? o.eye : mScene.eye;
  const double* look = o.lookGiven ? o.look : mScene.look;
  if (std::hypot(look[0] - eye[0], look[1] - eye[1], look[2] - eye[2]) < 1e-9)
    throw LensError("--eye and --look are the same point");
  cam->SetPosition(eye[0], eye[1], eye[2]);
  cam->SetFocalPoint(look[0], look[1], look[2]);
  // A file camera brings its own up; explicit --eye/--look keep +y.
  if (o.eyeGiven || o.lookGiven)
    cam->SetViewUp(0, 1, 0);
  else
    cam->SetViewUp(mScene.viewUp);
  cam->OrthogonalizeViewUp();
  cam->SetUseHorizontalViewAngle(1);
  cam->SetViewAngle(mMargin > 0 ? rendered.fovHDeg : mOptions.fovH);

  P.color->SetInput(P.window);
  P.color->SetInputBufferTypeToRGB();
  P.color->ReadFrontBufferOff();
  P.color->ShouldRerenderOff();
  P.zbuffer->SetInput(P.window);
  P.zbuffer->SetInputBufferTypeToZBuffer();
  P.zbuffer->ReadFrontBufferOff();
  P.zbuffer->ShouldRerenderOff();
  P.distance->SetInputConnection(P.zbuffer->GetOutputPort());
  P.distance->SetCamera(cam);
  if (mMargin > 0)
  {
    P.warp->SetColorInputConnection(P.color->GetOutputPort());
    P.warp->SetDepthInputConnection(P.distance->GetOutputPort());
    P.warp->SetLens(mLens);
    P.warp->SetInputFieldOfViewH(rendered.fovHDeg);
    P.warp->SetOutputFieldOfViewH(mOptions.fovH);
    P.warp->SetOutputSize(o.width, o.height);
    P.blur->SetColorInputConnection(P.warp->GetColorOutputPort());
    P.blur->SetDepthInputConnection(P.warp->GetDepthOutputPort());
  }
  else
  {
    P.blur->SetColorInputConnection(P.color->GetOutputPort());
    P.blur->SetDepthInputConnection(P.distance->GetOutputPort());
  }
  P.blur->SetLens(mLens);
  P.blur->SetFieldOfViewH(mOptions.fovH);
  P.blur->SetMethod(static_cast<int>(parseBlurMethod(o.method)));
  P.blur->SetMode(static_cast<int>(parseBlurMode(o.mode)));
  P.blur->SetRank(o.rank);
  P.blur->SetTolerance(o.tolerance);
  P.blur->SetEnergyThreshold(o.eps);
  P.blur->SetPSFScale(o.psfScale == "uniform" ? 1 : 0);
  P.blur->OutputLinearFloatOn();
}

Simulator::~Simulator() = default;

vtkRenderWindow* Simulator::sceneWindow() const
{
  return mP->window;
}
vtkRenderer* Simulator::sceneRenderer() const
{
  return mP->renderer;
}
vtkCamera* Simulator::camera() const
{
  return mP->renderer->GetActiveCamera();
}
vtkDepthDependentConvolution* Simulator::blurFilter() const
{
  return mP->blur;
}

const SimulatorFrame& Simulator::renderFrame()
{
  Pipeline& P = *mP;
  const auto t0 = std::chrono::steady_clock::now();
  // A clipping range tight around the scene: depth resolution falls as z^2.
  P.renderer->ResetCameraClippingRange();
  vtkCamera* cam = camera();
  double range[2];
  cam->GetClippingRange(range);
  range[0] = std::max(range[0] * 0.98, 1e-3);
  range[1] *= 1.02;
  cam->SetClippingRange(range);
  P.window->Render();
  mFrame.renderSeconds = since(t0);
  mFrame.clippingRange[0] = range[0];
  mFrame.clippingRange[1] = range[1];

  auto t1 = std::chrono::steady_clock::now();
  P.color->Modified();
  P.zbuffer->Modified();
  P.color->Update();
  P.zbuffer->Update();
  mFrame.captureSeconds = since(t1);
  t1 = std::chrono::steady_clock::now();
  P.distance->Update();
  mFrame.depthSeconds = since(t1);
  t1 = std::chrono::steady_clock::now();
  if (mMargin > 0)
  {
    P.warp->Update();
    mFrame.warp = P.warp->GetLastStats();
  }
  mFrame.warpSeconds = since(t1);
  t1 = std::chrono::steady_clock::now();
  // With distortion the blur takes the warp's pictures as they are: through
  // VTK's interleaved, bottom-up arrays between them (written by the warp,
  // read back by the blur, its output written and read back again below)
  // they were a tenth of the blur stage of render's pan at 512 x 512.
  if (mMargin > 0)
    P.blur->BlurPicture(P.warp->GetColorOutputPicture(), P.warp->GetDepthOutputPicture());
  else
    P.blur->Update();
  mFrame.blurSeconds = since(t1);
  mFrame.stats = P.blur->GetLastStats();

  // The frame's pictures refill last frame's (fresh ones cost a page fault
  // per 4 KB: a tenth of a view's frame), and count in the frame's time.
  t1 = std::chrono::steady_clock::now();
  vtkSrgbImageToPictures(P.color->GetOutput(), mMargin, mFrame.originalSRGB, mFrame.original);
  if (mMargin > 0)
  {
    mFrame.distorted = P.warp->GetColorOutputPicture();
    mFrame.depth = P.warp->GetDepthOutputPicture();
  }
  else
  {
    mFrame.distorted = PlanarImage();
    vtkImageToPicture(P.distance->GetOutput(), 1.0, mFrame.depth);
  }
  mFrame.blurred = P.blur->GetOutputPicture();
  // The nearest and farthest finite depths, in blocks on every core, each
  // without a branch (in vectors): one loop over the frame's depths that
  // branched per sample was 2.7 ms of a 1024 x 1024 frame. The same values:
  // minima and maxima of floats.
  {
    const float* d = mFrame.depth.data.data();
    const size_t n = mFrame.depth.data.size(), block = size_t(1) << 15, blocks = (n + block - 1) / block;
    std::vector<float> lo(blocks, INFINITY), hi(blocks, 0.0f);
    vtkSMPTools::For(vtkIdType(0), static_cast<vtkIdType>(blocks), [&](vtkIdType b0, vtkIdType b1) {
      for (vtkIdType b = b0; b < b1; ++b)
      {
        float l = INFINITY, h = 0.0f;
        for (size_t i = static_cast<size_t>(b) * block, e = std::min(n, i + block); i < e; ++i)
        {
          const float v = d[i];
          const bool finite = std::fabs(v) < INFINITY; // NaN: false
          l = finite && v < l ? v : l;
          h = finite && v > h ? v : h;
        }
        lo[static_cast<size_t>(b)] = l;
        hi[static_cast<size_t>(b)] = h;
      }
    });
    mFrame.nearestM = std::numeric_limits<double>::infinity();
    mFrame.farthestM = 0;
    for (size_t b = 0; b < blocks; ++b)
    {
      mFrame.nearestM = std::min(mFrame.nearestM, static_cast<double>(lo[b]));
      mFrame.farthestM = std::max(mFrame.farthestM, static_cast<double>(hi[b]));
    }
  }
  mFrame.picturesSeconds = since(t1);
  mFrame.totalSeconds = since(t0);
  if (!std::isfinite(mFrame.nearestM))
    throw LensError("the scene has nothing visible from this viewpoint (check --eye and --look)");
  // After this frame's own clipping range, which does not count as a change.
  mFrameCamera = cam->GetMTime();
  return mFrame;
}

bool Simulator::cameraChangedSinceLastFrame() const
{
  return mFrameCamera == 0 || camera()->GetMTime() > mFrameCamera;
}
} // namespace lenssim
