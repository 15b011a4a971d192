// VTK regression tests of the four views on the built-in scenes, against
// baselines in Testing/Data/Baseline/ (see BaselineCompare.h).
#include "BaselineCompare.h"
#include "Distortion.h"
#include "LensGenerator.h"
#include "TestLenses.h"
#include "ColorImage.h"
#include "LensSource.h"
#include "Views.h"
#include "HeadPath.h"
#include "CommandRender.h"
#include "PowerMaps.h"
#include "DepthBuffer.h"
#include "PSFMosaic.h"
#include "vtkDepthDependentConvolution.h"
#include "WindowCapture.h"

#include <vtkAppendPolyData.h>
#include <vtkDataArray.h>
#include <vtkPointData.h>
#include <vtkImageData.h>
#include <vtkRegularPolygonSource.h>
#include <vtkXMLPolyDataWriter.h>

#include <gtest/gtest.h>

#include <vtkCamera.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <tuple>
#include <vtkCoordinate.h>
#include <vtkLegendBoxActor.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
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

namespace
{
// Centroids (column, row) of the bright blobs of a picture's green channel
// (4-connected pixels above `threshold`, weighted by their excess over the
// background), blobs of 6 to 2000 pixels.
std::vector<glm::dvec2> blobCentroids(const PlanarImage& p, double threshold, double background)
{
  std::vector<glm::dvec2> out;
  std::vector<char> seen(p.planeSize(), 0);
  std::vector<int> stack;
  for (int r0 = 0; r0 < p.height; ++r0)
    for (int c0 = 0; c0 < p.width; ++c0)
    {
      const size_t i0 = static_cast<size_t>(r0) * p.width + c0;
      if (seen[i0] || p.at(1, r0, c0) <= threshold)
        continue;
      double m = 0, mx = 0, my = 0;
      int n = 0;
      bool edge = false;
      stack.assign(1, static_cast<int>(i0));
      seen[i0] = 1;
      while (!stack.empty())
      {
        const int i = stack.back();
        stack.pop_back();
        const int r = i / p.width, c = i % p.width;
        const double w = p.at(1, r, c) - background;
        m += w;
        mx += w * c;
        my += w * r;
        ++n;
        edge = edge || r == 0 || c == 0 || r == p.height - 1 || c == p.width - 1;
        const int nb[4][2] = { { r - 1, c }, { r + 1, c }, { r, c - 1 }, { r, c + 1 } };
        for (const auto& q : nb)
        {
          if (q[0] < 0 || q[1] < 0 || q[0] >= p.height || q[1] >= p.width)
            continue;
          const size_t j = static_cast<size_t>(q[0]) * p.width + q[1];
          if (!seen[j] && p.at(1, q[0], q[1]) > threshold)
          {
            seen[j] = 1;
            stack.push_back(static_cast<int>(j));
          }
        }
      }
      if (!edge && n >= 6 && n <= 5000)
        out.push_back({ mx / m, my / m });
    }
  return out;
}

// A wall of white discs (radius 2.5 cm, 12 cm apart: rows and columns of
// features along straight lines) 1.2 m ahead, as a model file, seen through
// builtin:progressive at 1024 x 1024 over 80 degrees.
SimulatorOptions discWall(const test::TempDir& dir)
{
  vtkNew<vtkAppendPolyData> discs;
  for (double y = -1.0; y <= 0.45; y += 0.12)
    for (double x = -1.4; x <= 1.4; x += 0.12)
    {
      vtkNew<vtkRegularPolygonSource> d;
      d->SetNumberOfSides(32);
      d->SetRadius(0.025);
      d->SetCenter(x, y, 0);
      d->SetNormal(0, 0, 1);
      d->Update();
      discs->AddInputData(d->GetOutput());
    }
  discs->Update();
  vtkNew<vtkXMLPolyDataWriter> w;
  w->SetInputData(discs->GetOutput());
  w->SetFileName(dir.str("discs.vtp").c_str());
  w->Write();
  SimulatorOptions o;
  o.scene.scene = dir.str("discs.vtp");
  o.scene.distanceM = 1.2;
  o.lens = "builtin:progressive";
  o.width = o.height = 1024;
  o.fovH = 80;
  return o;
}

const glm::dvec2* nearest(const std::vector<glm::dvec2>& v, glm::dvec2 q, double within)
{
  const glm::dvec2* best = nullptr;
  double bd = within;
  for (const auto& p : v)
    if (glm::length(p - q) < bd)
      bd = glm::length(p - q), best = &p;
  return best;
}
} // namespace

