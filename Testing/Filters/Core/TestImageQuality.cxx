// The study figures of an image: the structural similarity index against a
// brute-force windowed computation and against scikit-image, and the PSF RMS
// radius map against the moments of the mixture PSF built sample by sample.
#include "ImageQuality.h"

#include "DepthDependentConvolution.h"
#include "PSFMoments.h"
#include "StudyFile.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>

using namespace lenssim;

namespace
{
// A picture with edges, gradients and noise: what SSIM's windows see in a
// rendered scene.
PlanarImage pattern(int w, int h, unsigned seed, double blur)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  PlanarImage p(w, h, 1);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
    {
      const double check = ((c / 7 + r / 5) % 2) ? 0.8 : 0.2;
      const double ramp = 0.3 * c / w;
      const double v = (1 - blur) * check + blur * 0.5 + ramp + u(rng);
      p.at(0, r, c) = static_cast<float>(std::clamp(v, 0.0, 1.0));
    }
  return p;
}

// SSIM at one pixel the slow way: the 11 x 11 window's weights applied
// directly (no separable filter), the borders mirrored as scipy's reflect.
double bruteSSIMAt(const PlanarImage& a, const PlanarImage& b, int r0, int c0)
{
  auto refl = [](int i, int n) {
    while (i < 0 || i >= n)
      i = i < 0 ? -i - 1 : 2 * n - i - 1;
    return i;
  };
  double wsum = 0, mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
  for (int dr = -5; dr <= 5; ++dr)
    for (int dc = -5; dc <= 5; ++dc)
    {
      const double wgt = std::exp(-0.5 * (dr * dr + dc * dc) / 2.25);
      const double x = a.at(0, refl(r0 + dr, a.height), refl(c0 + dc, a.width));
      const double y = b.at(0, refl(r0 + dr, a.height), refl(c0 + dc, a.width));
      wsum += wgt;
      mx += wgt * x;
      my += wgt * y;
      sxx += wgt * x * x;
      syy += wgt * y * y;
      sxy += wgt * x * y;
    }
  mx /= wsum;
  my /= wsum;
  const double vx = sxx / wsum - mx * mx, vy = syy / wsum - my * my, vxy = sxy / wsum - mx * my;
  const double c1 = 1e-4, c2 = 9e-4;
  return (2 * mx * my + c1) * (2 * vxy + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
}

void writeF32(const std::string& path, const PlanarImage& p)
{
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(p.data.data()), static_cast<std::streamsize>(p.data.size() * sizeof(float)));
}
} // namespace

TEST(ImageQuality, IdenticalPicturesHaveIndexOne)
{
  const PlanarImage a = pattern(40, 30, 1, 0.0);
  const SSIMResult r = structuralSimilarity(a, a);
  EXPECT_NEAR(r.mean, 1.0, 1e-12);
  EXPECT_EQ(r.pad, 5);
}

TEST(ImageQuality, MatchesTheWindowedDefinitionAtEveryPixel)
{
  const PlanarImage a = pattern(37, 23, 2, 0.0), b = pattern(37, 23, 3, 0.4);
  const SSIMResult r = structuralSimilarity(a, b);
  double sum = 0;
  int n = 0;
  for (int row = 0; row < a.height; ++row)
    for (int col = 0; col < a.width; ++col)
    {
      const double s = bruteSSIMAt(a, b, row, col);
      // float storage of the map: 1e-6.
      EXPECT_NEAR(r.map.at(0, row, col), s, 1e-6) << row << "," << col;
      if (row >= 5 && row < a.height - 5 && col >= 5 && col < a.width - 5)
      {
        sum += s;
        ++n;
      }
    }
  EXPECT_NEAR(r.mean, sum / n, 1e-9);
  EXPECT_LT(r.mean, 0.95); // the pictures differ: the index says so
}

TEST(ImageQuality, AgreesWithScikitImage)
{
  const test::TempDir dir;
  for (unsigned seed : { 4u, 5u })
  {
    const int w = 53 + static_cast<int>(seed), h = 41;
    const PlanarImage a = pattern(w, h, seed, 0.0), b = pattern(w, h, seed + 10, 0.25 * seed / 5.0);
    writeF32(dir.str("a.f32"), a);
    writeF32(dir.str("b.f32"), b);
    const std::string cmd = std::string(LENSSIM_PYTHON) + " " + LENSSIM_SSIM_REFERENCE + " " + dir.str("a.f32") + " " +
      dir.str("b.f32") + " " + std::to_string(w) + " " + std::to_string(h);
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    double mean = NAN, centre = NAN;
    const int got = std::fscanf(p, "%lf %lf", &mean, &centre);
    const int rc = pclose(p);
    ASSERT_EQ(got, 2) << "the scikit-image reference did not answer (python3-skimage installed?): " << cmd;
    ASSERT_EQ(rc, 0);
    const SSIMResult r = structuralSimilarity(a, b);
    // Both in double from the same float32 values: to rounding.
    EXPECT_NEAR(r.mean, mean, 1e-7) << "seed " << seed;
    EXPECT_NEAR(r.map.at(0, h / 2, w / 2), centre, 1e-6) << "seed " << seed;
  }
}

