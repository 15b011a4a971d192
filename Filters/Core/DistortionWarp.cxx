#include "DistortionWarp.h"

#include "LensError.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>

namespace lenssim
{
namespace
{
// Bilinear sampling at input pixel coordinates (u, v) = (col, row), edges
// clamped: where and how much, found once for every colour channel.
struct Bilinear
{
  size_t i00, i01, i10, i11;
  double fu, fv;
  Bilinear(int w, int h, double u, double v)
  {
    u = std::clamp(u, 0.0, w - 1.0);
    v = std::clamp(v, 0.0, h - 1.0);
    const int c0 = std::min(static_cast<int>(u), std::max(0, w - 2)), r0 = std::min(static_cast<int>(v), std::max(0, h - 2));
    const int c1 = std::min(c0 + 1, w - 1), r1 = std::min(r0 + 1, h - 1);
    fu = u - c0;
    fv = v - r0;
    i00 = static_cast<size_t>(r0) * w + c0;
    i01 = static_cast<size_t>(r0) * w + c1;
    i10 = static_cast<size_t>(r1) * w + c0;
    i11 = static_cast<size_t>(r1) * w + c1;
  }
  float operator()(const float* plane) const
  {
    const double top = (1 - fu) * plane[i00] + fu * plane[i01];
    const double bottom = (1 - fu) * plane[i10] + fu * plane[i11];
    return static_cast<float>((1 - fv) * top + fv * bottom);
  }
};
// std::lround for the pixel lookups, where a negative value clamps to 0
// anyway: the same integer for every u >= 0, without the library call.
inline int roundIndex(double u)
{
  const double f = std::floor(u);
  return static_cast<int>(f) + (u - f >= 0.5 ? 1 : 0);
}
// Where sample a of n across a footprint sits, in footprints from its
// centre: (a + 0.5) / n - 0.5, for n = 1 to 16 (at compile time, in the
// same double arithmetic).
struct SampleTable
{
  double at[17][16] = {};
};
constexpr SampleTable makeSampleTable()
{
  SampleTable t{};
  for (int n = 1; n <= 16; ++n)
    for (int a = 0; a < n; ++a)
      t.at[n][a] = (a + 0.5) / n - 0.5;
  return t;
}
constexpr SampleTable kSampleTable = makeSampleTable();
constexpr const auto& kSampleAt = kSampleTable.at;

template <typename T>
void atomicMax(std::atomic<T>& a, T v)
{
  T prev = a.load();
  while (v > prev && !a.compare_exchange_weak(prev, v))
  {
  }
}
} // namespace

WarpPlan makeWarpPlan(const std::vector<const DeviationModel*>& perChannel, const DisplayGeometry& in,
  const DisplayGeometry& out)
{
  if (perChannel.empty())
    throw LensError("warp: expected one lens deviation, or one per colour channel");
  WarpPlan plan;
  plan.input = in;
  plan.output = out;
  plan.channels = static_cast<int>(perChannel.size());
  // The reference channel (the middle one: 550 nm of 610/550/465) finds the
  // depth and sets the footprint; the others differ only in their deviation.
  const DeviationModel& ref = *perChannel[perChannel.size() / 2];
  plan.leverMm = ref.leverMm();
  const size_t n = static_cast<size_t>(out.width) * out.height;
  plan.exit.resize(n * perChannel.size());
  plan.footprint.resize(n);
  const double scale = out.pixelTangent() / in.pixelTangent();
  const double pOut = out.pixelTangent();
  plan.samples.resize(n);
  std::atomic<long> maxFootprintMilli{ 0 };
  tbb::parallel_for(tbb::blocked_range<int>(0, out.height), [&](const tbb::blocked_range<int>& rows) {
    double localFoot = 0;
    for (int r = rows.begin(); r < rows.end(); ++r)
      for (int c = 0; c < out.width; ++c)
      {
        const size_t i = static_cast<size_t>(r) * out.width + c;
        const glm::dvec2 t(out.xTangent(c, pOut), out.yTangent(r, pOut));
        for (size_t ch = 0; ch < perChannel.size(); ++ch)
          plan.exit[ch * n + i] = perChannel[ch]->exitTangents(t);
        // Object tangents per eye tangent, as input pixels per output pixel:
        // a step of one output column is +p in x; one row down is -p in y;
        // input rows grow downward too.
        const glm::dmat2 J = ref.deviationJacobian(t) * scale;
        const glm::dmat2 A(J[0][0], -J[0][1], -J[1][0], J[1][1]);
        plan.footprint[i] = A;
        // The colour samples across and down it, and the largest footprint.
        const double fu = std::abs(A[0][0]) + std::abs(A[1][0]); // input columns per output pixel
        const double fv = std::abs(A[0][1]) + std::abs(A[1][1]); // input rows per output pixel
        localFoot = std::max(localFoot, std::max(fu, fv));
        plan.samples[i] = { static_cast<uint8_t>(std::clamp(static_cast<int>(std::ceil(fu)), 1, 16)),
          static_cast<uint8_t>(std::clamp(static_cast<int>(std::ceil(fv)), 1, 16)) };
      }
    atomicMax(maxFootprintMilli, static_cast<long>(localFoot * 1000));
  });
  plan.maxFootprintPx = maxFootprintMilli / 1000.0;
  return plan;
}

void warpToEyeDirections(const WarpPlan& plan, const PlanarImage& colour, const PlanarImage& depth,
  PlanarImage& colourOut, PlanarImage& depthOut, WarpStats* stats)
{
  const DisplayGeometry& in = plan.input;
  const DisplayGeometry& out = plan.output;
  if (colour.width != in.width || colour.height != in.height || depth.width != in.width ||
    depth.height != in.height || depth.channels != 1)
    throw LensError("warp: colour and depth must match the input geometry, depth with one channel");
  if (plan.channels != 1 && plan.channels != colour.channels)
    throw LensError("warp: expected one lens deviation, or one per colour channel");
  const double pIn = in.pixelTangent(), pOut = out.pixelTangent();
  // Every output sample is written below: a caller's buffers of the last
  // frame are refilled in place.
  colourOut.reshape(out.width, out.height, colour.channels);
  depthOut.reshape(out.width, out.height, 1);
  const size_t n = static_cast<size_t>(out.width) * out.height;
  const int refChannel = plan.channels / 2;
  // By the pitch's reciprocal: a pixel takes five or more of these, and
  // divisions were the warp's bottleneck (the two ways differ by a rounding).
  const double perTangent = 1 / pIn;
  auto toInput = [&](glm::dvec2 t, double& u, double& v) {
    u = t.x * perTangent + in.width / 2.0 - 0.5;
    v = in.height / 2.0 - 0.5 - t.y * perTangent;
  };
  auto depthAt = [&](double u, double v) {
    // Far outside (a ray that misses the input by more than int's range,
    // or NaN) clamps before rounding.
    auto near = [](double x, int n) { return std::clamp(roundIndex(x > -1.0 ? std::min(x, double(n)) : -1.0), 0, n - 1); };
    const int c = near(u, in.width), r = near(v, in.height);
    return static_cast<double>(depth.at(0, r, c));
  };
  std::atomic<long> outside{ 0 }, unsettled{ 0 };
  std::atomic<int> maxIt{ 0 };
  tbb::parallel_for(tbb::blocked_range<int>(0, out.height), [&](const tbb::blocked_range<int>& rows) {
    int localIt = 0;
    long localOutside = 0, localUnsettled = 0;
    // The depth fixed point runs a row at a time, one step for every pixel
    // still moving before the next step: a pixel's steps are a chain of a
    // lookup, a square root and two divisions, each waiting on the last,
    // while the pixels of a row are independent, so the processor overlaps
    // their chains. (Pixel after pixel it waited on each chain: the fixed
    // point was most of the warp.) Each pixel takes the same steps as it
    // would alone (TheDepthFixedPointIsThePixelByPixelOne).
    const int W = out.width;
    std::vector<RayToObject> rays;
    rays.reserve(static_cast<size_t>(W));
    std::vector<double> us(W), vs(W), ds(W);
    std::vector<int> its(W), moving(W);
    std::vector<char> settledAt(W);
    std::vector<double> uc(W), vc(W);
    std::vector<const float*> planes(static_cast<size_t>(colour.channels));
    for (int ch = 0; ch < colour.channels; ++ch)
      planes[ch] = colour.channel(ch);
    const bool shared = plan.channels == 1;
    const int together = shared ? std::min(colour.channels, 4) : 0;
    for (int r = rows.begin(); r < rows.end(); ++r)
    {
      rays.clear();
      const double ty = out.yTangent(r, pOut);
      for (int c = 0; c < W; ++c)
      {
        const size_t i = static_cast<size_t>(r) * W + c;
        const glm::dvec2 te = plan.exit[refChannel * n + i];
        // The depth fixed point, from the object direction at infinity.
        toInput(te, us[c], vs[c]);
        ds[c] = INFINITY;
        rays.emplace_back(glm::dvec2(out.xTangent(c, pOut), ty), te, plan.leverMm);
        its[c] = 8;
        settledAt[c] = 0;
        moving[c] = c;
      }
      int left = W;
      for (int it = 0; it < 8 && left > 0; ++it)
      {
        int kept = 0;
        for (int k = 0; k < left; ++k)
        {
          const int c = moving[k];
          const double last = ds[c];
          const double d = depthAt(us[c], vs[c]);
          ds[c] = d;
          // The depth of the step before: this step would land where that
          // one did, on (u, v) itself (a move of 0): stop as it would, with
          // the same result, without the ray (most pixels settle so on
          // their second step).
          if (it > 0 && d == last)
          {
            settledAt[c] = 1;
            its[c] = it;
            continue;
          }
          double un, vn;
          toInput(rays[c].at(d), un, vn);
          const double du = un - us[c], dv = vn - vs[c];
          us[c] = un;
          vs[c] = vn;
          if (du * du + dv * dv < 1e-6) // moved less than 1e-3 pixel
          {
            its[c] = it;
            continue;
          }
          moving[kept++] = c;
        }
        left = kept;
      }
      // The colour in passes over the row, for the same reason: first each
      // pixel's depth, then per channel the rays of the dispersed channels
      // (a square root and divisions each, now side by side), then the
      // samples. Each value is computed as pixel by pixel, in the same
      // order, so the result is the same to the bit.
      for (int c = 0; c < W; ++c)
      {
        const int it = its[c];
        const double u = us[c], v = vs[c];
        if (!settledAt[c])
          ds[c] = depthAt(u, v);
        localIt = std::max(localIt, std::min(it + 1, 8));
        if (it == 8)
          ++localUnsettled;
        if (u < -0.5 || v < -0.5 || u > in.width - 0.5 || v > in.height - 0.5)
          ++localOutside;
        depthOut.at(0, r, c) = static_cast<float>(ds[c]);
      }
      // Colour over the footprint: nu x nv bilinear samples (one where the
      // lens does not minify), their counts from the plan, their offsets
      // from (u, v) the same for every channel.
      const std::array<uint8_t, 2>* sides = plan.samples.data() + static_cast<size_t>(r) * W;
      const glm::dmat2* footprints = plan.footprint.data() + static_cast<size_t>(r) * W;
      auto forEachSample = [&](int c, auto f) {
        const int nu = sides[c][0], nv = sides[c][1];
        const glm::dmat2& A = footprints[c];
        for (int b = 0; b < nv; ++b)
          for (int a = 0; a < nu; ++a)
            f(A * glm::dvec2(kSampleAt[nu][a], kSampleAt[nv][b]));
        return static_cast<double>(nu * nv);
      };
      // One deviation for all channels: each sample's place is found once
      // for them all; per-channel deviations sample each channel apart.
      for (int c = 0; c < W && together; ++c)
      {
        double acc[4] = { 0, 0, 0, 0 };
        const double samples = forEachSample(c, [&](glm::dvec2 o) {
          const Bilinear at(in.width, in.height, us[c] + o.x, vs[c] + o.y);
          for (int ch = 0; ch < together; ++ch)
            acc[ch] += at(planes[ch]);
        });
        for (int ch = 0; ch < together; ++ch)
          colourOut.at(ch, r, c) = static_cast<float>(acc[ch] / samples);
      }
      for (int ch = together; ch < colour.channels; ++ch)
      {
        const bool own = !shared && ch != refChannel;
        if (own)
          for (int c = 0; c < W; ++c)
          {
            const size_t i = static_cast<size_t>(r) * W + c;
            toInput(RayToObject(glm::dvec2(out.xTangent(c, pOut), ty), plan.exit[ch * n + i], plan.leverMm).at(ds[c]),
              uc[c], vc[c]);
          }
        const double* bu = own ? uc.data() : us.data();
        const double* bv = own ? vc.data() : vs.data();
        float* row = colourOut.channel(ch) + static_cast<size_t>(r) * W;
        for (int c = 0; c < W; ++c)
        {
          double sum = 0;
          const double samples = forEachSample(
            c, [&](glm::dvec2 o) { sum += Bilinear(in.width, in.height, bu[c] + o.x, bv[c] + o.y)(planes[ch]); });
          row[c] = static_cast<float>(sum / samples);
        }
      }
    }
    outside += localOutside;
    unsettled += localUnsettled;
    atomicMax(maxIt, localIt);
  });
  if (stats)
  {
    stats->outsideShare = static_cast<double>(outside) / static_cast<double>(n);
    stats->maxIterations = maxIt;
    stats->unsettledShare = static_cast<double>(unsettled) / static_cast<double>(n);
    stats->maxFootprintPx = plan.maxFootprintPx;
  }
}

void warpToEyeDirections(const PlanarImage& colour, const PlanarImage& depth, const DisplayGeometry& in,
  const std::vector<const DeviationModel*>& perChannel, const DisplayGeometry& out, PlanarImage& colourOut,
  PlanarImage& depthOut, WarpStats* stats)
{
  // The plan refuses no deviation, the warp a count that fits no channel.
  warpToEyeDirections(makeWarpPlan(perChannel, in, out), colour, depth, colourOut, depthOut, stats);
}

namespace
{
// Calls f(exit tangents) for lines of sight along the border of a rectangle
// of half-tangents (xMax, yMax), 65 points a side, through each deviation.
template <typename F>
void alongBorder(const std::vector<const DeviationModel*>& perChannel, double xMax, double yMax, F f)
{
  const int n = 64;
  for (const DeviationModel* d : perChannel)
    for (int k = 0; k <= n; ++k)
    {
      const double a = -1 + 2.0 * k / n;
      for (const glm::dvec2 t : { glm::dvec2(a * xMax, yMax), glm::dvec2(a * xMax, -yMax), glm::dvec2(xMax, a * yMax),
             glm::dvec2(-xMax, a * yMax) })
        f(d->exitTangents(t));
    }
}
} // namespace

int requiredMarginPx(const std::vector<const DeviationModel*>& perChannel, const DisplayGeometry& out)
{
  const double p = out.pixelTangent();
  const double xMax = out.width / 2.0 * p, yMax = out.height / 2.0 * p;
  double excess = 0; // beyond the output's own edge, in tangent units
  alongBorder(perChannel, xMax, yMax,
    [&](glm::dvec2 o) { excess = std::max({ excess, std::abs(o.x) - xMax, std::abs(o.y) - yMax }); });
  return static_cast<int>(std::ceil((excess + 0.01 * std::max(xMax, yMax)) / p)) + 2;
}

DisplayGeometry marginGeometry(const DisplayGeometry& out, int margin)
{
  const int w = out.width + 2 * margin, h = out.height + 2 * margin;
  return { w, h, 2 * std::atan(w * out.pixelTangent() / 2) * 180 / M_PI };
}

StoredDeviation storedDeviation(const LensModel& lens, int channels)
{
  StoredDeviation s;
  if (!lens.deviation)
    return s;
  const DeviationMap& map = *lens.deviation;
  const bool each = static_cast<int>(map.channels()) == channels && channels > 1;
  s.models.reserve(each ? channels : 1);
  if (each)
    for (int c = 0; c < channels; ++c)
      s.models.emplace_back(map, c);
  else
    s.models.emplace_back(map, map.channels() / 2);
  for (const auto& m : s.models)
    s.perChannel.push_back(&m);
  return s;
}

double requiredInputFov(const DeviationModel& d, const DisplayGeometry& out, double marginPx)
{
  // The largest horizontal and vertical object tangent any output pixel's
  // border reaches, at infinity; the input is square-pixelled with the
  // output's aspect, so its horizontal field must hold both.
  const double aspect = static_cast<double>(out.width) / out.height;
  const double p = out.pixelTangent();
  double need = 0;
  alongBorder({ &d }, out.width / 2.0 * p + marginPx * p, out.height / 2.0 * p + marginPx * p,
    [&](glm::dvec2 o) { need = std::max({ need, std::abs(o.x), std::abs(o.y) * aspect }); });
  return std::min(179.0, 2 * std::atan(need) * 180 / M_PI);
}
} // namespace lenssim
