#include "DistortionWarp.h"
#include "SimdKernels.h"
#include "LensError.h"
#include "TestOptics.h"
#include "TestSimdPaths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <set>
#include <tuple>

using namespace lenssim;

namespace
{
LensDeviation sphere(double F)
{
  LensDeviation::Options o;
  o.prescription = glm::dmat2(F);
  return LensDeviation(o);
}

using test::ProgressiveLens;

// A lens of polycarbonate seen in three colours (610, 550 and 465 nm): one
// deviation per channel, each with the material's dispersion.
std::vector<LensDeviation> polycarbonateChannels(double sphereD, Prism prism)
{
  const LensMaterial m = parseLensMaterial("polycarbonate");
  std::vector<LensDeviation> channels;
  for (double nm : { 610.0, 550.0, 465.0 })
  {
    LensDeviation::Options o;
    o.prescription = glm::dmat2(sphereD);
    o.prism = prism;
    o.scale = dispersionScale(m.index, m.abbe, nm);
    channels.emplace_back(o);
  }
  return channels;
}

// Column (fractional, output pixels) of the brightness centroid of `row`
// between columns lo and hi.
double centroidColumn(const PlanarImage& img, int ch, int row, int lo, int hi)
{
  double m = 0, mc = 0;
  for (int c = lo; c < hi; ++c)
  {
    m += img.at(ch, row, c);
    mc += img.at(ch, row, c) * c;
  }
  return mc / m;
}

// Column where `row` first rises through 0.5 (linear between samples).
double edgeColumn(const PlanarImage& img, int ch, int row)
{
  for (int c = 1; c < img.width; ++c)
    if (img.at(ch, row, c - 1) < 0.5f && img.at(ch, row, c) >= 0.5f)
      return c - 1 + (0.5 - img.at(ch, row, c - 1)) / (img.at(ch, row, c) - img.at(ch, row, c - 1));
  return NAN;
}

// Input pixel coordinates (col, row) of an object direction's tangents, as
// the warp finds them (by the pitch's reciprocal).
glm::dvec2 inputPlace(const DisplayGeometry& in, glm::dvec2 tangent)
{
  const double perTangent = 1 / in.pixelTangent();
  return { tangent.x * perTangent + in.width / 2.0 - 0.5, in.height / 2.0 - 0.5 - tangent.y * perTangent };
}

// The depth fixed point of one output pixel as documented, pixel after
// pixel: from the direction at infinity, the depth at the nearest input
// pixel, along the ray to that depth, until a step moves less than 1e-3
// pixel or finds the depth it left, at most 8 steps; then the depth where it
// stopped.
struct PixelFixedPoint
{
  glm::dvec2 uv;  // input pixel coordinates (col, row) where it stopped
  double depth;   // the depth there
  int steps;      // as counted in WarpStats::maxIterations
  bool unsettled; // 8 steps without settling
};
PixelFixedPoint pixelFixedPoint(const RayToObject& ray, glm::dvec2 te, const PlanarImage& depth, const DisplayGeometry& in)
{
  auto nearest = [](double x, int n) {
    return std::clamp(static_cast<int>(std::lround(x > -1.0 ? std::min(x, double(n)) : -1.0)), 0, n - 1);
  };
  glm::dvec2 uv = inputPlace(in, te);
  double d = INFINITY;
  int step = 0;
  for (; step < 8; ++step)
  {
    const double last = d;
    d = depth.at(0, nearest(uv.y, in.height), nearest(uv.x, in.width));
    if (step > 0 && d == last)
      break;
    const glm::dvec2 next = inputPlace(in, ray.at(d));
    const double moved = glm::dot(next - uv, next - uv);
    uv = next;
    if (moved < 1e-6)
      break;
  }
  d = depth.at(0, nearest(uv.y, in.height), nearest(uv.x, in.width));
  return { uv, d, std::min(step + 1, 8), step == 8 };
}
} // namespace

TEST(DistortionWarp, WithoutALensTheFrameIsUnchanged)
{
  const DisplayGeometry g{ 64, 48, 40.0 };
  PlanarImage colour(64, 48, 3), depth(64, 48, 1);
  for (size_t i = 0; i < colour.data.size(); ++i)
    colour.data[i] = static_cast<float>((i * 7919) % 101) / 100.0f;
  for (size_t i = 0; i < depth.data.size(); ++i)
    depth.data[i] = 0.5f + static_cast<float>(i % 13);
  const LensDeviation none(LensDeviation::Options{});
  PlanarImage c2, d2;
  WarpStats st;
  warpToEyeDirections(colour, depth, g, { &none }, g, c2, d2, &st);
  for (size_t i = 0; i < colour.data.size(); ++i)
    ASSERT_NEAR(c2.data[i], colour.data[i], 1e-6);
  EXPECT_EQ(d2.data, depth.data);
  EXPECT_EQ(st.outsideShare, 0.0);
}

