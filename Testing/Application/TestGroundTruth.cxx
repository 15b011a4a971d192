// The accumulation ground truth: converges as pupil samples grow, and on a
// flat textured plane at one distance equals one ordinary convolution with
// the geometric defocus disk.
#include "GroundTruth.h"
#include "LensError.h"
#include "Scenes.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

using namespace lenssim;

namespace
{
// A VTP-free flat scene: a fronto-parallel checkered plane at `distance`, as
// an STL written to a temporary file and imported (units m, nearest point at
// the distance).
std::string planeScene(const test::TempDir& dir)
{
  // Two triangles, 1 m x 1 m; colour comes from the imported mesh's default,
  // so the texture is in the geometry: a grid of small squares.
  std::ofstream f(dir.str("plane.stl"));
  f << "solid plane\n";
  auto tri = [&f](double x0, double y0, double x1, double y1, double x2, double y2) {
    f << "facet normal 0 0 1\n outer loop\n  vertex " << x0 << " " << y0 << " 0\n  vertex " << x1 << " " << y1
      << " 0\n  vertex " << x2 << " " << y2 << " 0\n endloop\nendfacet\n";
  };
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j)
      if ((i + j) % 2 == 0)
      {
        const double x = -0.3 + 0.05 * i, y = -0.3 + 0.05 * j;
        tri(x, y, x + 0.05, y, x + 0.05, y + 0.05);
        tri(x, y, x + 0.05, y + 0.05, x, y + 0.05);
      }
  f << "endsolid plane\n";
  return dir.str("plane.stl");
}

// The plane 1 m ahead, 96 x 96 pixels over 30 degrees, the eye alone.
SimulatorOptions planeAtOneMetre(const test::TempDir& dir)
{
  SimulatorOptions so;
  so.scene.scene = planeScene(dir);
  so.scene.distanceM = 1.0;
  so.lens = "builtin:eye";
  so.width = so.height = 96;
  so.fovH = 30;
  return so;
}

double rms(const PlanarImage& a, const PlanarImage& b)
{
  double s = 0;
  for (size_t i = 0; i < a.data.size(); ++i)
    s += (a.data[i] - b.data[i]) * (a.data[i] - b.data[i]);
  return std::sqrt(s / a.data.size());
}
} // namespace

TEST(GroundTruth, APlaneAtTheFocusDistanceStaysSharp)
{
  test::TempDir dir;
  Simulator sim(planeAtOneMetre(dir), nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  GroundTruthOptions go;
  go.focusM = 1.0;
  go.samples = 16;
  const PlanarImage gt = renderGroundTruth(sim, go);
  EXPECT_LT(rms(gt, f.original), 2e-3); // every pupil point sees the focus plane in the same place
}

TEST(GroundTruth, APlaneOutOfFocusEqualsOneConvolutionWithTheDefocusDisk)
{
  test::TempDir dir;
  Simulator sim(planeAtOneMetre(dir), nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  GroundTruthOptions go;
  go.focusM = 0.5; // 1 D of defocus for the plane at 1 m: a disk 4 mrad across
  double previous = INFINITY;
  PlanarImage reference;
  {
    GroundTruthOptions fine = go;
    fine.samples = 512;
    reference = renderGroundTruth(sim, fine);
  }
  // Converges: the error against a 512-point reference falls as points grow.
  for (int n : { 8, 32, 128 })
  {
    go.samples = n;
    const double e = rms(renderGroundTruth(sim, go), reference);
    EXPECT_LT(e, previous) << n;
    previous = e;
  }
  // The analytic case: one convolution of the sharp image with the disk.
  const double pixel = 2 * std::tan(15 * M_PI / 180) / 96; // rad
  const double radiusPx = 0.5 * 4e-3 * 1.0 / pixel;
  const int R = static_cast<int>(std::ceil(radiusPx)) + 1;
  PlanarImage disk(2 * R + 1, 2 * R + 1, 1);
  double sum = 0;
  const int sub = 8;
  for (int r = 0; r < disk.height; ++r)
    for (int c = 0; c < disk.width; ++c)
    {
      int inside = 0;
      for (int a = 0; a < sub; ++a)
        for (int b = 0; b < sub; ++b)
          inside += std::hypot(c - R + (b + 0.5) / sub - 0.5, r - R + (a + 0.5) / sub - 0.5) <= radiusPx;
      sum += disk.at(0, r, c) = static_cast<float>(inside);
    }
  for (float& v : disk.data)
    v = static_cast<float>(v / sum);
  PlanarImage conv(96, 96, 3);
  for (int ch = 0; ch < 3; ++ch)
    for (int r = 0; r < 96; ++r)
      for (int c = 0; c < 96; ++c)
      {
        double s = 0;
        for (int i = 0; i < disk.height; ++i)
          for (int j = 0; j < disk.width; ++j)
            s += disk.at(0, i, j) * f.original.at(ch, std::clamp(r - (i - R), 0, 95), std::clamp(c - (j - R), 0, 95));
        conv.at(ch, r, c) = static_cast<float>(s);
      }
  // Away from the image border (where the plane's edges and clamping differ).
  double s = 0;
  int n = 0;
  for (int ch = 0; ch < 3; ++ch)
    for (int r = R + 2; r < 96 - R - 2; ++r)
      for (int c = R + 2; c < 96 - R - 2; ++c)
      {
        const double d = reference.at(ch, r, c) - conv.at(ch, r, c);
        s += d * d;
        ++n;
      }
  EXPECT_LT(std::sqrt(s / n), 0.02); // within 2% RMS of full scale (rasterisation vs area sampling)
}
