#include "DistortionWarp.h"

#include "LensError.h"
#include "SimdKernels.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <numeric>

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

// inputPlace of four tangents (tx, ty): input columns u and rows v.
__attribute__((target("avx2"))) inline void inputPlace4(
  __m256d tx, __m256d ty, double perTangent, int width, int height, __m256d& u, __m256d& v)
{
  const __m256d p = _mm256_set1_pd(perTangent);
  u = _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(tx, p), _mm256_set1_pd(width / 2.0)), _mm256_set1_pd(0.5));
  v = _mm256_sub_pd(_mm256_set1_pd(height / 2.0 - 0.5), _mm256_mul_pd(ty, p));
}

// Where RayToObject::at(d) and inputPlace put four pixels' rays, from
// their 11 fields (RayToObject's order: L, D, a, b, LL, te), in the scalar
// operations' order (un, vn: input columns and rows).
__attribute__((target("avx2"))) inline void rayPlace4(
  const __m256d* f, __m256d d, double perTangent, int width, int height, __m256d& un, __m256d& vn)
{
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
  const __m256d infinity = _mm256_set1_pd(INFINITY);
  const __m256d magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffLL));
  const __m256d sign = _mm256_castsi256_pd(_mm256_set1_epi64x(static_cast<long long>(0x8000000000000000ULL)));
  static_assert(sizeof(RayToObject) == 11 * sizeof(double) && offsetof(RayToObject, L) == 0 &&
      offsetof(RayToObject, D) == 3 * sizeof(double) && offsetof(RayToObject, a) == 6 * sizeof(double) &&
      offsetof(RayToObject, b) == 7 * sizeof(double) && offsetof(RayToObject, LL) == 8 * sizeof(double) &&
      offsetof(RayToObject, te) == 9 * sizeof(double),
    "RayToObject's fields in the order read here");
  const __m256d a = f[6], b = f[7], LL = f[8];
  const __m256d cq = _mm256_sub_pd(LL, _mm256_mul_pd(d, d));
  const __m256d disc = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(a, cq));
  const __m256d q = _mm256_div_pd(_mm256_add_pd(_mm256_xor_pd(b, sign), _mm256_sqrt_pd(disc)), a);
  // disc > 0 ? max(0, q) : 0, std::max(0.0, q) being q only where 0 < q.
  const __m256d l = _mm256_and_pd(_mm256_cmp_pd(disc, zero, _CMP_GT_OQ), _mm256_and_pd(_mm256_cmp_pd(zero, q, _CMP_LT_OQ), q));
  const __m256d Xx = _mm256_add_pd(f[0], _mm256_mul_pd(l, f[3]));
  const __m256d Xy = _mm256_add_pd(f[1], _mm256_mul_pd(l, f[4]));
  const __m256d Xz = _mm256_add_pd(f[2], _mm256_mul_pd(l, f[5]));
  const __m256d perZ = _mm256_div_pd(one, _mm256_xor_pd(Xz, sign));
  const __m256d isInf = _mm256_cmp_pd(_mm256_and_pd(d, magnitude), infinity, _CMP_EQ_OQ);
  const __m256d tx = _mm256_blendv_pd(_mm256_mul_pd(Xx, perZ), f[9], isInf);
  const __m256d ty = _mm256_blendv_pd(_mm256_mul_pd(Xy, perZ), f[10], isInf);
  inputPlace4(tx, ty, perTangent, width, height, un, vn);
}

// The depth at the nearest pixel of a width x height depth picture to four places.
__attribute__((target("avx2"))) inline __m256d depthAt4(const float* depth, int width, int height, __m256d u, __m256d v)
{
  const __m128i at =
    _mm_add_epi32(_mm_mullo_epi32(nearestIndex4(v, height), _mm_set1_epi32(width)), nearestIndex4(u, width));
  return _mm256_cvtps_pd(_mm_i32gather_ps(depth, at, 4));
}

