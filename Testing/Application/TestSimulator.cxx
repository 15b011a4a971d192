// The simulator's frames through the blur engine: on every built-in scene
// (real depth layouts, occlusion edges, textures) the adaptive method stays
// within the bound it states against the blur of the uncropped PSFs.
#include "BaselineCompare.h"
#include "DepthDependentConvolution.h"
#include "PixelPSF.h"
#include "Scenes.h"
#include "Simulator.h"
#include "ColorImage.h"
#include "vtkDepthDependentConvolution.h"

#include <gtest/gtest.h>

#include <vtkCamera.h>
#include <vtkImageData.h>
#include <vtkNew.h>

#include <cmath>
#include <cstring>
#include <sstream>

using namespace lenssim;

namespace
{
double maxAbs(const PlanarImage& img)
{
  double m = 0;
  for (float v : img.data)
    m = std::max(m, static_cast<double>(std::abs(v)));
  return m;
}

std::vector<std::string> builtinScenes()
{
  std::vector<std::string> names;
  std::istringstream list(builtinSceneList());
  std::string name;
  while (std::getline(list, name, ','))
  {
    name.erase(0, name.find_first_not_of(' '));
    names.push_back("builtin:" + name);
  }
  return names;
}
} // namespace

TEST(Simulator, AdaptiveStaysWithinItsBoundOnEveryBuiltinScene)
{
  const std::vector<std::string> scenes = builtinScenes();
  ASSERT_GE(scenes.size(), 4u) << builtinSceneList();
  bool approximated = false, onAxes = false, flatAxes = false;
  for (const std::string& scene : scenes)
  {
    SimulatorOptions so;
    so.scene.scene = scene;
    so.distortion = false; // colour and depth over the same directions
    so.width = 192;
    so.height = 144;
    so.fovH = 24; // 7.5 arcmin pixels: the progressive's blur spans several
    Simulator sim(so, nullptr);
    const SimulatorFrame& f = sim.renderFrame();
    const DisplayGeometry d = sim.display();
    const auto uncropped = std::make_shared<PixelPSFGrid>(makePixelPSFs(*sim.lens(), d, { 0.0, PSFScale::Local }));
    for (BlurMode mode : { BlurMode::Gather, BlurMode::Scatter })
    {
      BlurOptions exact;
      exact.method = BlurMethod::Direct;
      exact.mode = mode;
      const PlanarImage ref = DepthDependentConvolution(uncropped, d, exact).apply(f.original, f.depth);
      for (double T : { 1e-3, 1e-2 })
      {
        const auto grid =
          std::make_shared<PixelPSFGrid>(makePixelPSFs(*sim.lens(), d, { psfEpsForTolerance(T), PSFScale::Local }));
        BlurOptions o;
        o.mode = mode;
        o.tolerance = T; // auto with a tolerance: adaptive
        BlurStats s;
        const PlanarImage out = DepthDependentConvolution(grid, d, o).apply(f.original, f.depth, &s);
        ASSERT_EQ(s.method, BlurMethod::Adaptive);
        double err = 0;
        for (size_t i = 0; i < out.data.size(); ++i)
          err = std::max(err, static_cast<double>(std::abs(out.data[i] - ref.data[i])));
        err /= maxAbs(f.original);
        EXPECT_LE(err, s.adaptiveErrorBound) << scene << " " << blurModeName(mode) << " T " << T;
        EXPECT_LE(s.adaptiveErrorBound, T) << scene << " " << blurModeName(mode);
        approximated = approximated || s.adaptiveTransformShare < 0.9;
        onAxes = onAxes || s.adaptiveAxesTiles > 0;
        flatAxes = flatAxes || s.adaptiveFlatAxes > 0;
      }
    }
  }
  EXPECT_TRUE(approximated) << "no scene ran on fewer terms than nodes: the bounds were never put to the test";
  EXPECT_TRUE(onAxes) << "no tile ran on its colour axes: their bound was never put to the test on a scene";
  EXPECT_TRUE(flatAxes) << "no colour axis was flat: its bound was never put to the test on a scene";
}

