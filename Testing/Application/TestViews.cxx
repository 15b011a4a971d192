// VTK regression tests of the four views on the built-in scenes, against
// baselines in Testing/Data/Baseline/ (see BaselineCompare.h).
#include "BaselineCompare.h"
#include "LensGenerator.h"
#include "ColorImage.h"
#include "LensSource.h"
#include "Views.h"
#include "vtkDepthDependentConvolution.h"

#include <vtkImageData.h>

#include <gtest/gtest.h>

#include <vtkCamera.h>

#include <fstream>
#include <unistd.h>

using namespace lenssim;

namespace
{
void checkScene(const std::string& scene, const std::string& lens)
{
  SimulatorOptions o;
  o.scene.scene = "builtin:" + scene;
  o.lens = "builtin:" + lens;
  o.width = o.height = 256;
  Simulator sim(o, nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  EXPECT_GT(f.farthestM, f.nearestM);
  Views views(sim);
  views.update();
  const std::string base = "view-" + scene + "-" + lens + "-";
  EXPECT_EQ(test::compareWithBaseline(views.snapshot(views.original(), 256, 256), base + "original"), "");
  EXPECT_EQ(test::compareWithBaseline(views.snapshot(views.blurred(), 256, 256), base + "blurred"), "");
  EXPECT_EQ(test::compareWithBaseline(views.snapshot(views.depthBands(), 256, 256), base + "depth-bands"), "");
  EXPECT_EQ(test::compareWithBaseline(views.snapshot(views.psfSlices(), 480, 320), base + "psf-slices"), "");
}
} // namespace

TEST(Views, OptometryThroughTheProgressiveLens)
{
  checkScene("optometry", "progressive");
}

TEST(Views, CubesThroughThePaperLens)
{
  checkScene("cubes", "paper");
}

TEST(Distortion, WithoutADeviationMapTheFrameIsAsBefore)
{
  // The paper lens has no deviation map: distortion on or off, the pipeline
  // is the one without a warp, and the frames are identical bit for bit.
  SimulatorOptions o;
  o.scene.scene = "builtin:cubes";
  o.lens = "builtin:paper";
  o.width = o.height = 96;
  Simulator on(o, nullptr);
  o.distortion = false;
  Simulator off(o, nullptr);
  const SimulatorFrame& a = on.renderFrame();
  const SimulatorFrame& b = off.renderFrame();
  EXPECT_EQ(on.distortionMargin(), 0);
  EXPECT_TRUE(a.distorted.data.empty());
  EXPECT_EQ(a.blurred.data, b.blurred.data);
  EXPECT_EQ(a.depth.data, b.depth.data);
  EXPECT_EQ(a.originalSRGB.data, b.originalSRGB.data);
}

TEST(Distortion, DistortedViewsMatchTheirBaselines)
{
  // The sharp picture through the progressive lens (distorted.png), sRGB.
  for (const char* scene : { "grid", "optometry" })
  {
    SimulatorOptions o;
    o.scene.scene = std::string("builtin:") + scene;
    o.lens = "builtin:progressive";
    o.width = o.height = 256;
    Simulator sim(o, nullptr);
    PlanarImage p = sim.renderFrame().distorted;
    for (float& v : p.data)
      v = static_cast<float>(linearToSrgb(v));
    EXPECT_EQ(test::compareWithBaseline(p, std::string("distorted-") + scene + "-progressive"), "") << scene;
  }
}

TEST(Distortion, TheGridBendsAsTheLensSays)
{
  // builtin:grid through the progressive lens: every distorted pixel must
  // show what the original shows in the object direction an independent
  // model of the same lens gives (the analytic surface, not the stored map),
  // and that differs measurably from no bending at all.
  SimulatorOptions o;
  o.scene.scene = "builtin:grid";
  o.lens = "builtin:progressive";
  o.width = o.height = 256;
  o.fovH = 50;
  Simulator sim(o, nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  ASSERT_GT(sim.distortionMargin(), 0);
  ASSERT_EQ(f.distorted.width, 256);
  LensGeneratorOptions g; // builtin:progressive's options
  const auto design = makeDesign(g);
  const LensDeviation lens(deviationOptions(g, *design, 550));
  const DisplayGeometry d = sim.display();
  const double p = d.pixelTangent();
  auto originalAt = [&](glm::dvec2 t) {
    const double u = t.x / p + d.width / 2.0 - 0.5, v = d.height / 2.0 - 0.5 - t.y / p;
    const int c = static_cast<int>(std::floor(u)), r = static_cast<int>(std::floor(v));
    if (c < 0 || r < 0 || c + 1 >= d.width || r + 1 >= d.height)
      return -1.0;
    const double fu = u - c, fv = v - r;
    auto O = [&](int rr, int cc) { return static_cast<double>(f.original.at(1, rr, cc)); };
    return (1 - fv) * ((1 - fu) * O(r, c) + fu * O(r, c + 1)) + fv * ((1 - fu) * O(r + 1, c) + fu * O(r + 1, c + 1));
  };
  double errLens = 0, errNone = 0;
  int n = 0;
  for (int r = 140; r < 250; r += 2) // the lower half: the near zone and its lateral cylinder
    for (int c = 8; c < 248; c += 2)
    {
      const glm::dvec2 t(d.xTangent(c), d.yTangent(r));
      const double want = originalAt(lens.objectTangents(t, f.depth.at(0, r, c)));
      const double none = originalAt(t);
      if (want < 0 || none < 0)
        continue;
      errLens += std::abs(f.distorted.at(1, r, c) - want);
      errNone += std::abs(f.distorted.at(1, r, c) - none);
      ++n;
    }
  ASSERT_GT(n, 5000);
  errLens /= n;
  errNone /= n;
  EXPECT_LT(errLens, 0.02);          // mean absolute difference of linear green
  EXPECT_GT(errNone, 4 * errLens);   // the bending is real, not noise
}

TEST(Views, BlurredDiffersFromOriginalWhereTheLensBlurs)
{
  SimulatorOptions o;
  o.scene.scene = "builtin:cubes";
  o.lens = "builtin:paper";
  o.width = o.height = 128;
  Simulator sim(o, nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  // The far cube (5 m, right of centre) is blurred by 5 D; the near one (1 m)
  // is seen with perfect vision.
  double farDiff = 0, nearDiff = 0;
  int farN = 0, nearN = 0;
  for (int r = 0; r < 128; ++r)
    for (int c = 0; c < 128; ++c)
    {
      const double d = f.depth.at(0, r, c);
      const double diff = std::abs(f.blurred.at(1, r, c) - f.original.at(1, r, c));
      if (d > 4.0 && d < 7.0)
        farDiff += diff, ++farN;
      else if (d < 1.2)
        nearDiff += diff, ++nearN;
    }
  ASSERT_GT(farN, 100);
  ASSERT_GT(nearN, 100);
  EXPECT_GT(farDiff / farN, 5 * nearDiff / nearN);
}

// A filter test that needs no rendering, against a baseline too: the test
// card through the paper lens.
TEST(FilterBaselines, TestCardThroughThePaperLens)
{
  const PlanarImage color = readColorImage(std::string(LENSSIM_SOURCE_DIR) + "/Data/Images/testcard.png");
  const PlanarImage depth = readDepthImage(std::string(LENSSIM_SOURCE_DIR) + "/Data/Images/testcard-depth.exr");
  auto toVTKFloat = [](const PlanarImage& p) {
    vtkNew<vtkImageData> img;
    img->SetDimensions(p.width, p.height, 1);
    img->AllocateScalars(VTK_FLOAT, p.channels);
    for (int j = 0; j < p.height; ++j)
      for (int i = 0; i < p.width; ++i)
        for (int k = 0; k < p.channels; ++k)
          img->SetScalarComponentFromFloat(i, j, 0, k, p.at(k, p.height - 1 - j, i));
    return vtkSmartPointer<vtkImageData>(img);
  };
  vtkNew<vtkDepthDependentConvolution> f;
  f->SetColorInputData(toVTKFloat(color));
  f->SetDepthInputData(toVTKFloat(depth));
  f->SetLens(std::make_shared<LensModel>(loadLens("builtin:paper", nullptr)));
  f->SetFieldOfViewH(20);
  f->Update();
  vtkImageData* out = f->GetOutput();
  PlanarImage picture(color.width, color.height, 3);
  for (int j = 0; j < color.height; ++j)
    for (int i = 0; i < color.width; ++i)
      for (int k = 0; k < 3; ++k)
        picture.at(k, color.height - 1 - j, i) = static_cast<float>(linearToSrgb(out->GetScalarComponentAsFloat(i, j, 0, k)));
  EXPECT_EQ(test::compareWithBaseline(picture, "filter-testcard-paper"), "");
}

namespace
{
// Resident memory of this process in MB (Linux).
double residentMB()
{
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1048576.0);
}
} // namespace

// The stress run: 1000 frames of the interactive pipeline with the camera
// moving, memory flat (no growth beyond 5% after the first 100 frames, which
// fill caches, spectra and driver pools). Under AddressSanitizer the
// quarantine grows memory by design, so there the leak check is the
// sanitizer's own at exit.
TEST(Stress, ThousandMovingFramesKeepMemoryFlat)
{
  SimulatorOptions o;
  o.scene.scene = "builtin:cubes";
  o.lens = "builtin:paper";
  o.width = 96;
  o.height = 72;
  Simulator sim(o, nullptr);
  Views views(sim);
  double after100 = 0;
  for (int i = 0; i < 1000; ++i)
  {
    sim.camera()->Yaw((i % 200) < 100 ? 0.2 : -0.2);
    sim.camera()->Pitch((i % 50) < 25 ? 0.05 : -0.05);
    sim.renderFrame();
    views.update();
    if (i == 99)
      after100 = residentMB();
  }
  const double end = residentMB();
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "memory " << after100 << " -> " << end << " MB (not judged under ASan)";
#else
  EXPECT_LT(end, after100 * 1.05) << after100 << " MB after 100 frames, " << end << " MB after 1000";
#endif
}