__attribute__((target("avx2"))) int depthStepsAVX2(const DepthSteps& s, int it, int* moving, int left)
{
  const __m256d limit = _mm256_set1_pd(1e-6);
  // The groups of four pixels of `moving` from k: the columns (the last
  // group's missing lanes repeat its last column: read, never written), and
  // whether they are four side by side (moving ascends), to load instead of
  // gather.
  struct Group
  {
    alignas(16) int cols[4];
    int lanes;
    bool adjacent;
    __m128i col;
  };
  auto group = [&](int k) {
    Group g;
    g.lanes = std::min(4, left - k);
    for (int j = 0; j < 4; ++j)
      g.cols[j] = moving[k + std::min(j, g.lanes - 1)];
    g.col = _mm_load_si128(reinterpret_cast<const __m128i*>(g.cols));
    g.adjacent = g.lanes == 4 && g.cols[3] - g.cols[0] == 3;
    return g;
  };
#define LENSSIM_FIELD(p, g) ((g).adjacent ? _mm256_loadu_pd((p) + (g).cols[0]) : _mm256_i32gather_pd((p), (g).col, 8))
  // After the first step, the lookups first: a pixel that finds the depth
  // it left stops there (most of them on the second step), and only the
  // others go on to their rays' square roots and divisions, packed four to
  // a vector (a group of four computed every lane's ray whatever it found).
  if (it > 0)
  {
    int going = 0;
    for (int k = 0; k < left; k += 4)
    {
      const Group g = group(k);
      const __m256d d = depthAt4(s.depth, s.width, s.height, LENSSIM_FIELD(s.us, g), LENSSIM_FIELD(s.vs, g));
      const int same = _mm256_movemask_pd(_mm256_cmp_pd(d, LENSSIM_FIELD(s.ds, g), _CMP_EQ_OQ));
      alignas(32) double dl[4];
      _mm256_store_pd(dl, d);
      for (int j = 0; j < g.lanes; ++j)
      {
        const int c = g.cols[j];
        s.ds[c] = dl[j];
        if (same >> j & 1)
        {
          s.settledAt[c] = 1;
          s.its[c] = it;
        }
        else
          moving[going++] = c; // going <= k + j: the groups ahead are not overwritten
      }
    }
    left = going;
  }
  int kept = 0;
  for (int k = 0; k < left; k += 4)
  {
    const Group g = group(k);
    const __m256d u = LENSSIM_FIELD(s.us, g), v = LENSSIM_FIELD(s.vs, g);
    // The depth at (u, v): looked up on the first step, found above on the others.
    const __m256d d = it > 0 ? LENSSIM_FIELD(s.ds, g) : depthAt4(s.depth, s.width, s.height, u, v);
    // The ray to depth d (RayToObject::at), its fields loaded or gathered as the places are.
    __m256d f[11];
    for (int field = 0; field < 11; ++field)
      f[field] = LENSSIM_FIELD(s.rayFields[field], g);
    __m256d un, vn;
    rayPlace4(f, d, s.perTangent, s.width, s.height, un, vn);
    const __m256d du = _mm256_sub_pd(un, u), dv = _mm256_sub_pd(vn, v);
    const int still =
      _mm256_movemask_pd(_mm256_cmp_pd(_mm256_add_pd(_mm256_mul_pd(du, du), _mm256_mul_pd(dv, dv)), limit, _CMP_LT_OQ));
#undef LENSSIM_FIELD
    alignas(32) double dl[4], ul[4], vl[4];
    _mm256_store_pd(dl, d);
    _mm256_store_pd(ul, un);
    _mm256_store_pd(vl, vn);
    for (int j = 0; j < g.lanes; ++j)
    {
      const int c = g.cols[j];
      s.ds[c] = dl[j];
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

// Whether a warp from `in` runs its rows four pixels at a time (and so
// lays out its rays by field): on every vector path (AVX-512 takes the AVX2
// kernels: four doubles are what the divider serves), where the input's
// samples take 32-bit indices. Decided once per warp, for all its kernels.
bool warpVectors(const DisplayGeometry& in)
{
#ifdef LENSSIM_X86
  return simdPath() != SimdPath::Scalar && static_cast<long long>(in.width) * in.height < (1LL << 31) - 1;
#else
  (void)in;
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

// A row's start of the depth fixed point (warpToEyeDirections): each
// pixel's ray to the object (RayToObject, by field: rayFields[f][c]) and its
// place at infinity (us, vs, from its exit tangents). The vector step reads
// the rays by field; this writes them so, four pixels at a time in double
// with RayToObject's and inputPlace's operations in their order (no FMA), so
// the same bits. The rest of the row (columns past the last four) on the
// scalar constructor.
struct RowRays
{
  const glm::dvec2* exit;    // the row's exit tangents
  const DisplayGeometry& out;
  int W;                     // output columns
  double pOut, ty;           // the output pitch, the row's y tangent
  double leverMm, perTangent;
  int inWidth, inHeight;
  double* const* fields;
  double *us, *vs;
};

void rowRaysScalar(const RowRays& s, int from)
{
  constexpr size_t kRayFields = sizeof(RayToObject) / sizeof(double);
  for (int c = from; c < s.W; ++c)
  {
    const glm::dvec2 te = s.exit[c];
    inputPlace(te, s.perTangent, s.inWidth, s.inHeight, s.us[c], s.vs[c]);
    const RayToObject ray(glm::dvec2(s.out.xTangent(c, s.pOut), s.ty), te, s.leverMm);
    const double* field = reinterpret_cast<const double*>(&ray);
    for (size_t f = 0; f < kRayFields; ++f)
      s.fields[f][c] = field[f];
  }
}

void rowPlacesScalar(const RowRays& s, const double* ds, int from)
{
  for (int c = from; c < s.W; ++c)
    inputPlace(RayToObject(glm::dvec2(s.out.xTangent(c, s.pOut), s.ty), s.exit[c], s.leverMm).at(ds[c]), s.perTangent,
      s.inWidth, s.inHeight, s.us[c], s.vs[c]);
}

#ifdef LENSSIM_X86
// Four pixels' exit tangents (ex, ey) from column c of the row and their
// rays' 11 fields, RayToObject's constructor's operations in their order.
__attribute__((target("avx2"))) inline void rowRays4(const RowRays& s, int c, __m256d* f)
{
  const double* e = &s.exit[c][0];
  const __m256d e01 = _mm256_loadu_pd(e), e23 = _mm256_loadu_pd(e + 4);
  // (x0 y0 x1 y1), (x2 y2 x3 y3) -> (x0 x1 x2 x3), (y0 y1 y2 y3)
  const __m256d ex = _mm256_permute4x64_pd(_mm256_unpacklo_pd(e01, e23), 0xd8);
  const __m256d ey = _mm256_permute4x64_pd(_mm256_unpackhi_pd(e01, e23), 0xd8);
  const double k = s.leverMm * 1e-3;
  const __m256d Lz = _mm256_set1_pd(-s.leverMm * 1e-3), Ly = _mm256_set1_pd(k * s.ty), Dz = _mm256_set1_pd(-1.0);
  const __m256d col = _mm256_setr_pd(c, c + 1, c + 2, c + 3);
  // The eye's x tangent (DisplayGeometry::xTangent), then L = s t.
  const __m256d tx = _mm256_mul_pd(
    _mm256_sub_pd(_mm256_add_pd(col, _mm256_set1_pd(0.5)), _mm256_set1_pd(s.out.width / 2.0)), _mm256_set1_pd(s.pOut));
  const __m256d Lx = _mm256_mul_pd(_mm256_set1_pd(k), tx);
  // glm::dot: (x x' + y y') + z z'.
  f[0] = Lx;
  f[1] = Ly;
  f[2] = Lz;
  f[3] = ex;
  f[4] = ey;
  f[5] = Dz;
  f[6] = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(ex, ex), _mm256_mul_pd(ey, ey)), _mm256_mul_pd(Dz, Dz));
  f[7] = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(Lx, ex), _mm256_mul_pd(Ly, ey)), _mm256_mul_pd(Lz, Dz));
  f[8] = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(Lx, Lx), _mm256_mul_pd(Ly, Ly)), _mm256_mul_pd(Lz, Lz));
  f[9] = ex;
  f[10] = ey;
}

