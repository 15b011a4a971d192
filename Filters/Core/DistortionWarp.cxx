#include "DistortionWarp.h"

#include "LensError.h"
#include "SimdKernels.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>

#ifdef LENSSIM_X86
#include <immintrin.h>
#endif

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

// Input pixel coordinates (u, v) = (col, row) of an object direction's
// tangents t, on an input of w x h pixels whose pitch's reciprocal is
// perTangent.
inline void inputPlace(glm::dvec2 t, double perTangent, int w, int h, double& u, double& v)
{
  u = t.x * perTangent + w / 2.0 - 0.5;
  v = h / 2.0 - 0.5 - t.y * perTangent;
}

// The nearest input pixel's index along an axis of n pixels, clamped; far
// outside (a ray that misses the input by more than int's range, or NaN)
// clamps before rounding.
inline int nearestIndex(double x, int n)
{
  return std::clamp(roundIndex(x > -1.0 ? std::min(x, double(n)) : -1.0), 0, n - 1);
}

// One step of the depth fixed point for the pixels of a row still moving
// (warpToEyeDirections): each looks up the depth at its place, stops where
// it finds the depth it left, else moves along its ray to that depth and
// stops where the move is below 1e-3 pixel. The pixels that still move stay
// in `moving`, in order; the function returns how many.
struct DepthSteps
{
  // The vector step (byField) reads the rays by field, a column each
  // (RayToObject's doubles in its order: L, D, a, b, LL, te); the scalar
  // step reads them whole, one per column.
  bool byField;
  const RayToObject* rays;
  const double* const* rayFields;
  double *us, *vs, *ds;    // per column: the place (input col, row) and the depth last found there
  int* its;                // the step a pixel stopped at
  char* settledAt;         // it stopped on finding the depth it left (ds holds the depth there)
  const float* depth;      // the input depth picture, width x height
  int width, height;
  double perTangent;
};

int depthStepsScalar(const DepthSteps& s, int it, int* moving, int left)
{
  int kept = 0;
  for (int k = 0; k < left; ++k)
  {
    const int c = moving[k];
    const double last = s.ds[c];
    const double d =
      s.depth[static_cast<size_t>(nearestIndex(s.vs[c], s.height)) * s.width + nearestIndex(s.us[c], s.width)];
    s.ds[c] = d;
    // The depth of the step before: this step would land where that one
    // did, on (u, v) itself (a move of 0): stop as it would, with the same
    // result, without the ray (most pixels settle so on their second step).
    if (it > 0 && d == last)
    {
      s.settledAt[c] = 1;
      s.its[c] = it;
      continue;
    }
    double un, vn;
    inputPlace(s.rays[c].at(d), s.perTangent, s.width, s.height, un, vn);
    const double du = un - s.us[c], dv = vn - s.vs[c];
    s.us[c] = un;
    s.vs[c] = vn;
    if (du * du + dv * dv < 1e-6) // moved less than 1e-3 pixel
    {
      s.its[c] = it;
      continue;
    }
    moving[kept++] = c;
  }
  return kept;
}

#ifdef LENSSIM_X86
// Four pixels at a time in double: the same IEEE operations in the same
// order as the scalar step (no FMA: the target leaves it out, so that no
// product and sum are fused), so the same bits. Each pixel's chain is a
// lookup, a square root and two divisions; four side by side share the
// divider. Four columns side by side (the first step's, and most of the
// later ones') are loaded, others gathered; the rays by field (rayFields):
// gathered whole from RayToObject, eleven gathers a group, the step ran no
// faster than the scalar one. The row's last group masks its missing lanes.
__attribute__((target("avx2"))) inline __m128i nearestIndex4(__m256d x, int n)
{
  const __m256d minusOne = _mm256_set1_pd(-1.0), top = _mm256_set1_pd(static_cast<double>(n));
  // x > -1 ? (n < x ? n : x) : -1, with NaN failing both comparisons as in std::min and the ternary.
  const __m256d capped = _mm256_blendv_pd(x, top, _mm256_cmp_pd(top, x, _CMP_LT_OQ));
  const __m256d v = _mm256_blendv_pd(minusOne, capped, _mm256_cmp_pd(x, minusOne, _CMP_GT_OQ));
  const __m256d f = _mm256_floor_pd(v);
  const __m256d up = _mm256_cmp_pd(_mm256_sub_pd(v, f), _mm256_set1_pd(0.5), _CMP_GE_OQ);
  // f is a whole number in [-1, n]: exact as an int; up's lanes are all ones (-1) or 0.
  __m128i i = _mm_sub_epi32(_mm256_cvttpd_epi32(f), _mm256_cvttpd_epi32(_mm256_and_pd(up, _mm256_set1_pd(-1.0))));
  i = _mm_max_epi32(i, _mm_setzero_si128());
  return _mm_min_epi32(i, _mm_set1_epi32(n - 1));
}