TEST(ImageQuality, LumaUsesRec709Weights)
{
  PlanarImage rgb(2, 1, 3);
  rgb.at(0, 0, 0) = 1; // red
  rgb.at(1, 0, 1) = 1; // green
  const PlanarImage y = luma(rgb);
  EXPECT_NEAR(y.at(0, 0, 0), 0.2125, 1e-6);
  EXPECT_NEAR(y.at(0, 0, 1), 0.7154, 1e-6);
}

TEST(ImageQuality, BandsByDistanceAndTheirMeans)
{
  PlanarImage depth(4, 1, 1);
  depth.data = { 0.4f, 1.0f, 5.0f, INFINITY };
  const auto band = distanceBands(depth, { 0.6, 2.0 });
  EXPECT_EQ(band, (std::vector<int>{ 0, 1, 2, -1 }));
  PlanarImage map(4, 1, 1);
  map.data = { 0.5f, 0.25f, 1.0f, 7.0f };
  std::vector<size_t> counts;
  const auto m = bandMeans(map, 0, band, 3, &counts);
  EXPECT_DOUBLE_EQ(m[0], 0.5);
  EXPECT_DOUBLE_EQ(m[1], 0.25);
  EXPECT_DOUBLE_EQ(m[2], 1.0);
  EXPECT_EQ(counts, (std::vector<size_t>{ 1, 1, 1 }));
  EXPECT_TRUE(std::isnan(bandMeans(map, 0, std::vector<int>(4, -1), 3)[0])); // an empty band
  EXPECT_EQ(depthBandNames({ 0.6, 2.0 }), (std::vector<std::string>{ "under_0.6m", "0.6_to_2m", "over_2m" }));
}

TEST(ImageQuality, PSFRadiusIsThatOfTheMixture)
{
  // Nodes with off-centre PSFs of different sizes: the mixture's RMS radius
  // differs from any interpolation of the nodes' radii.
  LensModel lens = test::gaussianLens(2, 2, 2, 31);
  for (size_t node = 0; node < lens.nodeCount(); ++node)
  {
    const double s = 1.2 + 0.5 * static_cast<double>(node);
    lens.psfs[node] = test::gaussianPSF(31, 31, s, 0.8 * s, node % 2 ? 3.0 : -2.0, node % 3 ? 1.0 : -1.5);
    checkAndNormalisePSF(lens.psfs[node], "test");
  }
  const DisplayGeometry display{ 24, 18, 50.0 };
  PlanarImage depth(24, 18, 1);
  for (int r = 0; r < 18; ++r)
    for (int c = 0; c < 24; ++c)
      depth.at(0, r, c) = static_cast<float>(0.3 + 0.1 * c + 0.05 * r); // across both planes and beyond
  const PlanarImage map = psfRmsRadiusMap(lens, depth, display, 0);
  const double arcmin = *lens.psfPitchArcmin;
  for (int r = 0; r < 18; r += 5)
    for (int c = 0; c < 24; c += 3)
    {
      // The mixture picture, sample by sample, with the engine's weights.
      const AxisWeight h = axisWeight(lens.hAnglesDeg, std::atan(display.xTangent(c)) * 180 / M_PI);
      const AxisWeight v = axisWeight(lens.vAnglesDeg, std::atan(display.yTangent(r)) * 180 / M_PI);
      const AxisWeight d = axisWeight(lens.depths, depth.at(0, r, c));
      PlanarImage mix(31, 31, 1);
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
          for (int z = 0; z < 2; ++z)
          {
            const double wgt = (a ? h.t : 1 - h.t) * (b ? v.t : 1 - v.t) * (z ? d.t : 1 - d.t);
            if (wgt == 0)
              continue;
            const size_t node = lens.nodeIndex(static_cast<size_t>(h.i0 + a), static_cast<size_t>(v.i0 + b),
              static_cast<size_t>(d.i0 + z));
            for (size_t i = 0; i < mix.data.size(); ++i)
              mix.data[i] += static_cast<float>(wgt * lens.psfs[node].data[i]);
          }
      const double expected = psfMoments(mix, 0).rmsRadius * arcmin;
      EXPECT_NEAR(map.at(0, r, c), expected, 2e-4 * expected) << r << "," << c;
    }
}