__attribute__((target("avx2"))) void rowRaysAVX2(const RowRays& s)
{
  int c = 0;
  for (; c + 4 <= s.W; c += 4)
  {
    __m256d f[11], u, v;
    rowRays4(s, c, f);
    // The place at infinity: the exit tangents' own.
    inputPlace4(f[9], f[10], s.perTangent, s.inWidth, s.inHeight, u, v);
    _mm256_storeu_pd(s.us + c, u);
    _mm256_storeu_pd(s.vs + c, v);
    for (int k = 0; k < 11; ++k)
      _mm256_storeu_pd(s.fields[k] + c, f[k]);
  }
  rowRaysScalar(s, c);
}

// A dispersed channel's places (us, vs) along its own rays to the depths
// `ds` the reference channel found.
__attribute__((target("avx2"))) void rowPlacesAVX2(const RowRays& s, const double* ds)
{
  int c = 0;
  for (; c + 4 <= s.W; c += 4)
  {
    __m256d f[11], un, vn;
    rowRays4(s, c, f);
    rayPlace4(f, _mm256_loadu_pd(ds + c), s.perTangent, s.inWidth, s.inHeight, un, vn);
    _mm256_storeu_pd(s.us + c, un);
    _mm256_storeu_pd(s.vs + c, vn);
  }
  rowPlacesScalar(s, ds, c);
}
#endif

// The colour of a row's pixels over their footprints (warpToEyeDirections):
// per pixel nu x nv bilinear samples about (us, vs), at the footprint times
// the sample table's places, each rounded to float as Bilinear returns it,
// summed in double in the scalar order (across, then down) and divided by
// their count; up to four channels that share the places.
struct ColourSamples
{
  const float* const* planes; // the input's channels, width x height
  int channels;               // 1 to 4
  float* const* rows;         // the output row of each channel
  const double *us, *vs;      // per column: where its footprint is centred in the input
  const std::array<uint8_t, 2>* sides;
  const glm::dmat2* footprints;
  int width, height;
};