TEST(DistortionWarp, FeaturesSitWhereTheLensFormulaPutsThem)
{
  // A -4 D lens minifies: lines at object angles 10 and 25 degrees appear at
  // atan(tan(angle) / (1 - s F)); the input is rendered with the margin the
  // lens needs, far finer than the output so the line positions are exact.
  const double F = -4.0, s = 0.0255;
  const LensDeviation d = sphere(F);
  const DisplayGeometry out{ 512, 64, 70.0 };
  const double fovIn = requiredInputFov(d, out);
  EXPECT_GT(fovIn, 70.0); // a minus lens shows more of the world
  const DisplayGeometry in{ 4096, 512, fovIn };
  PlanarImage colour(in.width, in.height, 1), depth(in.width, in.height, 1);
  std::fill(depth.data.begin(), depth.data.end(), INFINITY);
  const double p = in.pixelTangent();
  for (double deg : { 10.0, 25.0 })
  {
    const double col = std::tan(deg * M_PI / 180) / p + in.width / 2.0 - 0.5;
    for (int r = 0; r < in.height; ++r)
      for (int c = static_cast<int>(col) - 3; c <= static_cast<int>(col) + 4; ++c)
        colour.at(0, r, c) = static_cast<float>(std::max(0.0, 1 - std::abs(c - col) / 3)); // a tent centred on col
  }
  PlanarImage c2, d2;
  WarpStats st;
  warpToEyeDirections(colour, depth, in, { &d }, out, c2, d2, &st);
  EXPECT_EQ(st.outsideShare, 0.0);
  EXPECT_GT(st.maxFootprintPx, 1.0); // minified: several input pixels per output pixel
  const double po = out.pixelTangent();
  for (double deg : { 10.0, 25.0 })
  {
    const double expectedDeg = std::atan(std::tan(deg * M_PI / 180) / (1 - s * F)) * 180 / M_PI;
    const double guess = std::tan(expectedDeg * M_PI / 180) / po + out.width / 2.0 - 0.5;
    const double c = centroidColumn(c2, 0, 32, static_cast<int>(guess) - 6, static_cast<int>(guess) + 7);
    const double gotDeg = std::atan((c + 0.5 - out.width / 2.0) * po) * 180 / M_PI;
    EXPECT_NEAR(gotDeg, expectedDeg, 0.005 * expectedDeg) << deg;
  }
}

TEST(DistortionWarp, DepthStaysTwoValuedAcrossAnOcclusionEdge)
{
  // A near surface (0.5 m) beside a far one (5 m), seen through the
  // progressive lens (whose deviation varies over the field and with depth):
  // every warped depth is one of the two, never a blend.
  const ProgressiveLens lens;
  const LensDeviation& dev = lens.dev;
  const DisplayGeometry out{ 160, 120, 60.0 };
  const DisplayGeometry in{ 200, 150, requiredInputFov(dev, out) };
  PlanarImage colour(in.width, in.height, 1), depth(in.width, in.height, 1);
  for (int r = 0; r < in.height; ++r)
    for (int c = 0; c < in.width; ++c)
    {
      const bool nearSide = c + r / 3 < in.width / 2;
      depth.at(0, r, c) = nearSide ? 0.5f : 5.0f;
      colour.at(0, r, c) = nearSide ? 1.0f : 0.0f;
    }
  PlanarImage c2, d2;
  WarpStats st;
  warpToEyeDirections(colour, depth, in, { &dev }, out, c2, d2, &st);
  std::set<float> values(d2.data.begin(), d2.data.end());
  EXPECT_EQ(values, (std::set<float>{ 0.5f, 5.0f }));
  EXPECT_GE(st.maxIterations, 2); // the parallax needed the depth
  EXPECT_LE(st.maxIterations, 8);
}

TEST(DistortionWarp, MinifiedDetailIsAveragedNotAliased)
{
  // A one-pixel checkerboard seen through a strong minus lens: each output
  // pixel covers about 2 input pixels, so it must come out near mid-grey;
  // point sampling would keep full contrast (aliasing).
  const LensDeviation d = sphere(-20.0); // 1 / (1 - s F) = 0.66
  const DisplayGeometry out{ 100, 100, 40.0 };
  const DisplayGeometry in{ 200, 200, requiredInputFov(d, out) };
  PlanarImage colour(in.width, in.height, 1), depth(in.width, in.height, 1);
  std::fill(depth.data.begin(), depth.data.end(), INFINITY);
  for (int r = 0; r < in.height; ++r)
    for (int c = 0; c < in.width; ++c)
      colour.at(0, r, c) = static_cast<float>((r + c) % 2);
  PlanarImage c2, d2;
  warpToEyeDirections(colour, depth, in, { &d }, out, c2, d2);
  double worst = 0;
  for (int r = 30; r < 70; ++r)
    for (int c = 30; c < 70; ++c)
      worst = std::max(worst, std::abs(c2.at(0, r, c) - 0.5));
  EXPECT_LT(worst, 0.2);
}

TEST(DistortionWarp, ColourFringesThroughAPolycarbonatePrism)
{
  // 10 prism diopters base out (+x) of polycarbonate, 1024 px over 20
  // degrees: a black-white edge's red and blue images lie 1.014 P / V_d
  // apart (about 10 px), blue deviated more.
  const LensMaterial m = parseLensMaterial("polycarbonate");
  const std::vector<LensDeviation> channels = polycarbonateChannels(0.0, { 10, 0 });
  const DisplayGeometry out{ 1024, 16, 20.0 };
  const DisplayGeometry in{ 2048, 64, requiredInputFov(channels[2], out) };
  PlanarImage colour(in.width, in.height, 3), depth(in.width, in.height, 1);
  std::fill(depth.data.begin(), depth.data.end(), INFINITY);
  // The edge at object tangent 0.1 (seen near the centre through the prism).
  const double edge = 0.1 / in.pixelTangent() + in.width / 2.0;
  for (int ch = 0; ch < 3; ++ch)
    for (int r = 0; r < in.height; ++r)
      for (int c = 0; c < in.width; ++c)
        colour.at(ch, r, c) = c >= edge ? 1.0f : 0.0f;
  PlanarImage c2, d2;
  warpToEyeDirections(colour, depth, in, { &channels[0], &channels[1], &channels[2] }, out, c2, d2);
  const double red = edgeColumn(c2, 0, 8), blue = edgeColumn(c2, 2, 8);
  const double expectedPx = 0.01 * 10 * 1.014 / m.abbe / out.pixelTangent();
  EXPECT_NEAR(expectedPx, 9.8, 0.2);
  EXPECT_NEAR(red - blue, expectedPx, 0.05 * expectedPx); // blue moves further toward the apex (-x)
}