__attribute__((target("avx2"))) int depthStepsAVX2(const DepthSteps& s, int it, int* moving, int left)
{
  static_assert(sizeof(RayToObject) == 11 * sizeof(double), "RayToObject: 11 doubles, gathered by field");
  constexpr int kLx = offsetof(RayToObject, L) / sizeof(double), kDx = offsetof(RayToObject, D) / sizeof(double),
                kA = offsetof(RayToObject, a) / sizeof(double), kB = offsetof(RayToObject, b) / sizeof(double),
                kLL = offsetof(RayToObject, LL) / sizeof(double), kTe = offsetof(RayToObject, te) / sizeof(double);
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0), half = _mm256_set1_pd(0.5);
  const __m256d infinity = _mm256_set1_pd(INFINITY);
  const __m256d magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffLL));
  const __m256d sign = _mm256_castsi256_pd(_mm256_set1_epi64x(static_cast<long long>(0x8000000000000000ULL)));
  const __m256d perTangent = _mm256_set1_pd(s.perTangent), halfW = _mm256_set1_pd(s.width / 2.0),
                halfHLess = _mm256_set1_pd(s.height / 2.0 - 0.5), limit = _mm256_set1_pd(1e-6);
  const __m128i width = _mm_set1_epi32(s.width);
  int kept = 0;
  for (int k = 0; k < left; k += 4)
  {
    // The last group's missing lanes repeat its last column (read, never written).
    const int lanes = std::min(4, left - k);
    alignas(16) int cols[4];
    for (int j = 0; j < 4; ++j)
      cols[j] = moving[k + std::min(j, lanes - 1)];
    const __m128i col = _mm_load_si128(reinterpret_cast<const __m128i*>(cols));
    const bool adjacent = lanes == 4 && cols[3] - cols[0] == 3; // moving ascends: four columns side by side
    const __m256d u = adjacent ? _mm256_loadu_pd(s.us + cols[0]) : _mm256_i32gather_pd(s.us, col, 8);
    const __m256d v = adjacent ? _mm256_loadu_pd(s.vs + cols[0]) : _mm256_i32gather_pd(s.vs, col, 8);
    const __m256d last = adjacent ? _mm256_loadu_pd(s.ds + cols[0]) : _mm256_i32gather_pd(s.ds, col, 8);
    const __m128i at = _mm_add_epi32(_mm_mullo_epi32(nearestIndex4(v, s.height), width), nearestIndex4(u, s.width));
    const __m256d d = _mm256_cvtps_pd(_mm_i32gather_ps(s.depth, at, 4));
    // The ray to depth d (RayToObject::at), its fields loaded or gathered as the places are.
#define LENSSIM_RAY(f) (adjacent ? _mm256_loadu_pd(s.rayFields[f] + cols[0]) : _mm256_i32gather_pd(s.rayFields[f], col, 8))
    const __m256d a = LENSSIM_RAY(kA), b = LENSSIM_RAY(kB), LL = LENSSIM_RAY(kLL);
    const __m256d cq = _mm256_sub_pd(LL, _mm256_mul_pd(d, d));
    const __m256d disc = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(a, cq));
    const __m256d q = _mm256_div_pd(_mm256_add_pd(_mm256_xor_pd(b, sign), _mm256_sqrt_pd(disc)), a);
    // disc > 0 ? max(0, q) : 0, std::max(0.0, q) being q only where 0 < q.
    const __m256d l = _mm256_and_pd(_mm256_cmp_pd(disc, zero, _CMP_GT_OQ), _mm256_and_pd(_mm256_cmp_pd(zero, q, _CMP_LT_OQ), q));
    const __m256d Xx = _mm256_add_pd(LENSSIM_RAY(kLx), _mm256_mul_pd(l, LENSSIM_RAY(kDx)));
    const __m256d Xy = _mm256_add_pd(LENSSIM_RAY(kLx + 1), _mm256_mul_pd(l, LENSSIM_RAY(kDx + 1)));
    const __m256d Xz = _mm256_add_pd(LENSSIM_RAY(kLx + 2), _mm256_mul_pd(l, LENSSIM_RAY(kDx + 2)));
    const __m256d perZ = _mm256_div_pd(one, _mm256_xor_pd(Xz, sign));
    const __m256d isInf = _mm256_cmp_pd(_mm256_and_pd(d, magnitude), infinity, _CMP_EQ_OQ);
    const __m256d tx = _mm256_blendv_pd(_mm256_mul_pd(Xx, perZ), LENSSIM_RAY(kTe), isInf);
    const __m256d ty = _mm256_blendv_pd(_mm256_mul_pd(Xy, perZ), LENSSIM_RAY(kTe + 1), isInf);
    const __m256d un = _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(tx, perTangent), halfW), half);
    const __m256d vn = _mm256_sub_pd(halfHLess, _mm256_mul_pd(ty, perTangent));
    const __m256d du = _mm256_sub_pd(un, u), dv = _mm256_sub_pd(vn, v);
    const int still =
      _mm256_movemask_pd(_mm256_cmp_pd(_mm256_add_pd(_mm256_mul_pd(du, du), _mm256_mul_pd(dv, dv)), limit, _CMP_LT_OQ));
    const int same = it > 0 ? _mm256_movemask_pd(_mm256_cmp_pd(d, last, _CMP_EQ_OQ)) : 0;