void colourSamplesScalar(const ColourSamples& s, int from, int to)
{
  for (int c = from; c < to; ++c)
  {
    const int nu = s.sides[c][0], nv = s.sides[c][1];
    const glm::dmat2& A = s.footprints[c];
    double acc[4] = { 0, 0, 0, 0 };
    for (int b = 0; b < nv; ++b)
      for (int a = 0; a < nu; ++a)
      {
        const glm::dvec2 o = A * glm::dvec2(kSampleAt[nu][a], kSampleAt[nv][b]);
        const Bilinear at(s.width, s.height, s.us[c] + o.x, s.vs[c] + o.y);
        for (int ch = 0; ch < s.channels; ++ch)
          acc[ch] += at(s.planes[ch]);
      }
    const double samples = static_cast<double>(nu * nv);
    for (int ch = 0; ch < s.channels; ++ch)
      s.rows[ch][c] = static_cast<float>(acc[ch] / samples);
  }
}

#ifdef LENSSIM_X86
// The colour samples four pixels at a time in double, the scalar loop's
// IEEE operations in its order (no FMA, as depthStepsAVX2), so the same
// bits. A group runs as many samples as its widest pixel takes, each lane
// adding only its own. The clamp leaves every sample's left column at most
// width - 2 and its top row at most height - 2 (the input has at least two
// of each), so a row's two corners are one 64-bit load and the lower row is
// a width further on. Indices are 32-bit: the caller keeps inputs under
// 2^31 samples a channel. At 1024 x 1024 through the built-in progressive
// lens (a sample or two a pixel) the warp took 26.5 ms a frame with the
// samples a pixel at a time, 15.0 with these and the rows' rays and ends
// in vectors (Benchmarks.md). A first version that built each sample's
// places in memory and kept the sums there ran slower than the scalar loop
// (stores read back at once, and spills).
//
// The two corners side by side at each of four places of a plane, as
// (left, right) pairs: a 64-bit load each (a row's two corners are
// adjacent). Loaded one by one: four 64-bit gathers a sample (top and
// bottom rows) had made the colour pass 15% slower at 1024 x 1024.
// (Each pair copied as 8 bytes, which may alias the floats; the compiler
// loads them straight into the vector halves.)
__attribute__((target("avx2"))) inline __m256 cornerPairs4(const float* p, const int* at)
{
  auto pair = [p](int i) {
    double d;
    std::memcpy(&d, p + i, sizeof d);
    return d;
  };
  return _mm256_castpd_ps(_mm256_setr_pd(pair(at[0]), pair(at[1]), pair(at[2]), pair(at[3])));
}

// One sample of four pixels at offsets (x, y) in footprints, added where
// `live` (all lanes when it is null).
template <int CH>
__attribute__((target("avx2"))) inline void colourSampleAVX2(const ColourSamples& s, const __m256d* m, __m256d cu,
  __m256d cv, __m256d x, __m256d y, const __m256d* live, __m256d* acc)
{
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
  const __m256d hiU = _mm256_set1_pd(s.width - 1.0), hiV = _mm256_set1_pd(s.height - 1.0);
  const __m128i width = _mm_set1_epi32(s.width);
  // A * (x, y): (m00 x + m10 y, m01 x + m11 y), then the clamp as std::clamp.
  __m256d u = _mm256_add_pd(cu, _mm256_add_pd(_mm256_mul_pd(m[0], x), _mm256_mul_pd(m[2], y)));
  __m256d v = _mm256_add_pd(cv, _mm256_add_pd(_mm256_mul_pd(m[1], x), _mm256_mul_pd(m[3], y)));
  u = _mm256_blendv_pd(_mm256_blendv_pd(u, hiU, _mm256_cmp_pd(hiU, u, _CMP_LT_OQ)), zero, _mm256_cmp_pd(u, zero, _CMP_LT_OQ));
  v = _mm256_blendv_pd(_mm256_blendv_pd(v, hiV, _mm256_cmp_pd(hiV, v, _CMP_LT_OQ)), zero, _mm256_cmp_pd(v, zero, _CMP_LT_OQ));
  const __m128i c0 = _mm_min_epi32(_mm256_cvttpd_epi32(u), _mm_set1_epi32(s.width - 2));
  const __m128i r0 = _mm_min_epi32(_mm256_cvttpd_epi32(v), _mm_set1_epi32(s.height - 2));
  const __m256d fu = _mm256_sub_pd(u, _mm256_cvtepi32_pd(c0)), fv = _mm256_sub_pd(v, _mm256_cvtepi32_pd(r0));
  const __m256d gu = _mm256_sub_pd(one, fu), gv = _mm256_sub_pd(one, fv);
  alignas(16) int at[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(at), _mm_add_epi32(_mm_mullo_epi32(r0, width), c0));
  const __m256i pairs = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7); // (left, right) pairs to lefts, then rights
  for (int ch = 0; ch < CH; ++ch)
  {
    const float* plane = s.planes[ch];
    const __m256 t = _mm256_permutevar8x32_ps(cornerPairs4(plane, at), pairs);
    const __m256 b = _mm256_permutevar8x32_ps(cornerPairs4(plane + s.width, at), pairs);
    const __m256d t0 = _mm256_cvtps_pd(_mm256_castps256_ps128(t)), t1 = _mm256_cvtps_pd(_mm256_extractf128_ps(t, 1));
    const __m256d b0 = _mm256_cvtps_pd(_mm256_castps256_ps128(b)), b1 = _mm256_cvtps_pd(_mm256_extractf128_ps(b, 1));
    const __m256d above = _mm256_add_pd(_mm256_mul_pd(gu, t0), _mm256_mul_pd(fu, t1));
    const __m256d below = _mm256_add_pd(_mm256_mul_pd(gu, b0), _mm256_mul_pd(fu, b1));
    // Rounded to float, as Bilinear returns it, then summed in double.
    const __m256d value =
      _mm256_cvtps_pd(_mm256_cvtpd_ps(_mm256_add_pd(_mm256_mul_pd(gv, above), _mm256_mul_pd(fv, below))));
    const __m256d sum = _mm256_add_pd(acc[ch], value);
    acc[ch] = live ? _mm256_blendv_pd(acc[ch], sum, *live) : sum;
  }
}