TEST(DistortionWarp, RefusesMismatchedInput)
{
  const DisplayGeometry g{ 8, 8, 30.0 };
  PlanarImage colour(8, 8, 3), depth(8, 4, 1), c2, d2;
  const LensDeviation none(LensDeviation::Options{});
  EXPECT_THROW(warpToEyeDirections(colour, depth, g, { &none }, g, c2, d2), LensError);
  PlanarImage depthOk(8, 8, 1);
  EXPECT_THROW(warpToEyeDirections(colour, depthOk, g, { &none, &none }, g, c2, d2), LensError);
}


namespace
{
// Sparse round blobs over world directions (tangents): one per lattice cell
// of 0.1, jittered, sigma 0.006: features far enough apart to be located
// one by one (the "grid corners" of the test below), smooth enough to be
// located to a small fraction of a pixel.
constexpr double kCell = 0.1, kSigma = 0.006;
glm::dvec2 blobCentre(int i, int j)
{
  const double jx = std::fmod(std::abs(i * 0.6180339887 + j * 0.3247179572), 1.0) - 0.5;
  const double jy = std::fmod(std::abs(i * 0.7548776662 + j * 0.5698402910), 1.0) - 0.5;
  return { (i + 0.5 + 0.4 * jx) * kCell, (j + 0.5 + 0.4 * jy) * kCell };
}
double blobs(double x, double y)
{
  const int i = static_cast<int>(std::floor(x / kCell)), j = static_cast<int>(std::floor(y / kCell));
  double v = 0.1;
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di)
    {
      const glm::dvec2 c = blobCentre(i + di, j + dj);
      v += std::exp(-((x - c.x) * (x - c.x) + (y - c.y) * (y - c.y)) / (2 * kSigma * kSigma));
    }
  return v;
}

// The head turned left by yawDeg about the vertical through the eye's centre
// of rotation: world direction of head direction t (w = R h, R = [[c, s],
// [-s, c]] on (x, z)), and the inverse.
glm::dvec2 headToWorld(glm::dvec2 t, double yawDeg)
{
  const double th = yawDeg * M_PI / 180, c = std::cos(th), s = std::sin(th);
  const double wx = c * t.x + s * -1.0, wz = -s * t.x + c * -1.0;
  return { wx / -wz, t.y / -wz };
}
glm::dvec2 worldToHead(glm::dvec2 w, double yawDeg)
{
  const double th = yawDeg * M_PI / 180, c = std::cos(th), s = std::sin(th);
  const double hx = c * w.x - s * -1.0, hz = s * w.x + c * -1.0;
  return { hx / -hz, w.y / -hz };
}

PlanarImage headFrame(const DisplayGeometry& g, double yawDeg)
{
  PlanarImage p(g.width, g.height, 1);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c)
    {
      const glm::dvec2 w = headToWorld({ g.xTangent(c), g.yTangent(r) }, yawDeg);
      p.at(0, r, c) = static_cast<float>(blobs(w.x, w.y));
    }
  return p;
}

// Centroid (pixels: column, row) of the blob nearest pixel `guess`, over a
// window of +-half pixels, above the background.
glm::dvec2 blobCentroid(const PlanarImage& img, glm::dvec2 guess, int half = 9)
{
  const int c0 = static_cast<int>(std::lround(guess.x)), r0 = static_cast<int>(std::lround(guess.y));
  double m = 0, mx = 0, my = 0;
  for (int r = r0 - half; r <= r0 + half; ++r)
    for (int c = c0 - half; c <= c0 + half; ++c)
    {
      const double v = std::max(0.0, img.at(0, r, c) - 0.1);
      m += v;
      mx += v * c;
      my += v * r;
    }
  return { mx / m, my / m };
}
} // namespace

