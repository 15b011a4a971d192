#include "LensError.h"
#include "MemoryLimit.h"
#include "PSFMoments.h"
#include "PixelPSF.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using namespace lenssim;

namespace
{
double sum(const PlanarImage& p, int c = 0)
{
  double s = 0;
  for (size_t i = 0; i < p.planeSize(); ++i)
    s += p.channel(c)[i];
  return s;
}
} // namespace

// Energy, centroid and second moment for a range of scales, odd and even
// sizes, against the closed forms of brief section 3.
TEST(PixelPSF, ResamplingKeepsEnergyCentroidAndSecondMoment)
{
  for (int size : { 41, 40, 80, 81 })
  {
    for (double s : { 1.0, 2.5, 4.0 })
    {
      for (double k : { 0.37, 0.5, 0.8, 1.0, 1.3, 2.0, 3.7 })
      {
        const double dx = 0.8, dy = -0.6; // off-centre, in samples
        PSFImage g = test::gaussianPSF(size, size, s, s, dx, dy);
        checkAndNormalisePSF(g, "g");
        PlanarImage out = resamplePSF(g, k, k);
        ASSERT_EQ(out.width % 2, 1);
        ASSERT_EQ(out.height % 2, 1);
        EXPECT_NEAR(sum(out), 1.0, 1e-6) << size << " " << s << " " << k;
        const PSFMoments in = psfMoments(g, 0), m = psfMoments(out, 0);
        // The picture's centre maps to the central pixel; offsets scale by k.
        // Binning into whole pixels cannot place the centroid of a spot
        // narrower than a pixel exactly (up to 0.03 px seen at sigma 0.37 px),
        // so the 0.01 px bound holds from a pixel's width on.
        if (s * k >= 1.0)
        {
          EXPECT_NEAR(m.centroidX, in.centroidX * k, 0.01) << size << " " << s << " " << k;
          EXPECT_NEAR(m.centroidY, in.centroidY * k, 0.01) << size << " " << s << " " << k;
        }
        // A centred PSF stays centred at every scale.
        PSFImage c = test::gaussianPSF(size, size, s, s);
        const PSFMoments mc = psfMoments(resamplePSF(c, k, k), 0);
        EXPECT_NEAR(mc.centroidX, 0.0, 1e-6);
        EXPECT_NEAR(mc.centroidY, 0.0, 1e-6);
        if (s * k >= 1.5)
        {
          // Variance of the sampled Gaussian (in.variance) replaces s^2 so
          // that the truncation of the picture does not count as error.
          const double expected = std::sqrt(in.varianceX * k * k + (k * k + 1.0) / 12.0);
          EXPECT_NEAR(std::sqrt(m.varianceX), expected, 0.02 * expected) << size << " " << s << " " << k;
          const double closed = std::sqrt((s * k) * (s * k) + (k * k + 1.0) / 12.0);
          EXPECT_NEAR(std::sqrt(m.varianceY), closed, 0.02 * closed) << size << " " << s << " " << k;
        }
      }
    }
  }
}

TEST(PixelPSF, IdentityScaleOnOddSizeIsAnExactCopy)
{
  PSFImage g = test::gaussianPSF(15, 9, 2.0, 1.0, 0.3, 0.2, 3);
  checkAndNormalisePSF(g, "g");
  for (double k : { 1.0, 1.0 + 0.9e-6, 1.0 - 0.9e-6 })
  {
    PlanarImage out = resamplePSF(g, k, k);
    ASSERT_EQ(out.width, 15);
    ASSERT_EQ(out.height, 9);
    EXPECT_EQ(out.data, g.data);
  }
  // Through the whole preprocessing as well, with eps = 0.
  LensModel lens = test::gaussianLens(1, 1, 1, 15);
  lens.hAnglesDeg = { 0.0 };
  lens.vAnglesDeg = { 0.0 };
  lens.psfs[0] = g;
  DisplayGeometry d{ 800, 600, 40.0 };
  lens.psfPitchArcmin = std::atan(d.pixelTangent()) * 0 + d.pixelTangent() * 180.0 * 60.0 / M_PI;
  PixelPSFGrid grid = makePixelPSFs(lens, d, { 0.0, PSFScale::Local });
  ASSERT_EQ(grid.width, 15);
  ASSERT_EQ(grid.height, 9);
  EXPECT_EQ(grid.psfs[0].data, g.data);
}