template <int CH>
__attribute__((target("avx2"))) void colourSamplesAVX2(const ColourSamples& s, int W)
{
  int c = 0;
  for (; c + 4 <= W; c += 4)
  {
    // The four footprints (glm's columns: m[0][0], m[0][1], m[1][0], m[1][1]) into one vector per entry.
    const double* f = &s.footprints[c][0][0];
    const __m256d p0 = _mm256_loadu_pd(f), p1 = _mm256_loadu_pd(f + 4), p2 = _mm256_loadu_pd(f + 8),
                  p3 = _mm256_loadu_pd(f + 12);
    const __m256d lo01 = _mm256_unpacklo_pd(p0, p1), hi01 = _mm256_unpackhi_pd(p0, p1);
    const __m256d lo23 = _mm256_unpacklo_pd(p2, p3), hi23 = _mm256_unpackhi_pd(p2, p3);
    const __m256d m[4] = { _mm256_permute2f128_pd(lo01, lo23, 0x20), _mm256_permute2f128_pd(hi01, hi23, 0x20),
      _mm256_permute2f128_pd(lo01, lo23, 0x31), _mm256_permute2f128_pd(hi01, hi23, 0x31) };
    const __m256d cu = _mm256_loadu_pd(s.us + c), cv = _mm256_loadu_pd(s.vs + c);
    __m256d acc[CH];
    for (int ch = 0; ch < CH; ++ch)
      acc[ch] = _mm256_setzero_pd();
    const std::array<uint8_t, 2>* sd = s.sides + c;
    __m256d samples;
    if (sd[1] == sd[0] && sd[2] == sd[0] && sd[3] == sd[0])
    {
      // Four footprints of the same sides (most groups): the same places for all lanes.
      const int nu = sd[0][0], nv = sd[0][1];
      for (int b = 0; b < nv; ++b)
        for (int a = 0; a < nu; ++a)
          colourSampleAVX2<CH>(s, m, cu, cv, _mm256_set1_pd(kSampleAt[nu][a]), _mm256_set1_pd(kSampleAt[nv][b]),
            nullptr, acc);
      samples = _mm256_set1_pd(static_cast<double>(nu * nv));
    }
    else
    {
      // Each lane its own places, k = b nu + a, as many as the group's
      // widest footprint takes; a lane adds only its own.
      int count[4], most = 0;
      for (int j = 0; j < 4; ++j)
      {
        count[j] = sd[j][0] * sd[j][1];
        most = std::max(most, count[j]);
      }
      samples = _mm256_setr_pd(count[0], count[1], count[2], count[3]);
      for (int k = 0; k < most; ++k)
      {
        double sx[4], sy[4];
        for (int j = 0; j < 4; ++j)
        {
          const int nu = sd[j][0], nv = sd[j][1];
          const bool in = k < count[j];
          sx[j] = in ? kSampleAt[nu][k % nu] : 0.0;
          sy[j] = in ? kSampleAt[nv][k / nu] : 0.0;
        }
        const __m256d live = _mm256_cmp_pd(_mm256_set1_pd(k), samples, _CMP_LT_OQ);
        colourSampleAVX2<CH>(s, m, cu, cv, _mm256_setr_pd(sx[0], sx[1], sx[2], sx[3]),
          _mm256_setr_pd(sy[0], sy[1], sy[2], sy[3]), &live, acc);
      }
    }
    for (int ch = 0; ch < CH; ++ch)
      _mm_storeu_ps(s.rows[ch] + c, _mm256_cvtpd_ps(_mm256_div_pd(acc[ch], samples)));
  }
  colourSamplesScalar(s, c, W);
}
#endif