TEST(Distortion, StraightRowsBendWhereTheMapSays)
{
  // The disc wall's rows are straight lines in the original; through the
  // progressive lens each disc appears where the deviation map sends its
  // object direction (measured in the original), within 0.6 px (measured
  // 0.47 px at worst over 208 discs, against shifts of up to 15 px), and the
  // rows visibly bend in the lower periphery (a disc several pixels off the
  // straight row).
  test::TempDir dir;
  Simulator sim(discWall(dir), nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  const SampledDeviation lens(*sim.lens()->deviation, 0);
  const DisplayGeometry g = sim.display();
  const double p = g.pixelTangent();
  auto toT = [&](glm::dvec2 px) { return glm::dvec2((px.x + 0.5 - g.width / 2.0) * p, (g.height / 2.0 - (px.y + 0.5)) * p); };
  auto toPx = [&](glm::dvec2 t) { return glm::dvec2(t.x / p + g.width / 2.0 - 0.5, g.height / 2.0 - 0.5 - t.y / p); };
  const auto original = blobCentroids(f.original, 0.3, 0.0), distorted = blobCentroids(f.distorted, 0.3, 0.0);
  ASSERT_GT(original.size(), 200u);
  int matched = 0;
  double worst = 0, bend = 0;
  for (const glm::dvec2& q : original)
  {
    const glm::dvec2 o = toT(q);
    const double d = 1.2 * std::sqrt(1 + o.x * o.x + o.y * o.y);
    glm::dvec2 t;
    ASSERT_TRUE(lens.eyeTangents(o, t));
    for (int k = 0; k < 6; ++k)
      t -= lens.magnification(t) * (lens.objectTangents(t, d) - o);
    const glm::dvec2 predicted = toPx(t);
    const glm::dvec2* seen = nearest(distorted, predicted, 3.0);
    if (!seen || predicted.x < 20 || predicted.y < 20 || predicted.x > g.width - 20 || predicted.y > g.height - 20)
      continue;
    ++matched;
    worst = std::max(worst, glm::length(*seen - predicted));
    bend = std::max(bend, std::abs(seen->y - q.y)); // how far the lens moved it off its straight row
  }
  EXPECT_GT(matched, 150);
  EXPECT_LT(worst, 0.6);
  EXPECT_GT(bend, 5.0);
  std::cout << "rows: " << matched << " discs within " << worst << " px of the map; the largest shift off a row "
            << bend << " px\n";
}

TEST(Distortion, SwimOfARenderedHeadTurnMatchesTheMap)
{
  // A wall of small white discs 1.2 m ahead (a model file, rendered by
  // VTK), a head yaw of 10 degrees about the eye's centre of rotation,
  // through builtin:progressive. Each disc is located in the frames before
  // and after the turn, through the lens (distorted) and with the bare eye
  // (the original). Its motion in excess of the bare eye's must match what
  // the lens's deviation map says (the disc's object direction, measured in
  // the original, turns with the head; the map says where the eye sees it),
  // wherever that excess is at least a pixel (measured: median error 5%,
  // worst 18%, over 76 discs; the synthetic-frame test in
  // TestDistortionWarp.cxx, free of rasterisation, is within 10% everywhere).
  test::TempDir dir;
  Simulator sim(discWall(dir), nullptr);
  const SimulatorFrame a = sim.renderFrame();
  const double yaw = 10;
  sim.camera()->Yaw(yaw); // the view looks straight ahead: its up is the vertical
  const SimulatorFrame b = sim.renderFrame();
  const SampledDeviation lens(*sim.lens()->deviation, 0);
  const DisplayGeometry g = sim.display();
  const double p = g.pixelTangent();
  auto toT = [&](glm::dvec2 px) { return glm::dvec2((px.x + 0.5 - g.width / 2.0) * p, (g.height / 2.0 - (px.y + 0.5)) * p); };
  auto toPx = [&](glm::dvec2 t) { return glm::dvec2(t.x / p + g.width / 2.0 - 0.5, g.height / 2.0 - 0.5 - t.y / p); };
  // Where the eye sees object direction o of a point at distance d: Newton
  // on objectTangents (the parallax of a 1.2 m object is included).
  auto eyeSees = [&](glm::dvec2 obj, double d) {
    glm::dvec2 t;
    lens.eyeTangents(obj, t);
    for (int k = 0; k < 6; ++k)
      t -= lens.magnification(t) * (lens.objectTangents(t, d) - obj);
    return t;
  };
  const auto qa = blobCentroids(a.original, 0.3, 0.0), qb = blobCentroids(b.original, 0.3, 0.0);
  const auto ca = blobCentroids(a.distorted, 0.3, 0.0), cb = blobCentroids(b.distorted, 0.3, 0.0);
  ASSERT_GT(qa.size(), 100u);
  const double th = yaw * M_PI / 180;
  std::vector<double> errors;
  for (const glm::dvec2& qA : qa)
  {
    const glm::dvec2 oA = toT(qA);
    if (oA.y > -0.05)
      continue; // below the fitting cross only: the corridor, near zone and beside them
    // The head turned left: the disc's object direction turns right.
    const double hx = std::cos(th) * oA.x + std::sin(th), hz = std::sin(th) * oA.x - std::cos(th);
    const glm::dvec2 oBpred(hx / -hz, oA.y / -hz);
    const glm::dvec2* qB = nearest(qb, toPx(oBpred), 3.0);
    if (!qB)
      continue;
    const glm::dvec2 oB = toT(*qB);
    const double d = std::sqrt(1.2 * 1.2 * (1 + oA.x * oA.x + oA.y * oA.y)); // the wall is a plane at 1.2 m
    const glm::dvec2 tA = toPx(eyeSees(oA, d)), tB = toPx(eyeSees(oB, d));
    const glm::dvec2* cA = nearest(ca, tA, 3.0);
    const glm::dvec2* cB = nearest(cb, tB, 3.0);
    if (!cA || !cB)
      continue;
    const glm::dvec2 excess = (tB - tA) - (*qB - qA);
    if (glm::length(excess) < 1.0)
      continue; // too small to measure to 10%
    const glm::dvec2 measured = (*cB - *cA) - (*qB - qA);
    const double err = glm::length(measured - excess) / glm::length(excess);
    // Each disc within 25%, their median within 10%: the discs are
    // rasterised without antialiasing (the z-buffer must be the scene's own),
    // which puts about 0.1 px of noise on each of the four centroids.
    EXPECT_LT(err, 0.25) << "disc at " << qA.x << "," << qA.y << ": excess " << excess.x << "," << excess.y
                         << " px from the map, measured " << measured.x << "," << measured.y;
    errors.push_back(err);
  }
  ASSERT_GE(errors.size(), 20u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.10);
  std::cout << "rendered swim: " << errors.size() << " discs, error median " << 100 * errors[errors.size() / 2]
            << "%, worst " << 100 * errors.back() << "% of the motion in excess of the bare eye's\n";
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
  vtkNew<vtkDepthDependentConvolution> f;
  f->SetColorInputData(test::toVTKFloat(color));
  f->SetDepthInputData(test::toVTKFloat(depth));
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

TEST(Views, DepthBandLegendBesideThePictureNeverOnIt)
{
  // Measured on what VTK draws: the picture's corners projected to the
  // window and the legend actor's box, at the sizes render and view use.
  SimulatorOptions o;
  o.lens = "builtin:progressive";
  o.width = 320;
  o.height = 240;
  Simulator sim(o, nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  Views views(sim);
  views.update();
  vtkLegendBoxActor* legend = views.depthBandLegend();
  // Entries: only the bands present, each with its share; shares add to 100%.
  const auto shares = depthBandShares(f.depth, sim.lens()->depths, sim.lens()->depthAxis == DepthAxis::VergenceD);
  int present = 0;
  for (double s : shares)
    present += s > 0 ? 1 : 0;
  EXPECT_EQ(legend->GetNumberOfEntries(), present);
  double percent = 0;
  for (int i = 0; i < legend->GetNumberOfEntries(); ++i)
  {
    const std::string e = legend->GetEntryString(i);
    EXPECT_EQ(e.find("beyond infinity"), std::string::npos) << e;
    const std::string pc = e.substr(e.rfind(' ') + 1);
    percent += pc[0] == '<' ? 0.05 : std::stod(pc);
  }
  EXPECT_NEAR(percent, 100, 0.5 * legend->GetNumberOfEntries());
  for (auto [w, h] : { std::pair<int, int>{ 496, 274 }, { 640, 512 }, { 256, 256 } })
  {
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
    vtkNew<vtkRenderWindow> win;
    win->SetOffScreenRendering(1);
    win->SetSize(w, h);
    vtkRenderer* ren = views.depthBands();
    ren->SetViewport(0, 0, 1, 1);
    win->AddRenderer(ren);
    ren->ComputeAspect();
    views.layoutBands();
    win->Render();
    double box[4] = { 1e9, 1e9, -1e9, -1e9 }; // display x0, y0, x1, y1 (y up)
    for (double x : { -0.5, o.width - 0.5 })
      for (double y : { -0.5, o.height - 0.5 })
      {
        ren->SetWorldPoint(x, y, 0, 1);
        ren->WorldToDisplay();
        const double* d = ren->GetDisplayPoint();
        box[0] = std::min(box[0], d[0]);
        box[1] = std::min(box[1], d[1]);
        box[2] = std::max(box[2], d[0]);
        box[3] = std::max(box[3], d[1]);
      }
    const int* p1 = legend->GetPositionCoordinate()->GetComputedDisplayValue(ren);
    const int* p2 = legend->GetPosition2Coordinate()->GetComputedDisplayValue(ren);
    const double lx0 = std::min(p1[0], p2[0]), lx1 = std::max(p1[0], p2[0]);
    const double ly0 = std::min(p1[1], p2[1]), ly1 = std::max(p1[1], p2[1]);
    const bool overlap = box[0] < lx1 && lx0 < box[2] && box[1] < ly1 && ly0 < box[3];
    EXPECT_FALSE(overlap) << "picture " << box[0] << "," << box[1] << " to " << box[2] << "," << box[3] << "; legend "
                          << lx0 << "," << ly0 << " to " << lx1 << "," << ly1;
    EXPECT_GE(box[0], -1);
    EXPECT_LE(box[2], w + 1);
    EXPECT_GT(lx1 - lx0, 50);
    win->RemoveRenderer(ren);
  }
}

TEST(Views, PSFPanelNamesTheNodesAPixelIsInterpolatedFrom)
{
  SimulatorOptions o;
  o.lens = "builtin:paper";
  o.scene.scene = "builtin:cubes";
  o.width = 256;
  o.height = 192;
  Simulator sim(o, nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  Views views(sim);
  views.update();
  const int col = 100, row = 120;
  views.setPickedPixel(col, row);
  const std::string text = views.psfPanelText();
  EXPECT_NE(text.find("pixel (100, 120)"), std::string::npos) << text;
  const auto grid = sim.blurFilter()->GetPixelPSFGrid();
  const auto nodes = interpolationNodes(*grid, sim.display(), col, row, f.depth.at(0, row, col));
  // Each node that weighs is listed with its weight; listed weights add to one.
  double listed = 0;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line))
    if (line.rfind("  ", 0) == 0 && line.find(": ") != std::string::npos && line.find("corners") == std::string::npos)
      listed += std::stod(line.substr(line.rfind(": ") + 2));
  EXPECT_NEAR(listed, 1.0, 0.005);
  for (const InterpolationNode& n : nodes)
    if (n.weight > 0.0005)
    {
      std::ostringstream w;
      w << std::fixed << std::setprecision(3) << n.weight;
      EXPECT_NE(text.find(w.str()), std::string::npos) << w.str() << "\n" << text;
    }
}

TEST(Maps, EveryLensMapMatchesItsBaseline)
{
  // The maps of `make-lens progressive --maps`: one style for all of them
  // (perceptual colour scale, mm axes, labelled iso-lines, reference points,
  // the grid's lens points).
  LensGeneratorOptions o;
  o.preset = LensPreset::Progressive;
  o.hAnglesDeg = { -20, -10, 0, 10, 20 };
  o.vAnglesDeg = { -30, -15, 0, 10 };
  o.depths = { 0 };
  const auto design = makeDesign(o);
  const std::string dir = (std::filesystem::temp_directory_path() / ("lenssim-maps-" + std::to_string(getpid()))).string();
  writePowerMaps(o, *design, dir, "test");
  for (const char* name : { "mean-add", "cylinder", "prism", "magnification", "anisotropy", "motion-gain", "swim" })
  {
    SCOPED_TRACE(name);
    const PlanarImage map = readImageFile(dir + "/" + name + ".png");
    EXPECT_EQ(test::compareWithBaseline(map, std::string("map-progressive-") + name), "");
  }
  std::filesystem::remove_all(dir);
}

namespace
{
// Centroid column and row of the pixels with finite depth.
std::pair<double, double> depthCentroid(const PlanarImage& depth)
{
  double sc = 0, sr = 0, n = 0;
  for (int r = 0; r < depth.height; ++r)
    for (int c = 0; c < depth.width; ++c)
      if (std::isfinite(depth.at(0, r, c)))
      {
        sc += c;
        sr += r;
        n += 1;
      }
  return { n ? sc / n : -1, n ? sr / n : -1 };
}
} // namespace

TEST(Stereo, ANearPointAppearsInEachEyeWhereTheIPDSays)
{
  // A 1 cm square 40 cm straight ahead of the cyclopean point, nothing else.
  const std::string dir = (std::filesystem::temp_directory_path() / ("lenssim-stereo-" + std::to_string(getpid()))).string();
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/near.json") << R"({"format": "lenssim-scene", "version": 1, "camera": {"fov_h_deg": 30},
    "objects": [{"type": "checkered-plane", "position": [0, 0, -0.4], "size": [0.01, 0.01], "cells": 1}]})";
  RenderRequest r;
  r.sim.scene.scene = dir + "/near.json";
  r.sim.lens = "builtin:eye";
  r.sim.distortion = false;
  r.size = "201x101";
  r.stereo = true;
  r.out = dir + "/out";
  runStereoRender(r, "test");
  const DisplayGeometry d{ 201, 101, 30 };
  // The column whose tangent is t: the display's tangents are linear in the column.
  auto column = [&](double t) { return (t - d.xTangent(0)) / (d.xTangent(1) - d.xTangent(0)); };
  const auto left = depthCentroid(readImageFile(r.out + "/left/depth.exr"));
  const auto right = depthCentroid(readImageFile(r.out + "/right/depth.exr"));
  EXPECT_NEAR(left.first, column(0.032 / 0.4), 0.5);
  EXPECT_NEAR(right.first, column(-0.032 / 0.4), 0.5);
  EXPECT_NEAR(left.first - right.first, column(0.032 / 0.4) - column(-0.032 / 0.4), 0.5);
  EXPECT_NEAR(left.second, right.second, 0.01); // no vertical disparity straight ahead
  std::filesystem::remove_all(dir);
}

TEST(Stereo, PairSideBySideAndAnaglyphMatchTheirBaselines)
{
  const std::string dir = (std::filesystem::temp_directory_path() / ("lenssim-pair-" + std::to_string(getpid()))).string();
  RenderRequest r;
  r.sim.scene.scene = "builtin:cubes";
  r.sim.lens = "builtin:paper";
  r.size = "160x120";
  r.stereo = true;
  r.out = dir;
  runStereoRender(r, "test");
  EXPECT_EQ(test::compareWithBaseline(readImageFile(dir + "/side-by-side.png"), "stereo-cubes-paper-side-by-side"), "");
  EXPECT_EQ(test::compareWithBaseline(readImageFile(dir + "/anaglyph.png"), "stereo-cubes-paper-anaglyph"), "");
  std::ifstream in(dir + "/summary.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_EQ(s["stereo"]["ipd_mm"], 64.0);
  EXPECT_EQ(s["stereo"]["eyes"]["left"]["lens"], "builtin:paper (mirrored)");
  std::filesystem::remove_all(dir);
}

TEST(Sessions, ReplayedPosesRenderWhatTheSessionShowed)
{
  // What `view --record` logs for each frame, applied by `render --path
  // --as-recorded` to a fresh simulator, renders the same picture.
  SimulatorOptions o;
  o.scene.scene = "builtin:grid";
  o.lens = "builtin:paper";
  o.width = 96;
  o.height = 64;
  Simulator live(o, nullptr), replay(o, nullptr);
  const CameraPose start = cameraPoseOf(live.camera());
  for (int i = 0; i < 4; ++i)
  {
    live.camera()->Yaw(1.5);
    live.camera()->Pitch(-0.7);
    live.camera()->OrthogonalizeViewUp();
    const PlanarImage shown = live.renderFrame().blurred;
    applyHeadPose(replay.camera(), start, headPoseOf(start, live.camera(), i));
    const PlanarImage again = replay.renderFrame().blurred;
    double worst = 0;
    for (size_t k = 0; k < shown.data.size(); ++k)
      worst = std::max(worst, double(std::abs(shown.data[k] - again.data[k])));
    EXPECT_LT(worst, 1e-6) << "frame " << i;
  }
}

TEST(Stereo, OnAHeadPathTheEyesTurnAboutTheCyclopeanPoint)
{
  // A 10 degree turn to the left: the right eye's centre of rotation ends
  // at 32 mm along the turned head's x axis, Ry(10 deg) (1, 0, 0).
  const std::string dir = (std::filesystem::temp_directory_path() / ("lenssim-pair-path-" + std::to_string(getpid()))).string();
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/turn.csv") << "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n0.2,10,0,0\n";
  RenderRequest r;
  r.sim.scene.scene = "builtin:grid";
  r.sim.lens = "builtin:paper";
  r.size = "64x48";
  r.stereo = true;
  r.path = dir + "/turn.csv";
  r.fps = 5;
  r.out = dir + "/out";
  const std::string line = runStereoRender(r, "test");
  EXPECT_NE(line.find("right: render: wrote " + r.out + "/right/"), std::string::npos) << line;
  for (const char* eye : { "left", "right" })
  {
    std::ifstream in(r.out + "/" + eye + "/summary.json");
    const auto s = nlohmann::json::parse(in);
    const double sign = std::string(eye) == "right" ? 1 : -1, th = 10 * M_PI / 180;
    EXPECT_NEAR(s["camera"]["eye_m"][0].get<double>(), sign * 0.032 * std::cos(th), 1e-6) << eye;
    EXPECT_NEAR(s["camera"]["eye_m"][1].get<double>(), 0, 1e-9) << eye;
    EXPECT_NEAR(s["camera"]["eye_m"][2].get<double>(), -sign * 0.032 * std::sin(th), 1e-6) << eye;
    EXPECT_TRUE(std::filesystem::exists(r.out + "/" + eye + "/video.mp4"));
  }
  std::filesystem::remove_all(dir);
}

// The pictures the views show go to VTK as 8-bit codes: linear ones
// round(255 linearToSrgb(v)) by table, encoded ones round(255 v) clamped,
// rows flipped (VTK's origin is at the bottom); frames come back from VTK
// through their arrays' pointers. Against the formulas per sample (lround,
// GetComponent), on values at the codes' boundaries, halves, NaN and out of
// range.
TEST(Views, PicturesConvertToAndFromVTKAsTheFormulasSay)
{
  std::vector<float> values{ NAN, -1.0f, -0.0f, 0.0f, 1.0f, 2.0f, INFINITY, 0.5f / 255, 1.5f / 255, 254.5f / 255 };
  for (int k = 1; k < 256; ++k)
  {
    const float f = static_cast<float>(srgbToLinear((k - 0.5) / 255.0));
    values.insert(values.end(), { std::nextafter(f, -1.0f), f, std::nextafter(f, 2.0f), (k - 0.5f) / 255 });
  }
  const int W = 37, H = static_cast<int>((values.size() + W - 1) / W);
  PlanarImage p(W, H, 3);
  for (size_t i = 0; i < p.data.size(); ++i)
    p.data[i] = values[(i * 7) % values.size()];
  for (const bool encoded : { false, true })
  {
    vtkSmartPointer<vtkImageData> img = pictureToVTK(p, encoded);
    const auto* d = static_cast<const unsigned char*>(img->GetScalarPointer());
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c)
        for (int k = 0; k < 3; ++k)
        {
          const float v = p.at(k, H - 1 - r, c);
          const long want = std::lround(
            (encoded ? std::clamp(static_cast<double>(v), 0.0, 1.0) : static_cast<double>(encodeSrgb8(v))) * 255);
          ASSERT_EQ(d[(static_cast<size_t>(r) * W + c) * 3 + k], static_cast<unsigned char>(want))
            << (encoded ? "encoded " : "linear ") << v;
        }
  }
  // Back: 8-bit, float and (through GetComponent) double arrays, of one,
  // two and three components (one and three have loops of their own).
  for (const int nc : { 1, 2, 3 })
    for (const int type : { VTK_UNSIGNED_CHAR, VTK_FLOAT, VTK_DOUBLE })
    {
      vtkNew<vtkImageData> img;
      img->SetDimensions(W, H, 1);
      img->AllocateScalars(type, nc);
      vtkDataArray* a = img->GetPointData()->GetScalars();
      for (vtkIdType i = 0; i < a->GetNumberOfTuples(); ++i)
        for (int k = 0; k < nc; ++k)
          a->SetComponent(i, k, type == VTK_UNSIGNED_CHAR ? (i * 3 + k) % 256 : values[(i * nc + k) % values.size()]);
      const double scale = type == VTK_UNSIGNED_CHAR ? 1.0 / 255.0 : 1.0;
      const PlanarImage back = vtkImageToPicture(img, scale);
      ASSERT_EQ(back.channels, nc);
      for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i)
          for (int k = 0; k < nc; ++k)
          {
            const float want = static_cast<float>(a->GetComponent(static_cast<vtkIdType>(j) * W + i, k) * scale);
            const float got = back.at(k, H - 1 - j, i);
            ASSERT_TRUE(std::memcmp(&want, &got, sizeof want) == 0 || (std::isnan(want) && std::isnan(got)))
              << nc << " components, type " << type << " at " << i << ", " << j << ": " << got << " for " << want;
          }
      // Into a picture a frame loop hands back (another size, other values),
      // without a margin of m pixels each side: the same samples, cropped.
      for (const int m : { 0, 1, 5 })
      {
        PlanarImage into(m + 3, 2, 1);
        std::fill(into.data.begin(), into.data.end(), 9.0f);
        vtkImageToPicture(img, scale, into, m);
        ASSERT_EQ(into.width, W - 2 * m);
        ASSERT_EQ(into.height, H - 2 * m);
        ASSERT_EQ(into.channels, nc);
        for (int k = 0; k < nc; ++k)
          for (int r = 0; r < into.height; ++r)
            for (int c = 0; c < into.width; ++c)
            {
              const float want = back.at(k, r + m, c + m), got = into.at(k, r, c);
              ASSERT_TRUE(std::memcmp(&want, &got, sizeof want) == 0 || (std::isnan(want) && std::isnan(got)))
                << nc << " components, type " << type << " margin " << m << " at " << c << ", " << r;
            }
      }
    }
}

TEST(Views, SrgbImagesBecomeTheirCodesAndLinearLightInOnePass)
{
  // vtkSrgbImageToPictures: the two calls it replaces (vtkImageToPicture with
  // scale 1 / 255, decodeSrgbInPlace of a copy), to the bit, for every code
  // in each channel and with margins; other arrays (float, one component)
  // take those calls themselves.
  const int W = 37, H = 29;
  for (const int type : { VTK_UNSIGNED_CHAR, VTK_FLOAT })
    for (const int nc : { 3, 1 })
    {
      vtkNew<vtkImageData> img;
      img->SetDimensions(W, H, 1);
      img->AllocateScalars(type, nc);
      vtkDataArray* a = img->GetPointData()->GetScalars();
      for (vtkIdType i = 0; i < a->GetNumberOfTuples(); ++i)
        for (int k = 0; k < nc; ++k)
          a->SetComponent(i, k, type == VTK_UNSIGNED_CHAR ? (i * 7 + k * 85) % 256 : ((i * 7 + k * 85) % 256) / 255.0);
      for (const int m : { 0, 3 })
      {
        PlanarImage codes(5, 5, 1), linear;
        vtkSrgbImageToPictures(img, m, codes, linear);
        PlanarImage wantCodes;
        vtkImageToPicture(img, 1.0 / 255.0, wantCodes, m);
        std::vector<float> wantLinear = wantCodes.data;
        decodeSrgbInPlace(wantLinear.data(), wantLinear.size());
        ASSERT_EQ(codes.width, W - 2 * m);
        ASSERT_EQ(codes.height, H - 2 * m);
        ASSERT_EQ(codes.channels, nc);
        ASSERT_EQ(linear.width, codes.width);
        ASSERT_EQ(linear.channels, nc);
        ASSERT_EQ(codes.data.size(), wantCodes.data.size());
        EXPECT_EQ(std::memcmp(codes.data.data(), wantCodes.data.data(), codes.data.size() * sizeof(float)), 0)
          << "type " << type << ", " << nc << " components, margin " << m;
        EXPECT_EQ(std::memcmp(linear.data.data(), wantLinear.data(), wantLinear.size() * sizeof(float)), 0)
          << "type " << type << ", " << nc << " components, margin " << m;
      }
    }
  // Every code reaches its own value in each of the three channels (the
  // image above holds all 256 in each).
  vtkNew<vtkImageData> img;
  img->SetDimensions(256, 1, 1);
  img->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  for (int i = 0; i < 256; ++i)
    for (int k = 0; k < 3; ++k)
      img->SetScalarComponentFromDouble(i, 0, 0, k, (i + 100 * k) % 256);
  PlanarImage codes, linear;
  vtkSrgbImageToPictures(img, 0, codes, linear);
  for (int i = 0; i < 256; ++i)
    for (int k = 0; k < 3; ++k)
    {
      const int code = (i + 100 * k) % 256;
      const float v = static_cast<float>(code * (1.0 / 255.0));
      ASSERT_EQ(codes.at(k, 0, i), v) << code;
      ASSERT_EQ(linear.at(k, 0, i), static_cast<float>(srgbToLinear(v))) << code;
    }
}

TEST(Views, CaptureReadsTheFrameLastRendered)
{
  // captureWindow reads what the window last rendered and does not render it
  // again (the second render doubled the cost of every lens map and
  // snapshot): a change made after the render shows only after the next.
  vtkNew<vtkRenderWindow> win;
  win->SetOffScreenRendering(1);
  win->SetMultiSamples(0);
  win->SetSize(64, 48);
  vtkNew<vtkRenderer> ren;
  win->AddRenderer(ren);
  ren->SetBackground(1, 0, 0);
  win->Render();
  ren->SetBackground(0, 0, 1);
  for (const bool rendered : { false, true })
  {
    if (rendered)
      win->Render();
    const PlanarImage p = captureWindow(win);
    ASSERT_EQ(p.width, 64);
    ASSERT_EQ(p.height, 48);
    ASSERT_EQ(p.channels, 3);
    for (int r = 0; r < p.height; ++r)
      for (int c = 0; c < p.width; ++c)
      {
        ASSERT_EQ(p.at(0, r, c), rendered ? 0.0f : 1.0f) << rendered << " at " << r << " " << c;
        ASSERT_EQ(p.at(2, r, c), rendered ? 1.0f : 0.0f) << rendered << " at " << r << " " << c;
      }
  }
}

TEST(Views, KeptViewsShowWhatFreshOnesShow)
{
  // The views keep their text actors, the PSF view's mosaic and the legend
  // from frame to frame: after frames of a pan, a plane change and picks,
  // every view must show exactly what views made for the last frame show.
  SimulatorOptions o;
  o.scene.scene = "builtin:optometry";
  o.lens = "builtin:progressive";
  o.width = 192;
  o.height = 160;
  Simulator sim(o, nullptr);
  Views kept(sim);
  for (int i = 0; i < 4; ++i)
  {
    if (i > 0)
      sim.camera()->Yaw(2.0);
    sim.renderFrame();
    if (i == 2)
    {
      kept.setPlane(kept.plane() - 2);
      kept.setPickedPixel(20, 30);
    }
    if (i == 3)
      kept.setPickedPixel(150, 100);
    kept.update();
    // Each frame's pictures are rendered, as the window does.
    kept.snapshot(kept.psfSlices(), 480, 320);
    kept.snapshot(kept.depthBands(), 300, 200);
  }
  Views fresh(sim);
  fresh.setPlane(kept.plane());
  fresh.setPickedPixel(150, 100);
  fresh.update();
  EXPECT_EQ(kept.psfPanelText(), fresh.psfPanelText());
  for (const auto& [view, w, h] : { std::tuple{ &Views::psfSlices, 480, 320 }, std::tuple{ &Views::depthBands, 300, 200 },
         std::tuple{ &Views::blurred, 192, 160 } })
  {
    const PlanarImage a = kept.snapshot((kept.*view)(), w, h), b = fresh.snapshot((fresh.*view)(), w, h);
    ASSERT_EQ(a.data.size(), b.data.size());
    size_t differ = 0;
    for (size_t i = 0; i < a.data.size(); ++i)
      differ += a.data[i] != b.data[i];
    EXPECT_EQ(differ, 0u) << w << " x " << h;
  }
}