TEST(PixelPSF, EvenSizedPSFIsCentredOnAPixel)
{
  // A 2 x 2 block of equal samples is symmetric about its geometric centre,
  // which lies between samples; at scale 1 it must spread symmetrically
  // over a 3 x 3 pixel block: 1/16 corners, 1/8 edges, 1/4 centre.
  PSFImage p(2, 2, 1);
  p.data = { 0.25f, 0.25f, 0.25f, 0.25f };
  PlanarImage out = resamplePSF(p, 1.0, 1.0);
  ASSERT_EQ(out.width, 3);
  ASSERT_EQ(out.height, 3);
  EXPECT_NEAR(out.at(0, 1, 1), 0.25, 1e-7);
  EXPECT_NEAR(out.at(0, 0, 1), 0.125, 1e-7);
  EXPECT_NEAR(out.at(0, 0, 0), 0.0625, 1e-7);
  EXPECT_NEAR(out.at(0, 2, 2), 0.0625, 1e-7);
  // And an 80 x 80 Gaussian comes out centred whatever the scale.
  PSFImage g = test::gaussianPSF(80, 80, 6.0, 4.0);
  checkAndNormalisePSF(g, "g");
  for (double k : { 0.3, 0.77, 1.0, 1.9 })
  {
    PSFMoments m = psfMoments(resamplePSF(g, k, k), 0);
    EXPECT_NEAR(m.centroidX, 0.0, 1e-4) << k;
    EXPECT_NEAR(m.centroidY, 0.0, 1e-4) << k;
  }
}

TEST(PixelPSF, LocalScaleGrowsOffAxisUniformDoesNot)
{
  DisplayGeometry d{ 1024, 768, 60.0 };
  const double pitch = 1.5 / 60.0 * M_PI / 180.0;
  double kx0, ky0, kx, ky, ux, uy;
  pixelScale(pitch, 0, 0, d, PSFScale::Local, kx0, ky0);
  EXPECT_NEAR(kx0, pitch * 1024 / (2 * std::tan(M_PI / 6)), 1e-12);
  EXPECT_DOUBLE_EQ(kx0, ky0);
  pixelScale(pitch, 25, -10, d, PSFScale::Local, kx, ky);
  const double c25 = std::cos(25 * M_PI / 180), c10 = std::cos(10 * M_PI / 180);
  EXPECT_NEAR(kx, kx0 / (c25 * c25), 1e-12);
  EXPECT_NEAR(ky, kx0 / (c10 * c10), 1e-12);
  pixelScale(pitch, 25, -10, d, PSFScale::Uniform, ux, uy);
  EXPECT_DOUBLE_EQ(ux, kx0);
  EXPECT_DOUBLE_EQ(uy, kx0);

  // At an off-axis node the local PSF is wider, by 1/cos^2 in each axis.
  LensModel lens = test::gaussianLens(2, 1, 1, 61);
  lens.hAnglesDeg = { 0.0, 25.0 };
  lens.vAnglesDeg = { -10.0 };
  lens.psfPitchArcmin = 1.0;
  lens.psfs[1] = lens.psfs[0] = test::gaussianPSF(61, 61, 5.0, 5.0);
  checkAndNormalisePSF(lens.psfs[0], "a");
  checkAndNormalisePSF(lens.psfs[1], "b");
  DisplayGeometry d2{ 800, 600, 30.0 };
  PixelPSFGrid local = makePixelPSFs(lens, d2, { 0.0, PSFScale::Local });
  PixelPSFGrid uniform = makePixelPSFs(lens, d2, { 0.0, PSFScale::Uniform });
  const PSFMoments l0 = psfMoments(local.psfs[0], 0), l1 = psfMoments(local.psfs[1], 0);
  const PSFMoments u1 = psfMoments(uniform.psfs[1], 0);
  double k00, k01;
  pixelScale(1.0 / 60.0 * M_PI / 180.0, 0, -10, d2, PSFScale::Local, k00, k01);
  const double kU = uniform.scaleX[1];
  EXPECT_NEAR(uniform.scaleX[1], uniform.scaleX[0], 0);
  EXPECT_NEAR(local.scaleX[1] / local.scaleX[0], 1.0 / (c25 * c25), 1e-12);
  EXPECT_NEAR(std::sqrt(l1.varianceX), std::sqrt(std::pow(5.0 * kU / (c25 * c25), 2) +
    (std::pow(kU / (c25 * c25), 2) + 1) / 12), 0.02 * 5.0 * kU / (c25 * c25));
  EXPECT_NEAR(std::sqrt(u1.varianceX), std::sqrt(std::pow(5.0 * kU, 2) + (kU * kU + 1) / 12), 0.02 * 5.0 * kU);
  EXPECT_GT(l1.varianceX, 1.1 * u1.varianceX);
  EXPECT_NEAR(l0.varianceY, l1.varianceY, 1e-9); // same v: same vertical scale
}

