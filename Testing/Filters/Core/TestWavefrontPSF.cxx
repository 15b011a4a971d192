// The wavefront-to-PSF generator against analytic optics (brief section 4).
#include "PSFMoments.h"
#include "WavefrontPSF.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

namespace
{
constexpr double kArcmin = M_PI / (180.0 * 60.0);

double total(const PlanarImage& p)
{
  double s = 0;
  for (float v : p.data)
    s += v;
  return s;
}

// Radius (in samples) inside which `fraction` of the energy lies, about the
// picture's centre, from a finely sub-sampled encircled-energy curve.
double encircledRadius(const PlanarImage& p, double fraction)
{
  const double cx = (p.width - 1) / 2.0, cy = (p.height - 1) / 2.0;
  const int sub = 8;
  std::vector<std::pair<double, double>> pts;
  for (int r = 0; r < p.height; ++r)
    for (int c = 0; c < p.width; ++c)
    {
      const double v = p.at(0, r, c) / (sub * sub);
      if (v == 0)
        continue;
      for (int a = 0; a < sub; ++a)
        for (int b = 0; b < sub; ++b)
          pts.emplace_back(std::hypot(c - cx + (b + 0.5) / sub - 0.5, r - cy + (a + 0.5) / sub - 0.5), v);
    }
  std::sort(pts.begin(), pts.end());
  double acc = 0;
  for (const auto& [rad, v] : pts)
  {
    acc += v;
    if (acc >= fraction)
      return rad;
  }
  return pts.back().first;
}
} // namespace

TEST(WavefrontPSF, PerfectPupilGivesAiryFirstDarkRing)
{
  // 3 mm, 550 nm: first zero at 1.22 lambda / D = 0.77 arcmin.
  Wavefront w;
  w.pupilDiameterMm = 3.0;
  const double pitch = 0.02 * kArcmin;
  PlanarImage p = computePSF(w, 550, { pitch, 121, 121 }, PSFModel::Diffraction);
  const int c = 60;
  // First local minimum along the row through the centre, refined by a
  // parabola through its neighbours.
  int k = c + 1;
  while (k + 1 < p.width && p.at(0, c, k + 1) < p.at(0, c, k))
    ++k;
  const double a = p.at(0, c, k - 1), b = p.at(0, c, k), d = p.at(0, c, k + 1);
  const double offset = 0.5 * (a - d) / (a - 2 * b + d);
  const double ringArcmin = (k - c + offset) * 0.02;
  const double expected = 1.22 * 550e-9 / 3e-3 / kArcmin;
  EXPECT_NEAR(expected, 0.77, 0.005);
  EXPECT_NEAR(ringArcmin, expected, 0.02 * expected);
  EXPECT_NEAR(total(p), 1.0, 1e-5);
  // Rotationally symmetric: the column gives the same ring.
  EXPECT_NEAR(p.at(0, c + (k - c), c), p.at(0, c, k), 1e-6);
}

TEST(WavefrontPSF, LargeDefocusGivesTheGeometricDisk)
{
  // 4 mm pupil, E = 3 D: disk of angular diameter D |E| = 12 mrad.
  for (double E : { 3.0, -3.0 })
  {
    Wavefront w;
    w.pupilDiameterMm = 4.0;
    w.focusError = glm::dmat2(E);
    const double pitch = 0.5 * kArcmin;
    PlanarImage p = computePSF(w, 550, { pitch, 111, 111 }, PSFModel::Diffraction);
    const double r84 = encircledRadius(p, 0.84) * pitch;
    const double expected = std::sqrt(0.84) * 4e-3 * std::abs(E) / 2;
    // Diffraction pulls the 84% radius in by about 3% at 3 D (the defocused
    // pupil's Fresnel rings put more light near the centre; measured -3.3%,
    // see Documentation/Optics.md); the bound is the 5%.
    EXPECT_NEAR(r84, expected, 0.05 * expected) << E;
    EXPECT_NEAR(total(p), 1.0, 1e-5);
  }
}

TEST(WavefrontPSF, GeometricDefocusIsAUniformDiskOfTheGeometricSize)
{
  Wavefront w;
  w.pupilDiameterMm = 4.0;
  w.focusError = glm::dmat2(2.0);
  const double pitch = 0.5 * kArcmin;
  PlanarImage p = computePSF(w, 550, { pitch, 81, 81 }, PSFModel::Geometric);
  const double radius = 4e-3 * 2.0 / 2 / pitch; // 27.5 samples
  double inside = 0, inner = 0, innerSq = 0;
  int innerCount = 0;
  for (int r = 0; r < p.height; ++r)
    for (int c = 0; c < p.width; ++c)
    {
      const double d = std::hypot(c - 40.0, r - 40.0), v = p.at(0, r, c);
      if (d <= radius + 0.75)
        inside += v;
      if (d < radius - 2)
      {
        inner += v;
        innerSq += v * v;
        ++innerCount;
      }
    }
  EXPECT_GT(inside, 0.9999);
  const double mean = inner / innerCount;
  const double sd = std::sqrt(innerSq / innerCount - mean * mean);
  EXPECT_LT(sd / mean, 0.05); // uniform within binning noise
  EXPECT_NEAR(mean, 1.0 / (M_PI * radius * radius), 0.03 * mean);
  EXPECT_NEAR(encircledRadius(p, 0.84), std::sqrt(0.84) * radius, 0.02 * radius);
}