// A row's end of the depth fixed point (warpToEyeDirections): each pixel's
// depth where it stopped (the depth at its place where its last step moved
// it), written to `out` as float, and the row's counts: the most steps, the
// pixels unsettled after 8 and those whose place lies outside the input.
struct RowDepths
{
  const double *us, *vs;
  double* ds;
  const int* its;
  const char* settledAt;
  const float* depth; // the input depth picture
  int width, height;  // of the input
  float* out;
};
struct RowCounts
{
  int maxIt = 0;
  long unsettled = 0, outside = 0;
};

void rowDepthsScalar(const RowDepths& s, int from, int to, RowCounts& n)
{
  for (int c = from; c < to; ++c)
  {
    const int it = s.its[c];
    const double u = s.us[c], v = s.vs[c];
    if (!s.settledAt[c])
      s.ds[c] = s.depth[static_cast<size_t>(nearestIndex(v, s.height)) * s.width + nearestIndex(u, s.width)];
    n.maxIt = std::max(n.maxIt, std::min(it + 1, 8));
    if (it == 8)
      ++n.unsettled;
    if (u < -0.5 || v < -0.5 || u > s.width - 0.5 || v > s.height - 0.5)
      ++n.outside;
    s.out[c] = static_cast<float>(s.ds[c]);
  }
}

#ifdef LENSSIM_X86
// Four pixels at a time: the same lookups and comparisons, so the same
// depths and counts (inputs under 2^31 samples, as the depth step's).
__attribute__((target("avx2"))) void rowDepthsAVX2(const RowDepths& s, int W, RowCounts& n)
{
  const __m128i eight = _mm_set1_epi32(8), one = _mm_set1_epi32(1);
  const __m256d lowest = _mm256_set1_pd(-0.5), right = _mm256_set1_pd(s.width - 0.5),
                bottom = _mm256_set1_pd(s.height - 0.5);
  __m128i most = _mm_setzero_si128();
  int c = 0;
  for (; c + 4 <= W; c += 4)
  {
    const __m256d u = _mm256_loadu_pd(s.us + c), v = _mm256_loadu_pd(s.vs + c);
    int32_t settled4;
    std::memcpy(&settled4, s.settledAt + c, sizeof settled4);
    const __m256d settled =
      _mm256_castsi256_pd(_mm256_cmpgt_epi64(_mm256_cvtepi8_epi64(_mm_cvtsi32_si128(settled4)), _mm256_setzero_si256()));
    const __m256d d = _mm256_blendv_pd(depthAt4(s.depth, s.width, s.height, u, v), _mm256_loadu_pd(s.ds + c), settled);
    _mm256_storeu_pd(s.ds + c, d);
    _mm_storeu_ps(s.out + c, _mm256_cvtpd_ps(d));
    const __m128i it = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s.its + c));
    most = _mm_max_epi32(most, _mm_min_epi32(_mm_add_epi32(it, one), eight));
    n.unsettled += __builtin_popcount(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(it, eight))));
    const __m256d off = _mm256_or_pd(_mm256_or_pd(_mm256_cmp_pd(u, lowest, _CMP_LT_OQ), _mm256_cmp_pd(v, lowest, _CMP_LT_OQ)),
      _mm256_or_pd(_mm256_cmp_pd(u, right, _CMP_GT_OQ), _mm256_cmp_pd(v, bottom, _CMP_GT_OQ)));
    n.outside += __builtin_popcount(_mm256_movemask_pd(off));
  }
  alignas(16) int lanes[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), most);
  for (int j = 0; j < 4; ++j)
    n.maxIt = std::max(n.maxIt, lanes[j]);
  rowDepthsScalar(s, c, W, n);
}
#endif

// The row kernels below: in vectors where the warp runs so (warpVectors).
void rowDepths(const RowDepths& s, int W, RowCounts& n, bool vectors)
{
#ifdef LENSSIM_X86
  if (vectors)
    return rowDepthsAVX2(s, W, n);
#endif
  rowDepthsScalar(s, 0, W, n);
}

// A dispersed channel's places along its own rays.
void rowPlaces(const RowRays& s, const double* ds, bool vectors)
{
#ifdef LENSSIM_X86
  if (vectors)
    return rowPlacesAVX2(s, ds);
#endif
  rowPlacesScalar(s, ds, 0);
}