TEST(DistortionWarp, SwimOfAHeadTurnMatchesTheMap)
{
  // A head yaw of 10 degrees about the eye's centre of rotation, through the
  // progressive lens, which turns with the head. Frames over object
  // directions are warped to eye directions, and features (round blobs at
  // known world directions) are located in the frames before and after the
  // turn, through the lens and with the bare eye. The lens's image motion in
  // excess of the bare eye's must match what the lens's deviation map says
  // (the world point turns with the head in object directions; eyeTangents
  // says where the eye sees it) within 10%, wherever that excess is at least
  // a pixel.
  ProgressiveParams pp;
  const ProgressiveDesign design(pp);
  LensDeviation::Options o;
  o.fittingCrossYMm = pp.fittingCrossYMm;
  o.design = &design;
  const LensDeviation lens(o);
  const DisplayGeometry out{ 640, 640, 70.0 };
  const DisplayGeometry in = marginGeometry(out, requiredMarginPx({ &lens }, out));
  PlanarImage depth(in.width, in.height, 1);
  std::fill(depth.data.begin(), depth.data.end(), INFINITY);
  const double yaw = 10;
  PlanarImage wa, wb, unused;
  warpToEyeDirections(headFrame(in, 0), depth, in, { &lens }, out, wa, unused);
  warpToEyeDirections(headFrame(in, yaw), depth, in, { &lens }, out, wb, unused);
  const PlanarImage bareA = headFrame(out, 0), bareB = headFrame(out, yaw);
  const double p = out.pixelTangent();
  auto pixel = [&](glm::dvec2 t) { return glm::dvec2(t.x / p + out.width / 2.0 - 0.5, out.height / 2.0 - 0.5 - t.y / p); };
  auto inside = [&](glm::dvec2 q) { return q.x > 12 && q.y > 12 && q.x < out.width - 13 && q.y < out.height - 13; };
  std::vector<double> errors;
  for (int j = -7; j <= -1; ++j)  // below the fitting cross: corridor, near zone, lateral zones
    for (int i = -6; i <= 5; ++i)
    {
      const glm::dvec2 world = blobCentre(i, j); // = its head direction before the turn
      const glm::dvec2 oA = world, oB = worldToHead(world, yaw);
      glm::dvec2 tA, tB;
      if (!lens.eyeTangents(oA, tA) || !lens.eyeTangents(oB, tB))
        continue;
      const glm::dvec2 pA = pixel(tA), pB = pixel(tB), qA = pixel(oA), qB = pixel(oB);
      if (!inside(pA) || !inside(pB) || !inside(qA) || !inside(qB))
        continue;
      const glm::dvec2 excess = (pB - pA) - (qB - qA);
      if (glm::length(excess) < 1.0)
        continue; // too small to measure to 10%
      const glm::dvec2 measured =
        (blobCentroid(wb, pB) - blobCentroid(wa, pA)) - (blobCentroid(bareB, qB) - blobCentroid(bareA, qA));
      const double err = glm::length(measured - excess) / glm::length(excess);
      EXPECT_LT(err, 0.10) << "blob " << i << "," << j << ": excess " << excess.x << "," << excess.y
                           << " px from the map, measured " << measured.x << "," << measured.y;
      errors.push_back(err);
    }
  ASSERT_GE(errors.size(), 10u);
  std::sort(errors.begin(), errors.end());
  std::cout << "swim: " << errors.size() << " features, error median " << 100 * errors[errors.size() / 2]
            << "%, worst " << 100 * errors.back() << "% of the motion in excess of the bare eye's\n";
}

TEST(DistortionWarp, TheDepthFixedPointIsThePixelByPixelOne)
{
  // The warp steps every pixel of a row together (four at a time on the
  // vector paths); here the fixed point is run pixel after pixel as
  // documented (pixelFixedPoint), and the warped depth, the steps taken and
  // the unsettled share must be the same, on every SIMD path. 97 columns
  // leave a remainder for the one-at-a-time tail.
  const ProgressiveLens lens;
  const LensDeviation& dev = lens.dev;
  const DisplayGeometry out{ 97, 61, 70.0 };
  const DisplayGeometry in = marginGeometry(out, requiredMarginPx({ &dev }, out));
  PlanarImage colour(in.width, in.height, 1), depth(in.width, in.height, 1);
  // A colour that changes along both axes, so that the bilinear samples
  // show any difference in where a pixel settled (the vector paths' colour
  // must equal the scalar path's to the bit).
  for (int r = 0; r < in.height; ++r)
    for (int c = 0; c < in.width; ++c)
      colour.at(0, r, c) = static_cast<float>(std::sin(0.37 * c) * std::cos(0.23 * r) + 0.001 * c * r);
  std::vector<PlanarImage> scalarColour(3);
  const test::RestorePath restore;
  for (SimdPath path : test::supportedPaths())
  {
    setSimdPath(path);
    // rough: a depth that changes at every pixel (up to 2 m) sends rays far
    // and keeps some unsettled; planes: a near one below a far one, where
    // every pixel settles within a few steps; odd: NaN, nearer than the lens
    // (no ray reaches it), 1e30 m and infinity, side by side.
    for (const int pattern : { 0, 1, 2 })
    {
      const float odd[] = { std::nanf(""), 0.01f, 1e30f, INFINITY, 0.5f, 2.0f, 0.02f };
      for (int r = 0; r < in.height; ++r)
        for (int c = 0; c < in.width; ++c)
          depth.at(0, r, c) = pattern == 0 ? (c < in.width / 3 ? INFINITY : 0.3f + static_cast<float>((r * 31 + c * 17) % 23) * 0.08f)
            : pattern == 1                 ? (r > in.height / 2 ? 0.4f : 3.0f)
                                           : odd[(r * 5 + c * 3) % 7];
      PlanarImage c2, d2;
      WarpStats st;
      warpToEyeDirections(colour, depth, in, { &dev }, out, c2, d2, &st);
      if (path == SimdPath::Scalar)
        scalarColour[pattern] = c2;
      else
        ASSERT_TRUE(std::memcmp(c2.data.data(), scalarColour[pattern].data.data(), c2.data.size() * sizeof(float)) == 0)
          << simdPathName(path) << " pattern " << pattern << ": the colour differs from the scalar path's";

      const double pOut = out.pixelTangent();
      int maxSteps = 0;
      long unsettled = 0, outside = 0;
      for (int r = 0; r < out.height; ++r)
        for (int c = 0; c < out.width; ++c)
        {
          const glm::dvec2 t(out.xTangent(c, pOut), out.yTangent(r, pOut)), te = dev.exitTangents(t);
          const PixelFixedPoint p = pixelFixedPoint(RayToObject(t, te, dev.leverMm()), te, depth, in);
          maxSteps = std::max(maxSteps, p.steps);
          unsettled += p.unsettled;
          outside += p.uv.x < -0.5 || p.uv.y < -0.5 || p.uv.x > in.width - 0.5 || p.uv.y > in.height - 0.5;
          const float want = static_cast<float>(p.depth), got = d2.at(0, r, c);
          ASSERT_TRUE(std::memcmp(&want, &got, sizeof want) == 0)
            << simdPathName(path) << " pattern " << pattern << " " << r << " " << c << ": " << got << " vs " << want;
        }
      EXPECT_EQ(st.maxIterations, maxSteps) << simdPathName(path) << " " << pattern;
      EXPECT_EQ(st.unsettledShare, static_cast<double>(unsettled) / (out.width * out.height))
        << simdPathName(path) << " " << pattern;
      EXPECT_EQ(st.outsideShare, static_cast<double>(outside) / (out.width * out.height))
        << simdPathName(path) << " " << pattern;
      if (pattern == 0)
      {
        EXPECT_GT(unsettled, 0); // the case the bookkeeping is for
      }
      else if (pattern == 1)
      {
        EXPECT_GE(maxSteps, 2); // the near plane needed its depth
        EXPECT_LT(maxSteps, 8);
      }
    }
  }
}