#undef LENSSIM_RAY
    alignas(32) double dl[4], ul[4], vl[4];
    _mm256_store_pd(dl, d);
    _mm256_store_pd(ul, un);
    _mm256_store_pd(vl, vn);
    for (int j = 0; j < lanes; ++j)
    {
      const int c = cols[j];
      s.ds[c] = dl[j];
      if (same >> j & 1)
      {
        s.settledAt[c] = 1;
        s.its[c] = it;
        continue;
      }
      s.us[c] = ul[j];
      s.vs[c] = vl[j];
      if (still >> j & 1)
      {
        s.its[c] = it;
        continue;
      }
      moving[kept++] = c;
    }
  }
  return kept;
}
#endif

// Whether the step runs four pixels at a time (and so reads its rays by
// field): on every vector path; AVX-512 takes the AVX2 step (four doubles
// are what the divider serves).
bool vectorDepthSteps()
{
#ifdef LENSSIM_X86
  return simdPath() != SimdPath::Scalar;
#else
  return false;
#endif
}

int depthSteps(const DepthSteps& s, int it, int* moving, int left)
{
#ifdef LENSSIM_X86
  if (s.byField)
    return depthStepsAVX2(s, it, moving, left);
#endif
  return depthStepsScalar(s, it, moving, left);
}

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
  auto toInput = [&](glm::dvec2 t, double& u, double& v) { inputPlace(t, perTangent, in.width, in.height, u, v); };
  auto depthAt = [&](double u, double v) {
    return static_cast<double>(depth.at(0, nearestIndex(v, in.height), nearestIndex(u, in.width)));
  };
  // One choice for the whole warp: the rays are laid out for the step that reads them.
  const bool byField = vectorDepthSteps();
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
    // would alone (TheDepthFixedPointIsThePixelByPixelOne), four at a time
    // on the vector paths (depthSteps): at 1024 x 1024 through the built-in
    // progressive lens the warp took 30.0 ms a frame on the scalar step,
    // 26.2 ms on AVX2.
    const int W = out.width;
    std::vector<RayToObject> rays;
    rays.reserve(byField ? 0 : static_cast<size_t>(W));
    constexpr size_t kRayFields = sizeof(RayToObject) / sizeof(double);
    std::vector<double> rayColumns(byField ? kRayFields * static_cast<size_t>(W) : 0);
    const double* rayFields[kRayFields];
    for (size_t f = 0; f < kRayFields; ++f)
      rayFields[f] = rayColumns.data() + f * static_cast<size_t>(W);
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
        if (!byField)
          rays.emplace_back(glm::dvec2(out.xTangent(c, pOut), ty), te, plan.leverMm);
        else
        {
          const RayToObject ray(glm::dvec2(out.xTangent(c, pOut), ty), te, plan.leverMm);
          const double* field = reinterpret_cast<const double*>(&ray);
          for (size_t f = 0; f < kRayFields; ++f)
            rayColumns[f * static_cast<size_t>(W) + static_cast<size_t>(c)] = field[f];
        }
        its[c] = 8;
        settledAt[c] = 0;
        moving[c] = c;
      }
      int left = W;
      const DepthSteps steps{ byField, rays.data(), rayFields, us.data(), vs.data(), ds.data(), its.data(), settledAt.data(),
        depth.channel(0), in.width, in.height, perTangent };
      for (int it = 0; it < 8 && left > 0; ++it)
        left = depthSteps(steps, it, moving.data(), left);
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