// A row's rays by field (the layout the vector step reads).
void rowRays(const RowRays& s, bool vectors)
{
#ifdef LENSSIM_X86
  if (vectors)
    return rowRaysAVX2(s);
#endif
  rowRaysScalar(s, 0);
}

// A row's colour samples; the vector kernel needs two input columns and rows at least.
void colourSamples(const ColourSamples& s, int W, bool vectors)
{
#ifdef LENSSIM_X86
  if (vectors && s.width >= 2 && s.height >= 2)
    switch (s.channels)
    {
      case 1:
        return colourSamplesAVX2<1>(s, W);
      case 2:
        return colourSamplesAVX2<2>(s, W);
      case 3:
        return colourSamplesAVX2<3>(s, W);
      default:
        return colourSamplesAVX2<4>(s, W);
    }
#endif
  colourSamplesScalar(s, 0, W);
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
  std::vector<double> tx(static_cast<size_t>(out.width));
  for (int c = 0; c < out.width; ++c)
    tx[c] = out.xTangent(c, pOut);
  const size_t refIndex = perChannel.size() / 2;
  tbb::parallel_for(tbb::blocked_range<int>(0, out.height), [&](const tbb::blocked_range<int>& rows) {
    double localFoot = 0;
    std::vector<glm::dmat2> jacobians(static_cast<size_t>(out.width));
    for (int r = rows.begin(); r < rows.end(); ++r)
    {
      // Each channel's exit tangents along the row, the reference channel's
      // Jacobians with them (exitTangentsOnRow: the values exitTangents and
      // deviationJacobian give point by point).
      const size_t row = static_cast<size_t>(r) * out.width;
      for (size_t ch = 0; ch < perChannel.size(); ++ch)
        perChannel[ch]->exitTangentsOnRow(tx.data(), tx.size(), out.yTangent(r, pOut), plan.exit.data() + ch * n + row,
          ch == refIndex ? jacobians.data() : nullptr);
      for (int c = 0; c < out.width; ++c)
      {
        const size_t i = row + c;
        // Object tangents per eye tangent, as input pixels per output pixel:
        // a step of one output column is +p in x; one row down is -p in y;
        // input rows grow downward too.
        const glm::dmat2 J = jacobians[c] * scale;
        const glm::dmat2 A(J[0][0], -J[0][1], -J[1][0], J[1][1]);
        plan.footprint[i] = A;
        // The colour samples across and down it, and the largest footprint.
        const double fu = std::abs(A[0][0]) + std::abs(A[1][0]); // input columns per output pixel
        const double fv = std::abs(A[0][1]) + std::abs(A[1][1]); // input rows per output pixel
        localFoot = std::max(localFoot, std::max(fu, fv));
        plan.samples[i] = { static_cast<uint8_t>(std::clamp(static_cast<int>(std::ceil(fu)), 1, 16)),
          static_cast<uint8_t>(std::clamp(static_cast<int>(std::ceil(fv)), 1, 16)) };
      }
    }
    atomicMax(maxFootprintMilli, static_cast<long>(localFoot * 1000));
  });
  plan.maxFootprintPx = maxFootprintMilli / 1000.0;
  return plan;
}

std::vector<double> warpRowRays(const WarpPlan& plan, int row)
{
  const DisplayGeometry& in = plan.input;
  const DisplayGeometry& out = plan.output;
  if (row < 0 || row >= out.height)
    throw LensError("warp: no such output row");
  const int W = out.width;
  constexpr size_t kRayFields = sizeof(RayToObject) / sizeof(double);
  std::vector<double> laid((kRayFields + 2) * static_cast<size_t>(W));
  double* fields[kRayFields];
  for (size_t f = 0; f < kRayFields; ++f)
    fields[f] = laid.data() + f * static_cast<size_t>(W);
  const size_t n = static_cast<size_t>(W) * out.height;
  const double pOut = out.pixelTangent();
  rowRays({ plan.exit.data() + (plan.channels / 2) * n + static_cast<size_t>(row) * W, out, W, pOut,
            out.yTangent(row, pOut), plan.leverMm, 1 / in.pixelTangent(), in.width, in.height, fields,
            laid.data() + kRayFields * W, laid.data() + (kRayFields + 1) * W },
    warpVectors(in));
  return laid;
}