TEST(PixelPSF, CommonSupportKeepsAllButEpsAndIsRenormalised)
{
  LensModel lens = test::gaussianLens(3, 3, 2, 81, 3);
  DisplayGeometry d{ 1024, 1024, 40.0 };
  for (double eps : { 0.0, 1e-6, 1e-4, 1e-2 })
  {
    PixelPSFGrid grid = makePixelPSFs(lens, d, { eps, PSFScale::Local });
    ASSERT_EQ(grid.width % 2, 1);
    ASSERT_EQ(grid.height % 2, 1);
    ASSERT_EQ(grid.nodeCount(), lens.nodeCount());
    for (size_t n = 0; n < grid.nodeCount(); ++n)
    {
      EXPECT_GE(grid.energyKept[n], 1.0 - eps - 1e-9) << eps;
      ASSERT_EQ(grid.psfs[n].width, grid.width);
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(sum(grid.psfs[n], c), 1.0, 1e-6);
    }
    // Minimal: one pixel less on either axis would drop more than eps of
    // some PSF (the support is the max of per-PSF minima).
    if (eps > 0 && grid.width > 1)
    {
      bool widthNeeded = false;
      for (size_t n = 0; n < grid.nodeCount() && !widthNeeded; ++n)
      {
        PlanarImage r = resamplePSF(lens.psfs[n], grid.scaleX[n], grid.scaleY[n]);
        int rx, ry;
        energySupport(r, eps, rx, ry);
        widthNeeded = rx == grid.radiusX();
      }
      EXPECT_TRUE(widthNeeded) << eps;
    }
  }
  // eps = 0 drops nothing at all.
  PixelPSFGrid all = makePixelPSFs(lens, d, { 0.0, PSFScale::Local });
  for (double kept : all.energyKept)
    EXPECT_DOUBLE_EQ(kept, 1.0);
}

TEST(PixelPSF, EnergySupportHandValues)
{
  PlanarImage p(7, 5, 1);
  p.at(0, 2, 3) = 0.75f;
  p.at(0, 2, 0) = 0.125f; // 3 columns left of the centre
  p.at(0, 0, 3) = 0.125f; // 2 rows above
  int rx, ry;
  energySupport(p, 0.0, rx, ry);
  EXPECT_EQ(rx, 3);
  EXPECT_EQ(ry, 2);
  energySupport(p, 0.25, rx, ry); // eps/2 = 0.125 per axis may go
  EXPECT_EQ(rx, 0);
  EXPECT_EQ(ry, 0);
  energySupport(p, 0.24, rx, ry);
  EXPECT_EQ(rx, 3);
  EXPECT_EQ(ry, 2);
}

TEST(PixelPSF, BadKnobsAreErrors)
{
  LensModel lens = test::gaussianLens(1, 1, 1, 9);
  EXPECT_THROW(makePixelPSFs(lens, { 0, 0, 40 }), LensError);
  EXPECT_THROW(makePixelPSFs(lens, { 100, 100, 200 }), LensError);
  EXPECT_THROW(makePixelPSFs(lens, { 100, 100, 40 }, { -1.0, PSFScale::Local }), LensError);
  EXPECT_THROW(makePixelPSFs(lens, { 100, 100, 40 }, { 1.0, PSFScale::Local }), LensError);
}

// A field of view so narrow that one PSF sample spans thousands of pixels
// (`apply --fov-h 1e-5`) is refused up front with the sizes and the memory
// limit, before any picture is made (it had ended in std::bad_alloc); a
// grid that fits is made as before, and one refused under a limit below
// its need is made again under the default.
TEST(PixelPSF, PicturesBeyondTheMemoryLimitAreRefusedUpFront)
{
  const LensModel lens = test::gaussianLens(3, 3, 2, 81, 3);
  auto messageOf = [&](const DisplayGeometry& d) {
    try
    {
      makePixelPSFs(lens, d, { 1e-4, PSFScale::Local });
    }
    catch (const LensError& e)
    {
      return std::string(e.what());
    }
    return std::string();
  };
  for (double fov : { 1e-6, 1e-3 })
  {
    const std::string m = messageOf({ 320, 240, fov });
    EXPECT_NE(m.find("at the pixel size of a display 320 px wide over"), std::string::npos) << m;
    EXPECT_NE(m.find("more than the limit"), std::string::npos) << m;
    EXPECT_NE(m.find("--max-memory"), std::string::npos) << m;
  }
  const DisplayGeometry fits{ 1024, 1024, 40.0 };
  EXPECT_EQ(messageOf(fits), "");
  const size_t limit = memoryLimitBytes();
  setMemoryLimitBytes(size_t(1) << 16); // 64 KB: less than 18 pictures of 81 x 81 floats
  const std::string m = messageOf(fits);
  setMemoryLimitBytes(limit);
  EXPECT_NE(m.find("more than the limit of 0 MB"), std::string::npos) << m;
  EXPECT_EQ(messageOf(fits), "");
}