TEST(Simulator, TheFramesLinearOriginalIsItsSRGBDecoded)
{
  // The simulator decodes the frame by a table of the 256 codes, rows on
  // every core (vtkSrgbImageToPictures); each value must be the one
  // decodeSrgbInPlace gives the whole picture at once, to the bit (a frame
  // of many rows a thread: 400 x 300 x 3 samples).
  SimulatorOptions so;
  so.scene.scene = "builtin:optometry";
  so.lens = "builtin:paper";
  so.width = 400;
  so.height = 300;
  Simulator sim(so, nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  ASSERT_GT(f.originalSRGB.data.size(), size_t(1) << 17);
  std::vector<float> expected = f.originalSRGB.data;
  decodeSrgbInPlace(expected.data(), expected.size());
  ASSERT_EQ(f.original.data.size(), expected.size());
  EXPECT_EQ(std::memcmp(f.original.data.data(), expected.data(), expected.size() * sizeof(float)), 0);
}

// The view shows the simulator's last frame again instead of rendering it
// where the camera has not changed since (its first frame): the simulator
// must tell every change of the camera, and not count the clipping range it
// sets itself.
TEST(Simulator, TellsWhetherTheCameraChangedSinceTheLastFrame)
{
  SimulatorOptions so;
  so.scene.scene = "builtin:cubes";
  so.lens = "builtin:eye";
  so.width = so.height = 64;
  Simulator sim(so, nullptr);
  EXPECT_TRUE(sim.cameraChangedSinceLastFrame()); // no frame yet
  sim.renderFrame();
  EXPECT_FALSE(sim.cameraChangedSinceLastFrame());
  sim.camera()->Yaw(0.25); // the view's head turn
  EXPECT_TRUE(sim.cameraChangedSinceLastFrame());
  sim.renderFrame();
  EXPECT_FALSE(sim.cameraChangedSinceLastFrame());
  double p[3];
  sim.camera()->GetPosition(p);
  sim.camera()->SetPosition(p[0] + 0.031, p[1], p[2]); // stereo's right eye
  EXPECT_TRUE(sim.cameraChangedSinceLastFrame());
}

TEST(Simulator, ADistortedFramesPicturesAreThePipelinesValues)
{
  // With distortion the blur takes the warp's pictures (BlurPicture) and the
  // frame's pictures come from the filters' own: the frame must hold what
  // the VTK pipeline gives, to the bit. The blur filter fed the frame's
  // distorted picture and depth through VTK arrays gives its blurred
  // picture; its original is its sRGB decoded (here with a margin cropped);
  // the frame's time counts its pictures.
  SimulatorOptions so;
  so.scene.scene = "builtin:optometry";
  so.lens = "builtin:progressive";
  so.width = 160;
  so.height = 120;
  for (const std::string method : { "fft", "adaptive" })
  {
    so.method = method;
    so.tolerance = method == "adaptive" ? 1e-3 : 0.0;
    // The first frame: adaptive's later frames take bases kept from earlier
    // ones (ConvolutionMethods.h), which a fresh filter lacks.
    Simulator sim(so, nullptr);
    ASSERT_GT(sim.distortionMargin(), 0);
    const SimulatorFrame& f = sim.renderFrame();
    ASSERT_EQ(f.distorted.width, 160);
    ASSERT_EQ(f.depth.width, 160);
    ASSERT_EQ(f.blurred.width, 160);
    ASSERT_EQ(f.blurred.height, 120);

    vtkNew<vtkDepthDependentConvolution> blur;
    vtkDepthDependentConvolution* used = sim.blurFilter();
    blur->SetColorInputData(test::toVTKFloat(f.distorted));
    blur->SetDepthInputData(test::toVTKFloat(f.depth));
    blur->SetLens(used->GetLens());
    blur->SetFieldOfViewH(used->GetFieldOfViewH());
    blur->SetMethod(used->GetMethod());
    blur->SetMode(used->GetMode());
    blur->SetTolerance(used->GetTolerance());
    blur->SetEnergyThreshold(used->GetEnergyThreshold());
    blur->SetPSFScale(used->GetPSFScale());
    blur->OutputLinearFloatOn();
    blur->Update();
    vtkImageData* out = blur->GetOutput();
    for (int j = 0; j < 120; ++j)
      for (int i = 0; i < 160; ++i)
        for (int k = 0; k < 3; ++k)
          ASSERT_EQ(out->GetScalarComponentAsFloat(i, j, 0, k), f.blurred.at(k, 119 - j, i))
            << method << " at " << i << ", " << j;
    EXPECT_EQ(f.stats.method, method == "fft" ? BlurMethod::FFT : BlurMethod::Adaptive);

    std::vector<float> expected = f.originalSRGB.data;
    decodeSrgbInPlace(expected.data(), expected.size());
    ASSERT_EQ(f.original.data.size(), expected.size());
    EXPECT_EQ(std::memcmp(f.original.data.data(), expected.data(), expected.size() * sizeof(float)), 0);
    EXPECT_EQ(f.originalSRGB.width, 160);

    // The nearest and farthest finite depths (taken in blocks on every core).
    double nearest = INFINITY, farthest = 0;
    for (float d : f.depth.data)
      if (std::isfinite(d))
      {
        nearest = std::min(nearest, static_cast<double>(d));
        farthest = std::max(farthest, static_cast<double>(d));
      }
    EXPECT_EQ(f.nearestM, nearest);
    EXPECT_EQ(f.farthestM, farthest);
    EXPECT_LT(f.nearestM, 0.5); // the reading card at 40 cm
    EXPECT_GT(f.farthestM, 4.0); // the chart at 5 m

    EXPECT_GT(f.picturesSeconds, 0.0);
    EXPECT_GE(f.totalSeconds,
      f.renderSeconds + f.captureSeconds + f.depthSeconds + f.warpSeconds + f.blurSeconds + f.picturesSeconds);
  }
}