std::vector<double> warpRowPlaces(const WarpPlan& plan, int row, int channel, const std::vector<double>& depths)
{
  const DisplayGeometry& in = plan.input;
  const DisplayGeometry& out = plan.output;
  const int W = out.width;
  if (row < 0 || row >= out.height || channel < 0 || channel >= plan.channels || depths.size() != static_cast<size_t>(W))
    throw LensError("warp: no such output row or channel, or not one depth per column");
  std::vector<double> places(2 * static_cast<size_t>(W));
  const size_t n = static_cast<size_t>(W) * out.height;
  const double pOut = out.pixelTangent();
  rowPlaces({ plan.exit.data() + channel * n + static_cast<size_t>(row) * W, out, W, pOut, out.yTangent(row, pOut),
              plan.leverMm, 1 / in.pixelTangent(), in.width, in.height, nullptr, places.data(), places.data() + W },
    depths.data(), warpVectors(in));
  return places;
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
  // One choice for the whole warp, for every row kernel: the rays are laid
  // out for the step that reads them.
  const bool byField = warpVectors(in);
  std::atomic<long> outside{ 0 }, unsettled{ 0 };
  std::atomic<int> maxIt{ 0 };
  tbb::parallel_for(tbb::blocked_range<int>(0, out.height), [&](const tbb::blocked_range<int>& rows) {
    RowCounts counts;
    // The depth fixed point runs a row at a time, one step for every pixel
    // still moving before the next step: a pixel's steps are a chain of a
    // lookup, a square root and two divisions, each waiting on the last,
    // while the pixels of a row are independent, so the processor overlaps
    // their chains. (Pixel after pixel it waited on each chain: the fixed
    // point was most of the warp.) Each pixel takes the same steps as it
    // would alone (TheDepthFixedPointIsThePixelByPixelOne), four at a time
    // on the vector paths (depthSteps): at 1024 x 1024 through the built-in
    // progressive lens the warp took 30.0 ms a frame on the scalar step,
    // 26.2 ms on AVX2, 15 ms with the rows' rays, colour samples and ends
    // in vectors too (Benchmarks.md, twenty-first part).
    const int W = out.width;
    std::vector<RayToObject> rays;
    rays.reserve(byField ? 0 : static_cast<size_t>(W));
    constexpr size_t kRayFields = sizeof(RayToObject) / sizeof(double);
    std::vector<double> rayColumns(byField ? kRayFields * static_cast<size_t>(W) : 0);
    double* rayFields[kRayFields];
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
      // The depth fixed point, from the object direction at infinity.
      const glm::dvec2* exit = plan.exit.data() + refChannel * n + static_cast<size_t>(r) * W;
      if (byField)
        rowRays({ exit, out, W, pOut, ty, plan.leverMm, perTangent, in.width, in.height, rayFields, us.data(), vs.data() }, byField);
      else
        for (int c = 0; c < W; ++c)
        {
          toInput(exit[c], us[c], vs[c]);
          rays.emplace_back(glm::dvec2(out.xTangent(c, pOut), ty), exit[c], plan.leverMm);
        }
      std::fill(ds.begin(), ds.end(), INFINITY);
      std::fill(its.begin(), its.end(), 8);
      std::fill(settledAt.begin(), settledAt.end(), 0);
      std::iota(moving.begin(), moving.end(), 0);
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
      rowDepths({ us.data(), vs.data(), ds.data(), its.data(), settledAt.data(), depth.channel(0), in.width, in.height,
                  depthOut.channel(0) + static_cast<size_t>(r) * W },
        W, counts, byField);
      // Colour over the footprint: nu x nv bilinear samples (one where the
      // lens does not minify), their counts from the plan, their offsets
      // from (u, v) the same for every channel (colourSamples).
      const std::array<uint8_t, 2>* sides = plan.samples.data() + static_cast<size_t>(r) * W;
      const glm::dmat2* footprints = plan.footprint.data() + static_cast<size_t>(r) * W;
      float* outRows[4];
      // One deviation for all channels: each sample's place is found once
      // for them all; per-channel deviations sample each channel apart.
      if (together)
      {
        for (int ch = 0; ch < together; ++ch)
          outRows[ch] = colourOut.channel(ch) + static_cast<size_t>(r) * W;
        colourSamples({ planes.data(), together, outRows, us.data(), vs.data(), sides, footprints, in.width, in.height }, W, byField);
      }
      for (int ch = together; ch < colour.channels; ++ch)
      {
        const bool own = !shared && ch != refChannel;
        if (own)
          rowPlaces({ plan.exit.data() + ch * n + static_cast<size_t>(r) * W, out, W, pOut, ty, plan.leverMm, perTangent,
                      in.width, in.height, nullptr, uc.data(), vc.data() },
            ds.data(), byField);
        const double* bu = own ? uc.data() : us.data();
        const double* bv = own ? vc.data() : vs.data();
        outRows[0] = colourOut.channel(ch) + static_cast<size_t>(r) * W;
        colourSamples({ planes.data() + ch, 1, outRows, bu, bv, sides, footprints, in.width, in.height }, W, byField);
      }
    }
    outside += counts.outside;
    unsettled += counts.unsettled;
    atomicMax(maxIt, counts.maxIt);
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