// The rays a row's fixed point starts from, four pixels at a time on the
// vector paths: RayToObject's fields and inputPlace's places, bit for bit,
// on every path, on rows whose width leaves a remainder. (The warp's
// outputs alone would miss a rounding here: a place one unit in the last
// place off rarely moves a nearest pixel or a float colour.)
TEST(DistortionWarp, TheRowsRaysAreRayToObjects)
{
  const ProgressiveLens lens;
  const std::vector<LensDeviation> dispersed = polycarbonateChannels(-4.0, { 3, 1 });
  const test::RestorePath restore;
  for (SimdPath path : test::supportedPaths())
    for (const std::vector<const DeviationModel*>& perChannel :
      { std::vector<const DeviationModel*>{ &lens.dev }, std::vector<const DeviationModel*>{ &dispersed[0], &dispersed[1], &dispersed[2] } })
    {
      setSimdPath(path);
      const DisplayGeometry out{ 71, 23, 65.0 };
      const DisplayGeometry in = marginGeometry(out, requiredMarginPx(perChannel, out));
      const WarpPlan plan = makeWarpPlan(perChannel, in, out);
      const size_t n = static_cast<size_t>(out.width) * out.height;
      const double pOut = out.pixelTangent();
      for (int r = 0; r < out.height; ++r)
      {
        const std::vector<double> laid = warpRowRays(plan, r);
        ASSERT_EQ(laid.size(), 13u * out.width);
        for (int c = 0; c < out.width; ++c)
        {
          const glm::dvec2 te = plan.exit[(perChannel.size() / 2) * n + static_cast<size_t>(r) * out.width + c];
          const RayToObject ray(glm::dvec2(out.xTangent(c, pOut), out.yTangent(r, pOut)), te, plan.leverMm);
          const double* field = reinterpret_cast<const double*>(&ray);
          for (int f = 0; f < 11; ++f)
            ASSERT_EQ(std::memcmp(&laid[f * out.width + c], &field[f], sizeof(double)), 0)
              << simdPathName(path) << " row " << r << " column " << c << " field " << f;
          const glm::dvec2 uv = inputPlace(in, te);
          ASSERT_EQ(std::memcmp(&laid[11 * out.width + c], &uv.x, sizeof(double)), 0) << simdPathName(path) << " " << r << " " << c;
          ASSERT_EQ(std::memcmp(&laid[12 * out.width + c], &uv.y, sizeof(double)), 0) << simdPathName(path) << " " << r << " " << c;
        }
      }
    }
}

// Where a channel's rays meet given depths (a dispersed channel's places,
// and the depth step's arithmetic), four pixels at a time on the vector
// paths: RayToObject::at and inputPlace bit for bit on every path, over
// near, far, infinite, NaN and too-near depths (no ray reaches them).
TEST(DistortionWarp, RaysMeetDepthsWhereRayToObjectSays)
{
  const std::vector<LensDeviation> dispersed = polycarbonateChannels(-4.0, { 3, 1 });
  const std::vector<const DeviationModel*> perChannel{ &dispersed[0], &dispersed[1], &dispersed[2] };
  const DisplayGeometry out{ 71, 19, 65.0 };
  const DisplayGeometry in = marginGeometry(out, requiredMarginPx(perChannel, out));
  const WarpPlan plan = makeWarpPlan(perChannel, in, out);
  const double odd[] = { std::nan(""), 0.001, 1e30, INFINITY, 0.35, 2.0, 0.6, 5.0, 0.0255 };
  const size_t n = static_cast<size_t>(out.width) * out.height;
  const double pOut = out.pixelTangent();
  const test::RestorePath restore;
  for (SimdPath path : test::supportedPaths())
  {
    setSimdPath(path);
    for (int ch = 0; ch < 3; ++ch)
      for (int r = 0; r < out.height; ++r)
      {
        std::vector<double> depths(out.width);
        for (int c = 0; c < out.width; ++c)
          depths[c] = odd[(r * 7 + c * 3 + ch) % 9] + (c % 5) * 0.01;
        const std::vector<double> places = warpRowPlaces(plan, r, ch, depths);
        ASSERT_EQ(places.size(), 2u * out.width);
        for (int c = 0; c < out.width; ++c)
        {
          const glm::dvec2 t(out.xTangent(c, pOut), out.yTangent(r, pOut));
          const glm::dvec2 te = plan.exit[ch * n + static_cast<size_t>(r) * out.width + c];
          const glm::dvec2 uv = inputPlace(in, RayToObject(t, te, plan.leverMm).at(depths[c]));
          ASSERT_EQ(std::memcmp(&places[c], &uv.x, sizeof(double)), 0)
            << simdPathName(path) << " channel " << ch << " row " << r << " column " << c << ": " << places[c] << " vs " << uv.x;
          ASSERT_EQ(std::memcmp(&places[out.width + c], &uv.y, sizeof(double)), 0)
            << simdPathName(path) << " channel " << ch << " row " << r << " column " << c;
        }
      }
  }
}

