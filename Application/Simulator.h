#pragma once
// The simulator's VTK pipeline (paper figures 6 to 10): scene, its own render
// window, colour (vtkWindowToImageFilter) and z-buffer, vtkZBufferToDistance,
// the pixel PSFs and vtkDepthDependentConvolution. Each frame renders the
// scene with a clipping range set tight around it, captures colour and depth
// from the scene's own window, and blurs.
#include "DepthDependentConvolution.h"
#include "DistortionWarp.h"
#include "Scenes.h"

#include <vtkSmartPointer.h>

#include <memory>
#include <string>
#include <vector>

class vtkCamera;
class vtkDepthDependentConvolution;
class vtkRenderWindow;
class vtkRenderer;
class vtkWindowToImageFilter;
class vtkZBufferToDistance;

namespace lenssim
{
struct SimulatorOptions
{
  SceneOptions scene;
  std::string lens = "builtin:progressive";
  std::shared_ptr<const LensModel> lensModel; // when set, used instead of `lens`
  int width = 768, height = 768;
  double fovH = 60;
  bool fovGiven = false; // --fov-h given: it wins over the scene's or file camera's
  bool eyeGiven = false, lookGiven = false;
  double eye[3] = { 0, 0, 0 }, look[3] = { 0, 0, -1 };
  std::string method = "auto", mode = "gather";
  int rank = 8;
  double tolerance = 0; // adaptive (and auto with a tolerance)
  double eps = 1e-4;
  std::string psfScale = "local";
  bool offScreen = true;
  // Warp through the lens's deviation map (format version 2) before the
  // blur; off, or a lens without a map, gives the frame as before.
  bool distortion = true;
};

struct SimulatorFrame
{
  PlanarImage originalSRGB;  // as rendered, 8-bit sRGB values / 255
  PlanarImage original;      // linear light
  PlanarImage depth;         // metres along each ray, inf = background
  PlanarImage blurred;       // linear light
  // Through the lens, sharp (linear light; empty without distortion). With
  // distortion, `depth` is over eye directions too (what the blur used).
  PlanarImage distorted;
  WarpStats warp;
  BlurStats stats;
  double clippingRange[2] = { 0, 0 };
  // Each stage's time; pictures: the frame's pictures above made from the
  // pipeline's outputs; total: the whole frame, pictures included.
  double renderSeconds = 0, captureSeconds = 0, depthSeconds = 0, warpSeconds = 0, blurSeconds = 0,
         picturesSeconds = 0, totalSeconds = 0;
  double nearestM = 0, farthestM = 0; // of the geometry in this frame (finite depths)
};

class Simulator
{
public:
  Simulator(const SimulatorOptions& options, std::vector<std::string>* warnings);
  ~Simulator();

  // Renders, captures and blurs one frame with the current camera.
  const SimulatorFrame& renderFrame();
  const SimulatorFrame& lastFrame() const { return mFrame; }
  // Whether the camera changed since the last renderFrame (true before the
  // first): where it did not, lastFrame() is what renderFrame would give
  // (the view's first frame shows it instead of rendering it again).
  bool cameraChangedSinceLastFrame() const;

  vtkRenderWindow* sceneWindow() const;
  vtkRenderer* sceneRenderer() const;
  vtkCamera* camera() const;
  vtkDepthDependentConvolution* blurFilter() const;
  std::shared_ptr<const LensModel> lens() const { return mLens; }
  const SceneInfo& sceneInfo() const { return mScene; }
  const SimulatorOptions& options() const { return mOptions; }
  DisplayGeometry display() const { return { mOptions.width, mOptions.height, mOptions.fovH }; }
  // Pixels rendered beyond the picture on each side for the deviation (0
  // without distortion).
  int distortionMargin() const { return mMargin; }

private:
  SimulatorOptions mOptions;
  std::shared_ptr<const LensModel> mLens;
  SceneInfo mScene;
  SimulatorFrame mFrame;
  vtkMTimeType mFrameCamera = 0; // the camera's modification time at the last frame
  int mMargin = 0;
  struct Pipeline;
  std::unique_ptr<Pipeline> mP;
};
} // namespace lenssim