TEST(WavefrontPSF, CylinderAtNinetyStreaksHorizontally)
{
  // The focus error of +2.00 DC x 90 on an eye focused at infinity.
  Wavefront w;
  w.focusError = glm::dmat2(2.0, 0.0, 0.0, 0.0);
  PlanarImage p = computePSF(w, 550, { 1.0 * kArcmin, 61, 61 }, PSFModel::Diffraction);
  const PSFMoments m = psfMoments(p, 0);
  EXPECT_GT(m.varianceX, 20 * m.varianceY);
}

TEST(WavefrontPSF, FlippingTheWavefrontTurnsThePSFBy180Degrees)
{
  for (int size : { 41, 40 })
  {
    Wavefront w;
    w.focusError = glm::dmat2(0.7, 0.3, 0.3, -0.2);
    w.zernikeUm = { { 7, 0.4 }, { 8, -0.3 }, { 9, 0.2 } }; // coma and trefoil: odd terms
    Wavefront neg = w;
    neg.focusError = -w.focusError;
    for (auto& [j, c] : neg.zernikeUm)
      c = -c;
    const PSFSampling s{ 0.8 * kArcmin, size, size };
    PlanarImage a = computePSF(w, 550, s, PSFModel::Diffraction);
    PlanarImage b = computePSF(neg, 550, s, PSFModel::Diffraction);
    double peak = 0, diff = 0, asym = 0;
    for (int r = 0; r < size; ++r)
      for (int c = 0; c < size; ++c)
      {
        peak = std::max(peak, static_cast<double>(a.at(0, r, c)));
        diff = std::max(diff, std::abs(static_cast<double>(a.at(0, r, c)) - b.at(0, size - 1 - r, size - 1 - c)));
        asym = std::max(asym, std::abs(static_cast<double>(a.at(0, r, c)) - b.at(0, r, c)));
      }
    EXPECT_LT(diff, 1e-4 * peak) << size;
    EXPECT_GT(asym, 0.05 * peak) << size; // the PSF is not symmetric, so the test means something
    // Even terms alone: no change.
    Wavefront even;
    even.focusError = glm::dmat2(1.0, 0.2, 0.2, 0.5);
    Wavefront evenNeg = even;
    evenNeg.focusError = -even.focusError;
    PlanarImage e1 = computePSF(even, 550, s, PSFModel::Diffraction);
    PlanarImage e2 = computePSF(evenNeg, 550, s, PSFModel::Diffraction);
    double d2 = 0;
    for (size_t i = 0; i < e1.data.size(); ++i)
      d2 = std::max(d2, std::abs(static_cast<double>(e1.data[i]) - e2.data[i]));
    EXPECT_LT(d2, 1e-4 * peak);
  }
}

TEST(WavefrontPSF, ComaPointsTheRightWay)
{
  // Positive horizontal coma (OSA 8, wearer's frame): the slope of Z8 at the
  // pupil's horizontal edge is positive, so the flare lies to +x (right).
  Wavefront w;
  w.zernikeUm = { { 8, 0.5 } };
  PlanarImage p = computePSF(w, 550, { 0.5 * kArcmin, 61, 61 }, PSFModel::Geometric);
  const PSFMoments m = psfMoments(p, 0);
  EXPECT_GT(m.centroidX, 0.5);
  EXPECT_NEAR(m.centroidY, 0.0, 0.05);
}

TEST(WavefrontPSF, EvenSizedPSFIsCentredBetweenSamples)
{
  Wavefront w;
  w.focusError = glm::dmat2(1.5);
  PlanarImage p = computePSF(w, 550, { 1.0 * kArcmin, 40, 40 }, PSFModel::Diffraction);
  const PSFMoments m = psfMoments(p, 0);
  EXPECT_NEAR(m.centroidX, 0.0, 1e-3);
  EXPECT_NEAR(m.centroidY, 0.0, 1e-3);
  EXPECT_NEAR(p.at(0, 19, 19), p.at(0, 20, 20), 1e-6);
}