// An input without the margin the lens needs: a minus lens shows more of
// the world than it holds, and the pixels whose object direction falls
// outside are counted (outsideShare) as pixel by pixel, on every path.
TEST(DistortionWarp, PixelsOutsideTheInputAreCountedOnEveryPath)
{
  const LensDeviation dev = sphere(-6.0);
  const DisplayGeometry out{ 61, 37, 70.0 };
  const DisplayGeometry& in = out;
  PlanarImage colour(in.width, in.height, 3), depth(in.width, in.height, 1);
  for (int r = 0; r < in.height; ++r)
    for (int c = 0; c < in.width; ++c)
    {
      depth.at(0, r, c) = (r + c) % 3 ? 0.5f : 3.0f;
      for (int ch = 0; ch < 3; ++ch)
        colour.at(ch, r, c) = static_cast<float>(c + r + ch) / 100.0f;
    }
  const double pOut = out.pixelTangent();
  long outside = 0;
  for (int r = 0; r < out.height; ++r)
    for (int c = 0; c < out.width; ++c)
    {
      const glm::dvec2 t(out.xTangent(c, pOut), out.yTangent(r, pOut)), te = dev.exitTangents(t);
      const glm::dvec2 uv = pixelFixedPoint(RayToObject(t, te, dev.leverMm()), te, depth, in).uv;
      outside += uv.x < -0.5 || uv.y < -0.5 || uv.x > in.width - 0.5 || uv.y > in.height - 0.5;
    }
  ASSERT_GT(outside, 0);
  ASSERT_LT(outside, static_cast<long>(out.width) * out.height);
  const test::RestorePath restore;
  for (SimdPath path : test::supportedPaths())
  {
    setSimdPath(path);
    PlanarImage c2, d2;
    WarpStats st;
    warpToEyeDirections(colour, depth, in, { &dev }, out, c2, d2, &st);
    EXPECT_EQ(st.outsideShare, static_cast<double>(outside) / (out.width * out.height)) << simdPathName(path);
  }
}

// One deviation per colour channel (a dispersive lens, with prism): each
// dispersed channel's rays on the vector paths must give the scalar path's
// colour to the bit, over near, far, infinite and NaN depths, on a width
// that leaves a remainder.
TEST(DistortionWarp, DispersedChannelsWarpAsOnTheScalarPath)
{
  const std::vector<LensDeviation> channels = polycarbonateChannels(-4.0, { 3, 1 });
  const DisplayGeometry out{ 83, 47, 60.0 };
  const std::vector<const DeviationModel*> per{ &channels[0], &channels[1], &channels[2] };
  const DisplayGeometry in = marginGeometry(out, requiredMarginPx(per, out));
  PlanarImage colour(in.width, in.height, 3), depth(in.width, in.height, 1);
  const float odd[] = { std::nanf(""), 0.01f, 1e30f, INFINITY, 0.35f, 2.0f, 0.6f, 5.0f };
  for (int r = 0; r < in.height; ++r)
    for (int c = 0; c < in.width; ++c)
    {
      depth.at(0, r, c) = odd[(r / 3 + c / 5) % 8];
      for (int ch = 0; ch < 3; ++ch)
        colour.at(ch, r, c) = static_cast<float>(std::sin(0.31 * c + ch) * std::cos(0.17 * r) + 0.002 * c * r);
    }
  const test::RestorePath restore;
  PlanarImage scalarColour, scalarDepth;
  for (SimdPath path : test::supportedPaths())
  {
    setSimdPath(path);
    PlanarImage c2, d2;
    warpToEyeDirections(colour, depth, in, per, out, c2, d2);
    if (path == SimdPath::Scalar)
    {
      scalarColour = c2;
      scalarDepth = d2;
      continue;
    }
    EXPECT_TRUE(std::memcmp(c2.data.data(), scalarColour.data.data(), c2.data.size() * sizeof(float)) == 0)
      << simdPathName(path) << ": the colour differs from the scalar path's";
    EXPECT_TRUE(std::memcmp(d2.data.data(), scalarDepth.data.data(), d2.data.size() * sizeof(float)) == 0)
      << simdPathName(path) << ": the depth differs from the scalar path's";
  }
}

TEST(DistortionWarp, RefilledOutputsEqualFreshOnes)
{
  // A frame loop passes last frame's outputs back in: of another size, or
  // holding other values, they must come back as a fresh warp's, bit for bit.
  const LensDeviation dev = sphere(-3.0);
  const DisplayGeometry out{ 40, 30, 50.0 };
  const DisplayGeometry in = marginGeometry(out, requiredMarginPx({ &dev }, out));
  PlanarImage colour(in.width, in.height, 3), depth(in.width, in.height, 1);
  for (size_t i = 0; i < colour.data.size(); ++i)
    colour.data[i] = static_cast<float>((i * 7919) % 101) / 100.0f;
  for (size_t i = 0; i < depth.data.size(); ++i)
    depth.data[i] = 0.5f + static_cast<float>(i % 13);
  PlanarImage fresh, freshDepth;
  warpToEyeDirections(colour, depth, in, { &dev }, out, fresh, freshDepth);
  for (const auto& [w, h, fill] : { std::tuple{ 40, 30, 7.0f }, std::tuple{ 80, 70, NAN }, std::tuple{ 3, 2, -1.0f } })
  {
    PlanarImage c2(w, h, 3), d2(w, h, 1);
    std::fill(c2.data.begin(), c2.data.end(), fill);
    std::fill(d2.data.begin(), d2.data.end(), fill);
    warpToEyeDirections(colour, depth, in, { &dev }, out, c2, d2);
    ASSERT_EQ(c2.width, 40);
    ASSERT_EQ(c2.height, 30);
    ASSERT_EQ(c2.channels, 3);
    ASSERT_EQ(c2.data.size(), fresh.data.size());
    EXPECT_EQ(std::memcmp(c2.data.data(), fresh.data.data(), fresh.data.size() * sizeof(float)), 0) << w;
    EXPECT_EQ(d2.data, freshDepth.data) << w;
  }
}

TEST(DistortionWarp, TheColourIsTheFootprintMeanPixelByPixel)
{
  // The warp samples colour in passes over a row (footprints, then each
  // dispersed channel's rays, then the samples); here each pixel is done on
  // its own as documented (nu x nv bilinear samples across the footprint,
  // nu = ceil of its width in input pixels, at (a + 0.5) / nu - 0.5 of it;
  // a dispersed channel's samples about its own ray to the warped depth),
  // and every colour must be the same to the bit. The -8 D lens minifies
  // toward the edges (footprints of several samples); dispersed (three
  // deviations) and shared (one for the three channels), it takes both ways
  // through the warp.
  const std::vector<LensDeviation> dispersed = polycarbonateChannels(-8.0, { 3, 1 });
  // On every SIMD path: the vector paths sample four pixels at a time,
  // each lane as many samples as its own footprint (groups whose pixels
  // take different numbers are required below); 53 columns leave a
  // remainder for the scalar tail.
  // The -8 D lens takes 2 x 2 samples everywhere at this size; the
  // progressive lens (a minus distance zone, a plus reading zone) one or two
  // across and down, changing from pixel to pixel.
  const ProgressiveLens progressive;
  const DisplayGeometry out{ 53, 41, 80.0 };
  const test::RestorePath restore;
  for (SimdPath path : test::supportedPaths())
  for (const std::vector<const DeviationModel*> perChannel :
    { std::vector<const DeviationModel*>{ &dispersed[0], &dispersed[1], &dispersed[2] },
      std::vector<const DeviationModel*>{ &dispersed[1] }, std::vector<const DeviationModel*>{ &progressive.dev } })
  {
    const bool minus = perChannel[0] != &progressive.dev;
    setSimdPath(path);
    SCOPED_TRACE(simdPathName(path));
    const DisplayGeometry in = marginGeometry(out, requiredMarginPx(perChannel, out));
    PlanarImage colour(in.width, in.height, 3), depth(in.width, in.height, 1);
    for (size_t i = 0; i < colour.data.size(); ++i)
      colour.data[i] = static_cast<float>((i * 7919) % 1009) / 1008.0f;
    for (int r = 0; r < in.height; ++r)
      for (int c = 0; c < in.width; ++c)
        depth.at(0, r, c) = c < in.width / 4 ? INFINITY : 0.3f + static_cast<float>((r * 31 + c * 17) % 23) * 0.08f;
    const WarpPlan plan = makeWarpPlan(perChannel, in, out);
    PlanarImage c2, d2;
    warpToEyeDirections(plan, colour, depth, c2, d2);

    const double pOut = out.pixelTangent();
    auto bilinear = [&](int ch, double u, double v) {
      u = std::clamp(u, 0.0, in.width - 1.0);
      v = std::clamp(v, 0.0, in.height - 1.0);
      const int c0 = std::min(static_cast<int>(std::floor(u)), in.width - 2);
      const int r0 = std::min(static_cast<int>(std::floor(v)), in.height - 2);
      const double fu = u - c0, fv = v - r0;
      const double top = (1 - fu) * colour.at(ch, r0, c0) + fu * colour.at(ch, r0, c0 + 1);
      const double bottom = (1 - fu) * colour.at(ch, r0 + 1, c0) + fu * colour.at(ch, r0 + 1, c0 + 1);
      return static_cast<float>((1 - fv) * top + fv * bottom);
    };
    const size_t n = static_cast<size_t>(out.width) * out.height;
    int widest = 0, mixedGroups = 0;
    for (int r = 0; r < out.height; ++r)
      for (int c = 0; c < out.width; ++c)
      {
        if (c % 4 == 0 && c + 4 <= out.width)
        {
          const size_t i0 = static_cast<size_t>(r) * out.width + c;
          for (int j = 1; j < 4; ++j)
            if (plan.samples[i0 + j] != plan.samples[i0])
            {
              ++mixedGroups;
              break;
            }
        }
        const size_t i = static_cast<size_t>(r) * out.width + c;
        const glm::dvec2 t(out.xTangent(c, pOut), out.yTangent(r, pOut));
        // The reference channel (the middle one) samples where its fixed
        // point stopped; the others about their own rays to its depth.
        const int ref = static_cast<int>(perChannel.size()) / 2;
        const PixelFixedPoint p = pixelFixedPoint(
          RayToObject(t, plan.exit[ref * n + i], plan.leverMm), plan.exit[ref * n + i], depth, in);
        ASSERT_EQ(d2.at(0, r, c), static_cast<float>(p.depth));
        const glm::dmat2& A = plan.footprint[i];
        const int nu = std::clamp(static_cast<int>(std::ceil(std::abs(A[0][0]) + std::abs(A[1][0]))), 1, 16);
        const int nv = std::clamp(static_cast<int>(std::ceil(std::abs(A[0][1]) + std::abs(A[1][1]))), 1, 16);
        widest = std::max(widest, std::max(nu, nv));
        for (int ch = 0; ch < 3; ++ch)
        {
          const glm::dvec2 uv = perChannel.size() == 1 || ch == ref
            ? p.uv
            : inputPlace(in, RayToObject(t, plan.exit[ch * n + i], plan.leverMm).at(p.depth));
          double sum = 0;
          for (int b = 0; b < nv; ++b)
            for (int a = 0; a < nu; ++a)
            {
              const glm::dvec2 off = A * glm::dvec2((a + 0.5) / nu - 0.5, (b + 0.5) / nv - 0.5);
              sum += bilinear(ch, uv.x + off.x, uv.y + off.y);
            }
          ASSERT_EQ(c2.at(ch, r, c), static_cast<float>(sum / (nu * nv)))
            << perChannel.size() << " deviation(s), channel " << ch << " at " << r << " " << c;
        }
      }
    EXPECT_GE(widest, 2) << "the lens must minify somewhere for the footprints to be tested";
    if (!minus)
      EXPECT_GT(mixedGroups, 0) << "some four neighbours must take different numbers of samples";
  }
}

TEST(DistortionWarp, ThePlanHoldsEveryPixelsDeviation)
{
  // The plan's arrays are not zeroed before they are filled (WrittenAfter):
  // every entry must be the deviation's own value for its pixel, bit for
  // bit, so that none is left unset. Three dispersed channels; the footprint
  // from the middle one.
  // The lens itself and its stored map (which makes the plan's rows by
  // locating cells once a column, exitTangentsOnRow).
  const std::vector<LensDeviation> devs = polycarbonateChannels(-4.0, { 2, -1 });
  const DeviationMap map = sampleDeviationMap({ &devs[0], &devs[1], &devs[2] }, { 610, 550, 465 }, 50, 1.0);
  const SampledDeviation s0(map, 0), s1(map, 1), s2(map, 2);
  for (const std::vector<const DeviationModel*>& perChannel :
    { std::vector<const DeviationModel*>{ &devs[0], &devs[1], &devs[2] }, std::vector<const DeviationModel*>{ &s0, &s1, &s2 } })
  {
    SCOPED_TRACE(perChannel[0] == &s0 ? "stored map" : "lens");
    const DisplayGeometry out{ 61, 47, 70.0 };
    const DisplayGeometry in = marginGeometry(out, requiredMarginPx(perChannel, out));
    const WarpPlan plan = makeWarpPlan(perChannel, in, out);
    const size_t n = static_cast<size_t>(out.width) * out.height;
    ASSERT_EQ(plan.exit.size(), 3 * n);
    ASSERT_EQ(plan.footprint.size(), n);
    ASSERT_EQ(plan.samples.size(), n);
    double widest = 0;
    const double pOut = out.pixelTangent(), scale = pOut / in.pixelTangent();
    for (int r = 0; r < out.height; ++r)
      for (int c = 0; c < out.width; ++c)
      {
        const size_t i = static_cast<size_t>(r) * out.width + c;
        const glm::dvec2 t(out.xTangent(c, pOut), out.yTangent(r, pOut));
        for (size_t ch = 0; ch < 3; ++ch)
        {
          const glm::dvec2 e = perChannel[ch]->exitTangents(t);
          ASSERT_EQ(plan.exit[ch * n + i].x, e.x) << ch << " at " << r << " " << c;
          ASSERT_EQ(plan.exit[ch * n + i].y, e.y) << ch << " at " << r << " " << c;
        }
        // Input pixels per output pixel: x columns as they are, y flipped
        // (rows grow downward in both pictures).
        const glm::dmat2 J = perChannel[1]->deviationJacobian(t) * scale;
        const glm::dmat2& A = plan.footprint[i];
        ASSERT_EQ(A[0][0], J[0][0]) << r << " " << c;
        ASSERT_EQ(A[0][1], -J[0][1]) << r << " " << c;
        ASSERT_EQ(A[1][0], -J[1][0]) << r << " " << c;
        ASSERT_EQ(A[1][1], J[1][1]) << r << " " << c;
        // The colour samples across and down: the ceiling of the footprint's
        // sides, 1 to 16.
        const double fu = std::abs(A[0][0]) + std::abs(A[1][0]), fv = std::abs(A[0][1]) + std::abs(A[1][1]);
        widest = std::max(widest, std::max(fu, fv));
        ASSERT_EQ(plan.samples[i][0], std::clamp(static_cast<int>(std::ceil(fu)), 1, 16)) << r << " " << c;
        ASSERT_EQ(plan.samples[i][1], std::clamp(static_cast<int>(std::ceil(fv)), 1, 16)) << r << " " << c;
      }
    EXPECT_EQ(plan.maxFootprintPx, std::floor(widest * 1000) / 1000);
    EXPECT_GT(widest, 1.0) << "the lens must minify somewhere for the counts to be tested";
  }
}
