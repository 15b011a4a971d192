#include "SimdKernels.h"

#include "LensError.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <vector>

#ifdef LENSSIM_X86
#include <immintrin.h>
#endif

namespace lenssim
{
namespace
{
// Plain loops: the compiler may use SSE2 (baseline x86-64), which rounds as
// scalar code does.
void complexMultiplyScalar(const float* a, const float* b, float* d, size_t n, bool accumulate)
{
  for (size_t i = 0; i < 2 * n; i += 2)
  {
    const float re = a[i] * b[i] - a[i + 1] * b[i + 1];
    const float im = a[i] * b[i + 1] + a[i + 1] * b[i];
    d[i] = accumulate ? d[i] + re : re;
    d[i + 1] = accumulate ? d[i + 1] + im : im;
  }
}

void multiplyAddScalar(float* d, const float* w, const float* s, size_t n)
{
  for (size_t i = 0; i < n; ++i)
    d[i] += w[i] * s[i];
}

uint64_t weighingPlaneBitsScalar(const int32_t* i0, const float* t, size_t stride, size_t n)
{
  uint64_t bits = 0;
  for (size_t i = 0; i < n; ++i)
  {
    const float v = t[i * stride];
    bits |= static_cast<uint64_t>(static_cast<unsigned>(v != 1.0f) | static_cast<unsigned>(v != 0.0f) << 1)
      << i0[i * stride];
  }
  return bits;
}

void bilinearRowScalar(float* d, const float* u, const float* v, size_t n, float a0, float da, float db, float dd)
{
  for (size_t i = 0; i < n; ++i)
    d[i] = a0 + u[i] * da + v[i] * (db + u[i] * dd);
}

void bilinearRowsScalar(float* const* d, size_t maps, const float* u, const float* v, size_t n, const float* a0,
  const float* da, const float* db, const float* dd)
{
  for (size_t i = 0; i < maps; ++i)
    bilinearRowScalar(d[i], u, v, n, a0[i], da[i], db[i], dd[i]);
}

void scaleAddScalar(float* d, float v, const float* s, size_t n)
{
  for (size_t i = 0; i < n; ++i)
    d[i] += v * s[i];
}

// Per output pixel the taps in row-major order, summed in float.
void weightedCorrelateAddScalar(
  float* d, const float* w, const float* k, int kw, int kh, const float* const* rows, size_t n)
{
  for (size_t x = 0; x < n; ++x)
  {
    float acc = 0.0f;
    for (int i = 0; i < kh; ++i)
    {
      const float* s = rows[i] + x;
      const float* kr = k + static_cast<size_t>(i) * kw;
      for (int j = 0; j < kw; ++j)
        acc += kr[j] * s[j];
    }
    d[x] += w[x] * acc;
  }
}

// The turn by m, a block of rows at a time, keeping each axis's range (into
// the axes; each row padded with +0 to padTo) or clamped at 0 without
// ranges (Clamp: the way back, v > 0 ? v : 0; lo, hi and padTo unused).
template <bool Clamp>
void turnColors3Scalar(const float* const* src, size_t rows, const float* m, float* const* dst, size_t dstStride,
  size_t n, size_t padTo, float* lo, float* hi)
{
  for (int j = 0; j < 3; ++j)
  {
    const float m0 = m[3 * j], m1 = m[3 * j + 1], m2 = m[3 * j + 2];
    float l = Clamp ? 0.0f : lo[j], h = Clamp ? 0.0f : hi[j];
    for (size_t r = 0; r < rows; ++r)
    {
      const float *s0 = src[3 * r], *s1 = src[3 * r + 1], *s2 = src[3 * r + 2];
      float* d = dst[j] + r * dstStride;
      for (size_t i = 0; i < n; ++i)
      {
        const float v = m0 * s0[i] + m1 * s1[i] + m2 * s2[i];
        if constexpr (Clamp)
          d[i] = v > 0.0f ? v : 0.0f;
        else
        {
          d[i] = v;
          l = v < l ? v : l;
          h = v > h ? v : h;
        }
      }
      for (size_t i = n; !Clamp && i < padTo; ++i)
        d[i] = 0.0f;
    }
    if constexpr (!Clamp)
    {
      lo[j] = l;
      hi[j] = h;
    }
  }
}

// A block's colour moments, each row summed in float and added in double.
void colorMoments3Scalar(const float* const* rows, size_t nrows, size_t n, double* m)
{
  for (size_t r = 0; r < nrows; ++r)
  {
    const float *a = rows[3 * r], *b = rows[3 * r + 1], *c = rows[3 * r + 2];
    float s[9] = {};
    for (size_t i = 0; i < n; ++i)
    {
      s[0] += a[i];
      s[1] += b[i];
      s[2] += c[i];
      s[3] += a[i] * a[i];
      s[4] += a[i] * b[i];
      s[5] += a[i] * c[i];
      s[6] += b[i] * b[i];
      s[7] += b[i] * c[i];
      s[8] += c[i] * c[i];
    }
    for (int k = 0; k < 9; ++k)
      m[k] += s[k];
  }
}

// A node's factor along one axis at one pixel, as the tile loop's
// nodeFactor: 1 - t for node i0, t for i0 + 1, else 0.
inline float axisFactor(int32_t i0, float t, int32_t idx)
{
  return (i0 == idx ? 1.0f - t : 0.0f) + (i0 + 1 == idx ? t : 0.0f);
}

bool factorRowScalar(float* d, const float* f, const int32_t* i0, const float* t, size_t stride, size_t n, int32_t idx)
{
  bool any = false;
  for (size_t i = 0; i < n; ++i)
  {
    d[i] = f[i] * axisFactor(i0[i * stride], t[i * stride], idx);
    any |= d[i] != 0.0f;
  }
  return any;
}

bool splitWeightsScalar(const int32_t* i0, const float* t, size_t stride, size_t n, int32_t* i0Out, float* tOut,
  float* lo, float* hi)
{
  bool same = true;
  for (size_t i = 0; i < n; ++i)
  {
    const int32_t k = i0[i * stride];
    const float v = t[i * stride];
    i0Out[i] = k;
    tOut[i] = v;
    same &= k == i0[0];
    if (lo)
    {
      *lo = v < *lo ? v : *lo;
      *hi = v > *hi ? v : *hi;
    }
  }
  return same;
}

bool blockDepthRangeScalar(const int32_t* i0, const float* t, size_t stride, size_t rowStride, size_t rows, size_t n,
  float* lo, float* hi)
{
  bool same = true;
  float l = *lo, h = *hi;
  for (size_t r = 0; r < rows && same; ++r)
    for (size_t i = 0; i < n; ++i)
    {
      const float v = t[r * rowStride + i * stride];
      same &= i0[r * rowStride + i * stride] == i0[0];
      l = v < l ? v : l;
      h = v > h ? v : h;
    }
  if (same)
  {
    *lo = l;
    *hi = h;
  }
  return same;
}

void cellRangesScalar(const float* rows, size_t stride, size_t nrows, size_t n, size_t cell, float* lo, float* hi)
{
  for (size_t c0 = 0, k = 0; c0 < n; c0 += cell, ++k)
  {
    const size_t c1 = std::min(n, c0 + cell);
    float l = lo[k], h = hi[k];
    for (size_t r = 0; r < nrows; ++r)
    {
      const float* row = rows + r * stride;
      for (size_t c = c0; c < c1; ++c)
      {
        l = row[c] < l ? row[c] : l;
        h = row[c] > h ? row[c] : h;
      }
    }
    lo[k] = l;
    hi[k] = h;
  }
}

void depthWeightsRowScalar(const float* depth, size_t n, const double* nodes, int count, bool vergence, int32_t* i0,
  float* t, size_t stride, uint64_t* planeBits, size_t* clamped)
{
  // axisWeight (ConvolutionWeights.h) written out for a row: the node found
  // by counting the inner nodes at or below the coordinate instead of a
  // binary search, the planes used as bits.
  uint64_t bits = 0;
  size_t outside = 0;
  for (size_t c = 0; c < n; ++c)
  {
    const float d = depth[c];
    const double z = vergence ? (std::isinf(d) ? 0.0 : 1.0 / static_cast<double>(d)) : d;
    int32_t k0 = 0;
    float w = 0.0f;
    bool out = false;
    if (count == 1)
      out = z != nodes[0];
    else if (!(z > nodes[0])) // below, at the first node, or NaN
      out = z < nodes[0];
    else if (z >= nodes[count - 1])
    {
      k0 = count - 1;
      out = z > nodes[count - 1];
    }
    else
    {
      int k = 0;
      for (int j = 1; j < count - 1; ++j)
        k += nodes[j] <= z;
      k0 = k;
      w = static_cast<float>((z - nodes[k]) / (nodes[k + 1] - nodes[k]));
      if (w >= 1.0f) // rounding right below the next node
      {
        k0 = k + 1;
        w = 0.0f;
      }
    }
    outside += out;
    bits |= (uint64_t(1) << (k0 & 63)) | (w > 0 ? uint64_t(2) << (k0 & 63) : 0);
    i0[c * stride] = k0;
    t[c * stride] = w;
  }
  *planeBits |= bits;
  *clamped += outside;
}

#ifdef LENSSIM_X86
// A kernel that hands its tail to a scalar function clears the vector
// registers' upper halves first (vzeroupper): GCC inserts it before a return
// but did not before those calls, and the dirty state then slowed every
// SSE instruction after it on that thread, outside the engine too. On this
// machine the way back from the colour axes left it so: the next frame's
// depth and warp stages of `render --frames` ran 0.0007 -> 0.0009 and 0.0082
// -> 0.0115 s at 512 x 512 (Benchmarks.md, fifteenth part); with it, as
// before, and the blur 5% faster.

// min_ps / max_ps(v, x) return x where v is NaN, as the scalar comparisons
// do; max_ps(v, 0) is 0 where v is NaN or not above 0, as v > 0 ? v : 0.
// A row's last pixels take one masked vector (lanes past n load 0 and
// leave the ranges alone), and the ranges are reduced once per block: per
// row, the reduction, the scalar tail and the call had cost more than the
// row's vectors (the turns were a fifth of adaptive's work outside FFTW).

// The first k of 8 lanes (k <= 8), as a maskload/maskstore mask.
alignas(32) constexpr int32_t kLanes8[16] = { -1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0 };
__attribute__((target("avx2,fma"))) inline __m256i firstLanes8(size_t k)
{
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kLanes8 + 8 - k));
}

template <bool Clamp>
__attribute__((target("avx2,fma"))) void turnColors3AVX2(const float* const* src, size_t rows, const float* m,
  float* const* dst, size_t dstStride, size_t n, size_t padTo, float* lo, float* hi)
{
  __m256 mv[9];
  for (int k = 0; k < 9; ++k)
    mv[k] = _mm256_set1_ps(m[k]);
  const __m256 zero = _mm256_setzero_ps();
  __m256 l[3], h[3];
  for (int j = 0; j < 3; ++j)
  {
    l[j] = Clamp ? zero : _mm256_set1_ps(lo[j]);
    h[j] = Clamp ? zero : _mm256_set1_ps(hi[j]);
  }
  const size_t full = n / 8 * 8, rem = n - full;
  const __m256i tail = firstLanes8(rem);
  const __m256 tailPs = _mm256_castsi256_ps(tail);
  for (size_t r = 0; r < rows; ++r)
  {
    const float *s0 = src[3 * r], *s1 = src[3 * r + 1], *s2 = src[3 * r + 2];
    float* d[3] = { dst[0] + r * dstStride, dst[1] + r * dstStride, dst[2] + r * dstStride };
    for (size_t i = 0; i < full; i += 8)
    {
      const __m256 a = _mm256_loadu_ps(s0 + i), b = _mm256_loadu_ps(s1 + i), c = _mm256_loadu_ps(s2 + i);
      for (int j = 0; j < 3; ++j)
      {
        const __m256 v =
          _mm256_fmadd_ps(mv[3 * j + 2], c, _mm256_fmadd_ps(mv[3 * j + 1], b, _mm256_mul_ps(mv[3 * j], a)));
        if constexpr (Clamp)
          _mm256_storeu_ps(d[j] + i, _mm256_max_ps(v, zero));
        else
        {
          _mm256_storeu_ps(d[j] + i, v);
          l[j] = _mm256_min_ps(v, l[j]);
          h[j] = _mm256_max_ps(v, h[j]);
        }
      }
    }
    size_t z = full; // the first pixel not yet written
    if (rem)
    {
      const __m256 a = _mm256_maskload_ps(s0 + full, tail), b = _mm256_maskload_ps(s1 + full, tail),
                   c = _mm256_maskload_ps(s2 + full, tail);
      // Into the axes the vector also writes the padding's first zeros (and
      // with the mask: +0, whatever the product of the lanes' zeros).
      const size_t written = Clamp ? rem : std::min<size_t>(8, padTo - full);
      const __m256i store = firstLanes8(written);
      for (int j = 0; j < 3; ++j)
      {
        const __m256 v =
          _mm256_fmadd_ps(mv[3 * j + 2], c, _mm256_fmadd_ps(mv[3 * j + 1], b, _mm256_mul_ps(mv[3 * j], a)));
        if constexpr (Clamp)
          _mm256_maskstore_ps(d[j] + full, store, _mm256_max_ps(v, zero));
        else
        {
          _mm256_maskstore_ps(d[j] + full, store, _mm256_and_ps(v, tailPs));
          l[j] = _mm256_blendv_ps(l[j], _mm256_min_ps(v, l[j]), tailPs);
          h[j] = _mm256_blendv_ps(h[j], _mm256_max_ps(v, h[j]), tailPs);
        }
      }
      z = full + written;
    }
    if constexpr (!Clamp)
    {
      for (; z + 8 <= padTo; z += 8)
        for (int j = 0; j < 3; ++j)
          _mm256_storeu_ps(d[j] + z, zero);
      if (z < padTo)
        for (int j = 0; j < 3; ++j)
          _mm256_maskstore_ps(d[j] + z, firstLanes8(padTo - z), zero);
    }
  }
  for (int j = 0; !Clamp && j < 3; ++j)
  {
    alignas(32) float ls[8], hs[8];
    _mm256_store_ps(ls, l[j]);
    _mm256_store_ps(hs, h[j]);
    for (int k = 0; k < 8; ++k)
    {
      lo[j] = ls[k] < lo[j] ? ls[k] : lo[j];
      hi[j] = hs[k] > hi[j] ? hs[k] : hi[j];
    }
  }
}

template <bool Clamp>
__attribute__((target("avx512f"))) void turnColors3AVX512(const float* const* src, size_t rows, const float* m,
  float* const* dst, size_t dstStride, size_t n, size_t padTo, float* lo, float* hi)
{
  __m512 mv[9];
  for (int k = 0; k < 9; ++k)
    mv[k] = _mm512_set1_ps(m[k]);
  const __m512 zero = _mm512_setzero_ps();
  __m512 l[3], h[3];
  for (int j = 0; j < 3; ++j)
  {
    l[j] = Clamp ? zero : _mm512_set1_ps(lo[j]);
    h[j] = Clamp ? zero : _mm512_set1_ps(hi[j]);
  }
  auto firstLanes = [](size_t k) { return static_cast<__mmask16>(k >= 16 ? 0xFFFFu : (1u << k) - 1u); };
  const size_t full = n / 16 * 16, rem = n - full;
  const __mmask16 tail = firstLanes(rem);
  for (size_t r = 0; r < rows; ++r)
  {
    const float *s0 = src[3 * r], *s1 = src[3 * r + 1], *s2 = src[3 * r + 2];
    float* d[3] = { dst[0] + r * dstStride, dst[1] + r * dstStride, dst[2] + r * dstStride };
    for (size_t i = 0; i < full; i += 16)
    {
      const __m512 a = _mm512_loadu_ps(s0 + i), b = _mm512_loadu_ps(s1 + i), c = _mm512_loadu_ps(s2 + i);
      for (int j = 0; j < 3; ++j)
      {
        const __m512 v =
          _mm512_fmadd_ps(mv[3 * j + 2], c, _mm512_fmadd_ps(mv[3 * j + 1], b, _mm512_mul_ps(mv[3 * j], a)));
        if constexpr (Clamp)
          _mm512_storeu_ps(d[j] + i, _mm512_max_ps(v, zero));
        else
        {
          _mm512_storeu_ps(d[j] + i, v);
          l[j] = _mm512_min_ps(v, l[j]);
          h[j] = _mm512_max_ps(v, h[j]);
        }
      }
    }
    size_t z = full;
    if (rem)
    {
      const __m512 a = _mm512_maskz_loadu_ps(tail, s0 + full), b = _mm512_maskz_loadu_ps(tail, s1 + full),
                   c = _mm512_maskz_loadu_ps(tail, s2 + full);
      const size_t written = Clamp ? rem : std::min<size_t>(16, padTo - full);
      const __mmask16 store = firstLanes(written);
      for (int j = 0; j < 3; ++j)
      {
        const __m512 v =
          _mm512_fmadd_ps(mv[3 * j + 2], c, _mm512_fmadd_ps(mv[3 * j + 1], b, _mm512_mul_ps(mv[3 * j], a)));
        if constexpr (Clamp)
          _mm512_mask_storeu_ps(d[j] + full, store, _mm512_max_ps(v, zero));
        else
        {
          _mm512_mask_storeu_ps(d[j] + full, store, _mm512_maskz_mov_ps(tail, v));
          l[j] = _mm512_mask_min_ps(l[j], tail, v, l[j]);
          h[j] = _mm512_mask_max_ps(h[j], tail, v, h[j]);
        }
      }
      z = full + written;
    }
    if constexpr (!Clamp)
    {
      for (; z + 16 <= padTo; z += 16)
        for (int j = 0; j < 3; ++j)
          _mm512_storeu_ps(d[j] + z, zero);
      if (z < padTo)
        for (int j = 0; j < 3; ++j)
          _mm512_mask_storeu_ps(d[j] + z, firstLanes(padTo - z), zero);
    }
  }
  for (int j = 0; !Clamp && j < 3; ++j)
  {
    alignas(64) float ls[16], hs[16];
    _mm512_store_ps(ls, l[j]);
    _mm512_store_ps(hs, h[j]);
    for (int k = 0; k < 16; ++k)
    {
      lo[j] = ls[k] < lo[j] ? ls[k] : lo[j];
      hi[j] = hs[k] > hi[j] ? hs[k] : hi[j];
    }
  }
}

// The moments eight pixels at a time, the row's last ones in one masked
// vector (its lanes past n load 0 and add nothing); each row's float sums
// are added in double.
__attribute__((target("avx2,fma"))) inline void addMoments8(__m256* s, __m256 x, __m256 y, __m256 z)
{
  s[0] = _mm256_add_ps(s[0], x);
  s[1] = _mm256_add_ps(s[1], y);
  s[2] = _mm256_add_ps(s[2], z);
  s[3] = _mm256_fmadd_ps(x, x, s[3]);
  s[4] = _mm256_fmadd_ps(x, y, s[4]);
  s[5] = _mm256_fmadd_ps(x, z, s[5]);
  s[6] = _mm256_fmadd_ps(y, y, s[6]);
  s[7] = _mm256_fmadd_ps(y, z, s[7]);
  s[8] = _mm256_fmadd_ps(z, z, s[8]);
}
__attribute__((target("avx2,fma"))) void colorMoments3AVX2(const float* const* rows, size_t nrows, size_t n, double* m)
{
  const size_t full = n / 8 * 8, rem = n - full;
  const __m256i tail = firstLanes8(rem);
  __m256d total[9][2];
  for (auto& t : total)
    t[0] = t[1] = _mm256_setzero_pd();
  for (size_t r = 0; r < nrows; ++r)
  {
    const float *a = rows[3 * r], *b = rows[3 * r + 1], *c = rows[3 * r + 2];
    __m256 s[9];
    for (auto& v : s)
      v = _mm256_setzero_ps();
    for (size_t i = 0; i < full; i += 8)
      addMoments8(s, _mm256_loadu_ps(a + i), _mm256_loadu_ps(b + i), _mm256_loadu_ps(c + i));
    if (rem)
      addMoments8(
        s, _mm256_maskload_ps(a + full, tail), _mm256_maskload_ps(b + full, tail), _mm256_maskload_ps(c + full, tail));
    for (int k = 0; k < 9; ++k)
    {
      total[k][0] = _mm256_add_pd(total[k][0], _mm256_cvtps_pd(_mm256_castps256_ps128(s[k])));
      total[k][1] = _mm256_add_pd(total[k][1], _mm256_cvtps_pd(_mm256_extractf128_ps(s[k], 1)));
    }
  }
  for (int k = 0; k < 9; ++k)
  {
    alignas(32) double lanes[4];
    _mm256_store_pd(lanes, _mm256_add_pd(total[k][0], total[k][1]));
    m[k] += (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
  }
}

// Eight (i0, t) pairs of an array of structs (stride 2, t right after i0)
// split into their i0 and their t, in order: two loads, two shuffles within
// the 128-bit halves, then the 64-bit quarters put back in order.
__attribute__((target("avx2,fma"))) inline void splitPairs8(const int32_t* p, __m256i& i0, __m256& t)
{
  const __m256 a = _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
  const __m256 b = _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 8)));
  // [p0 p1 p4 p5 | p2 p3 p6 p7] -> [p0 .. p7]
  const __m256 is = _mm256_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)), ts = _mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1));
  i0 = _mm256_castpd_si256(_mm256_permute4x64_pd(_mm256_castps_pd(is), _MM_SHUFFLE(3, 1, 2, 0)));
  t = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(ts), _MM_SHUFFLE(3, 1, 2, 0)));
}

__attribute__((target("avx2,fma"))) bool factorRowAVX2(
  float* d, const float* f, const int32_t* i0, const float* t, size_t stride, size_t n, int32_t idx)
{
  size_t i = 0;
  bool any = false;
  if (stride == 2 && static_cast<const void*>(t) == static_cast<const void*>(i0 + 1))
  {
    const __m256i at = _mm256_set1_epi32(idx), below = _mm256_set1_epi32(idx - 1);
    const __m256 one = _mm256_set1_ps(1.0f), zero = _mm256_setzero_ps();
    __m256 nonzero = _mm256_setzero_ps();
    for (; i + 8 <= n; i += 8)
    {
      __m256i vi;
      __m256 vt;
      splitPairs8(i0 + 2 * i, vi, vt);
      // The same two terms, each 0 where its node is not idx, summed: the
      // same bits as one pixel at a time.
      const __m256 first = _mm256_and_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(vi, at)), _mm256_sub_ps(one, vt));
      const __m256 second = _mm256_and_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(vi, below)), vt);
      const __m256 v = _mm256_mul_ps(_mm256_loadu_ps(f + i), _mm256_add_ps(first, second));
      _mm256_storeu_ps(d + i, v);
      nonzero = _mm256_or_ps(nonzero, _mm256_cmp_ps(v, zero, _CMP_NEQ_UQ));
    }
    any = _mm256_movemask_ps(nonzero) != 0;
  }
  for (; i < n; ++i)
  {
    d[i] = f[i] * axisFactor(i0[i * stride], t[i * stride], idx);
    any |= d[i] != 0.0f;
  }
  return any;
}

__attribute__((target("avx2,fma"))) bool splitWeightsAVX2(const int32_t* i0, const float* t, size_t stride, size_t n,
  int32_t* i0Out, float* tOut, float* lo, float* hi)
{
  size_t i = 0;
  bool same = true;
  if (stride == 2 && static_cast<const void*>(t) == static_cast<const void*>(i0 + 1) && n >= 8)
  {
    const __m256i first = _mm256_set1_epi32(i0[0]);
    __m256i differ = _mm256_setzero_si256();
    __m256 l = _mm256_set1_ps(lo ? *lo : 0.0f), h = _mm256_set1_ps(hi ? *hi : 0.0f);
    for (; i + 8 <= n; i += 8)
    {
      __m256i vi;
      __m256 vt;
      splitPairs8(i0 + 2 * i, vi, vt);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(i0Out + i), vi);
      _mm256_storeu_ps(tOut + i, vt);
      differ = _mm256_or_si256(differ, _mm256_xor_si256(vi, first));
      l = _mm256_min_ps(vt, l);
      h = _mm256_max_ps(vt, h);
    }
    same = _mm256_testz_si256(differ, differ) != 0;
    if (lo)
    {
      alignas(32) float ls[8], hs[8];
      _mm256_store_ps(ls, l);
      _mm256_store_ps(hs, h);
      for (int k = 0; k < 8; ++k)
      {
        *lo = ls[k] < *lo ? ls[k] : *lo;
        *hi = hs[k] > *hi ? hs[k] : *hi;
      }
    }
  }
  for (; i < n; ++i)
  {
    const int32_t k = i0[i * stride];
    const float v = t[i * stride];
    i0Out[i] = k;
    tOut[i] = v;
    same &= k == i0[0];
    if (lo)
    {
      *lo = v < *lo ? v : *lo;
      *hi = v > *hi ? v : *hi;
    }
  }
  return same;
}

// Whole vectors of pixels along each row, the last pixels of a row one at a
// time; the cells compared and the range kept in registers over all the
// rows, reduced once.
__attribute__((target("avx2,fma"))) bool blockDepthRangeAVX2(const int32_t* i0, const float* t, size_t stride,
  size_t rowStride, size_t rows, size_t n, float* lo, float* hi)
{
  if (stride != 2 || static_cast<const void*>(t) != static_cast<const void*>(i0 + 1))
    return blockDepthRangeScalar(i0, t, stride, rowStride, rows, n, lo, hi);
  const int32_t cell = i0[0];
  const __m256i first = _mm256_set1_epi32(cell);
  __m256i differ = _mm256_setzero_si256();
  __m256 l = _mm256_set1_ps(*lo), h = _mm256_set1_ps(*hi);
  float ls = *lo, hs = *hi;
  bool same = true;
  const size_t full = n / 8 * 8;
  for (size_t r = 0; r < rows; ++r)
  {
    const int32_t* row = i0 + r * rowStride;
    for (size_t i = 0; i < full; i += 8)
    {
      __m256i vi;
      __m256 vt;
      splitPairs8(row + 2 * i, vi, vt);
      differ = _mm256_or_si256(differ, _mm256_xor_si256(vi, first));
      l = _mm256_min_ps(vt, l);
      h = _mm256_max_ps(vt, h);
    }
    for (size_t i = full; i < n; ++i)
    {
      const float v = t[r * rowStride + i * stride];
      same &= row[2 * i] == cell;
      ls = v < ls ? v : ls;
      hs = v > hs ? v : hs;
    }
    // A row in another cell ends the search (the caller goes row by row).
    if (!same || !_mm256_testz_si256(differ, differ))
      return false;
  }
  alignas(32) float lv[8], hv[8];
  _mm256_store_ps(lv, l);
  _mm256_store_ps(hv, h);
  for (int k = 0; k < 8; ++k)
  {
    ls = lv[k] < ls ? lv[k] : ls;
    hs = hv[k] > hs ? hv[k] : hs;
  }
  *lo = ls;
  *hi = hs;
  return true;
}

// Rows eight at a time, each column's least and greatest so far in a row of
// running values (L1-resident), then per cell across its columns. Every
// minimum takes the running value as its second operand, so a NaN sample
// leaves it as it is. A 1024 x 1024 frame's three planes, from memory, on
// one thread: 0.37 ms, against 0.68 ms for a running value per column
// updated a row at a time and 0.24 ms for a plain sum of the same floats;
// columns in strips down all the band's rows, the ranges in registers: 0.8
// ms (sixteen streams at once); four rows at a time: 0.47 ms.
__attribute__((target("avx2,fma"))) void cellRangesAVX2(
  const float* rows, size_t stride, size_t nrows, size_t n, size_t cell, float* lo, float* hi)
{
  const size_t nv = n / 8 * 8;
  std::vector<float> runLo(nv, INFINITY), runHi(nv, -INFINITY);
  float* const l = runLo.data();
  float* const h = runHi.data();
  size_t r = 0;
  for (; r + 8 <= nrows; r += 8)
  {
    const float* p0 = rows + r * stride;
    const float *p1 = p0 + stride, *p2 = p1 + stride, *p3 = p2 + stride;
    const float *p4 = p3 + stride, *p5 = p4 + stride, *p6 = p5 + stride, *p7 = p6 + stride;
    for (size_t c = 0; c < nv; c += 8)
    {
      const __m256 v0 = _mm256_loadu_ps(p0 + c), v1 = _mm256_loadu_ps(p1 + c), v2 = _mm256_loadu_ps(p2 + c),
                   v3 = _mm256_loadu_ps(p3 + c);
      const __m256 v4 = _mm256_loadu_ps(p4 + c), v5 = _mm256_loadu_ps(p5 + c), v6 = _mm256_loadu_ps(p6 + c),
                   v7 = _mm256_loadu_ps(p7 + c);
      __m256 a = _mm256_loadu_ps(l + c), b = _mm256_loadu_ps(h + c);
      a = _mm256_min_ps(v4, a);
      b = _mm256_max_ps(v4, b);
      a = _mm256_min_ps(v5, a);
      b = _mm256_max_ps(v5, b);
      a = _mm256_min_ps(v6, a);
      b = _mm256_max_ps(v6, b);
      a = _mm256_min_ps(v7, a);
      b = _mm256_max_ps(v7, b);
      a = _mm256_min_ps(v0, a);
      b = _mm256_max_ps(v0, b);
      a = _mm256_min_ps(v1, a);
      b = _mm256_max_ps(v1, b);
      a = _mm256_min_ps(v2, a);
      b = _mm256_max_ps(v2, b);
      a = _mm256_min_ps(v3, a);
      b = _mm256_max_ps(v3, b);
      _mm256_storeu_ps(l + c, a);
      _mm256_storeu_ps(h + c, b);
    }
  }
  for (; r < nrows; ++r)
  {
    const float* p = rows + r * stride;
    for (size_t c = 0; c < nv; c += 8)
    {
      const __m256 v = _mm256_loadu_ps(p + c);
      _mm256_storeu_ps(l + c, _mm256_min_ps(v, _mm256_loadu_ps(l + c)));
      _mm256_storeu_ps(h + c, _mm256_max_ps(v, _mm256_loadu_ps(h + c)));
    }
  }
  // Per cell (a whole number of 8-column vectors), then its lanes.
  for (size_t c0 = 0, k = 0; c0 < nv; c0 += cell, ++k)
  {
    const size_t c1 = std::min(nv, c0 + cell);
    __m256 a = _mm256_loadu_ps(l + c0), b = _mm256_loadu_ps(h + c0);
    for (size_t c = c0 + 8; c < c1; c += 8)
    {
      a = _mm256_min_ps(_mm256_loadu_ps(l + c), a);
      b = _mm256_max_ps(_mm256_loadu_ps(h + c), b);
    }
    alignas(32) float ls[8], hs[8];
    _mm256_store_ps(ls, a);
    _mm256_store_ps(hs, b);
    for (int j = 0; j < 8; ++j)
    {
      lo[k] = ls[j] < lo[k] ? ls[j] : lo[k];
      hi[k] = hs[j] > hi[k] ? hs[j] : hi[k];
    }
  }
  // The last n % 8 columns.
  for (size_t q = 0; q < nrows; ++q)
    for (size_t c = nv; c < n; ++c)
    {
      const float v = rows[q * stride + c];
      float& lk = lo[c / cell];
      float& hk = hi[c / cell];
      lk = v < lk ? v : lk;
      hk = v > hk ? v : hk;
    }
}

// A mask of four 64-bit lanes as four 32-bit lanes.
__attribute__((target("avx2,fma"))) inline __m128i lanes4(__m256d m)
{
  return _mm256_castsi256_si128(
    _mm256_permutevar8x32_epi32(_mm256_castpd_si256(m), _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7)));
}

// Four pixels at a time in double, the same operations as the scalar loop
// (IEEE division and subtraction, the float conversion rounding to
// nearest), so the same bits. The pairs are stored interleaved, as the
// array of structs holds them.
__attribute__((target("avx2,fma"))) void depthWeightsRowAVX2(const float* depth, size_t n, const double* nodes,
  int count, bool vergence, int32_t* i0, float* t, size_t stride, uint64_t* planeBits, size_t* clamped)
{
  size_t c = 0;
  if (count >= 2 && stride == 2 && static_cast<const void*>(t) == static_cast<const void*>(i0 + 1))
  {
    const __m256d first = _mm256_set1_pd(nodes[0]), last = _mm256_set1_pd(nodes[count - 1]);
    const __m256d one = _mm256_set1_pd(1.0), infinity = _mm256_set1_pd(INFINITY);
    const __m256d magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffLL));
    const __m128i lastNode = _mm_set1_epi32(count - 1), oneI = _mm_set1_epi32(1);
    const __m128 oneF = _mm_set1_ps(1.0f), zeroF = _mm_setzero_ps();
    __m256i bits = _mm256_setzero_si256();
    size_t outside = 0;
    // The interval of the last vector's last pixel: along a row the depth
    // mostly stays in one, and four pixels inside it need no search.
    int cur = 0;
    __m256d curLo = first, curHi = _mm256_set1_pd(nodes[1]);
    const __m128i allLanes = _mm_set1_epi32(-1);
    for (; c + 4 <= n; c += 4)
    {
      const __m256d d = _mm256_cvtps_pd(_mm_loadu_ps(depth + c));
      __m256d z = d;
      if (vergence)
      {
        const __m256d isInf = _mm256_cmp_pd(_mm256_and_pd(d, magnitude), infinity, _CMP_EQ_OQ);
        z = _mm256_andnot_pd(isInf, _mm256_div_pd(one, d)); // 0 at infinity
      }
      __m256d k, lo, hi;
      __m128i inside, pastLast;
      // In [nodes[cur], nodes[cur + 1]): the interior's node cur (at the
      // first node itself t comes out +0, as there), none clamped.
      if (_mm256_movemask_pd(_mm256_and_pd(_mm256_cmp_pd(curLo, z, _CMP_LE_OQ), _mm256_cmp_pd(z, curHi, _CMP_LT_OQ))) == 0xF)
      {
        k = _mm256_set1_pd(cur);
        lo = curLo;
        hi = curHi;
        inside = allLanes;
        pastLast = _mm_setzero_si128();
      }
      else
      {
        const __m256d above = _mm256_cmp_pd(z, first, _CMP_GT_OQ), below = _mm256_cmp_pd(z, first, _CMP_LT_OQ);
        const __m256d atLast = _mm256_cmp_pd(z, last, _CMP_GE_OQ), beyond = _mm256_cmp_pd(z, last, _CMP_GT_OQ);
        outside += static_cast<size_t>(__builtin_popcount(_mm256_movemask_pd(_mm256_or_pd(below, beyond))));
        // The last inner node at or below z (none for NaN) and the node
        // after it, by blends along the ascending nodes (gathers cost more).
        k = _mm256_setzero_pd();
        lo = first;
        hi = _mm256_set1_pd(nodes[1]);
        for (int j = 1; j < count - 1; ++j)
        {
          const __m256d reached = _mm256_cmp_pd(_mm256_set1_pd(nodes[j]), z, _CMP_LE_OQ);
          k = _mm256_blendv_pd(k, _mm256_set1_pd(j), reached);
          lo = _mm256_blendv_pd(lo, _mm256_set1_pd(nodes[j]), reached);
          hi = _mm256_blendv_pd(hi, _mm256_set1_pd(nodes[j + 1]), reached);
        }
        const __m256d interior = _mm256_andnot_pd(atLast, above);
        inside = lanes4(interior);
        pastLast = lanes4(atLast);
        if (_mm256_movemask_pd(interior) & 8)
        {
          alignas(32) double lanes[4];
          _mm256_store_pd(lanes, k);
          cur = static_cast<int>(lanes[3]);
          curLo = _mm256_set1_pd(nodes[cur]);
          curHi = _mm256_set1_pd(nodes[cur + 1]);
        }
      }
      const __m128i ki = _mm256_cvttpd_epi32(k);
      __m128 w = _mm256_cvtpd_ps(_mm256_div_pd(_mm256_sub_pd(z, lo), _mm256_sub_pd(hi, lo)));
      // Rounding right below the next node: that node, t = 0.
      const __m128 next = _mm_cmp_ps(w, oneF, _CMP_GE_OQ);
      __m128i node = _mm_add_epi32(ki, _mm_and_si128(_mm_castps_si128(next), oneI));
      w = _mm_andnot_ps(next, w);
      // Between the first and the last node: those; at or past the last:
      // the last, t = 0; else (below, at the first, NaN) node 0, t = 0.
      node = _mm_or_si128(_mm_and_si128(inside, node), _mm_and_si128(pastLast, lastNode));
      w = _mm_and_ps(_mm_castsi128_ps(inside), w);
      // Planes used: 1 << (i0 & 63), and 2 << (i0 & 63) where t > 0.
      const __m256i shift = _mm256_cvtepi32_epi64(_mm_and_si128(node, _mm_set1_epi32(63)));
      const __m256i positive = _mm256_cvtepi32_epi64(_mm_castps_si128(_mm_cmp_ps(w, zeroF, _CMP_GT_OQ)));
      bits = _mm256_or_si256(bits, _mm256_sllv_epi64(_mm256_set1_epi64x(1), shift));
      bits = _mm256_or_si256(bits, _mm256_and_si256(positive, _mm256_sllv_epi64(_mm256_set1_epi64x(2), shift)));
      float* pair = reinterpret_cast<float*>(i0 + 2 * c);
      _mm_storeu_ps(pair, _mm_unpacklo_ps(_mm_castsi128_ps(node), w));
      _mm_storeu_ps(pair + 4, _mm_unpackhi_ps(_mm_castsi128_ps(node), w));
    }
    alignas(32) uint64_t lanes[4];
    _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), bits);
    *planeBits |= lanes[0] | lanes[1] | lanes[2] | lanes[3];
    *clamped += outside;
  }
  _mm256_zeroupper();
  depthWeightsRowScalar(depth + c, n - c, nodes, count, vergence, i0 + c * stride, t + c * stride, stride, planeBits,
    clamped);
}

// Interleaved complex products, four (AVX2) or eight (AVX-512) at a time:
// with b's real parts duplicated (moveldup) and imaginary parts duplicated
// (movehdup), a * b = a * b.re -+ swap(a) * b.im, one fmaddsub.
__attribute__((target("avx2,fma"))) void complexMultiplyAVX2(
  const float* a, const float* b, float* d, size_t n, bool accumulate)
{
  size_t i = 0;
  for (; i + 8 <= 2 * n; i += 8)
  {
    const __m256 av = _mm256_loadu_ps(a + i), bv = _mm256_loadu_ps(b + i);
    const __m256 swapped = _mm256_permute_ps(av, 0xB1);
    const __m256 prod =
      _mm256_fmaddsub_ps(av, _mm256_moveldup_ps(bv), _mm256_mul_ps(swapped, _mm256_movehdup_ps(bv)));
    _mm256_storeu_ps(d + i, accumulate ? _mm256_add_ps(_mm256_loadu_ps(d + i), prod) : prod);
  }
  complexMultiplyScalar(a + i, b + i, d + i, n - i / 2, accumulate);
}

__attribute__((target("avx2,fma"))) void multiplyAddAVX2(float* d, const float* w, const float* s, size_t n)
{
  size_t i = 0;
  for (; i + 8 <= n; i += 8)
    _mm256_storeu_ps(d + i, _mm256_fmadd_ps(_mm256_loadu_ps(w + i), _mm256_loadu_ps(s + i), _mm256_loadu_ps(d + i)));
  multiplyAddScalar(d + i, w + i, s + i, n - i);
}

// Four (i0, t) pairs next to each other, one a 64-bit lane with t in its
// upper half: each lane's pair(t), moved down 32, shifted by its i0.
__attribute__((target("avx2,fma"))) inline __m256i weighingPairBitsAVX2(const int32_t* p)
{
  const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  const __m256 vf = _mm256_castsi256_ps(v); // the lower halves' compares are not used
  const __m256i pair = _mm256_or_si256(
    _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps(vf, _mm256_set1_ps(1.0f), _CMP_NEQ_UQ)), _mm256_set1_epi32(1)),
    _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps(vf, _mm256_setzero_ps(), _CMP_NEQ_UQ)), _mm256_set1_epi32(2)));
  return _mm256_sllv_epi64(_mm256_srli_epi64(pair, 32), _mm256_and_si256(v, _mm256_set1_epi64x(0xffffffff)));
}

// Eight elements at a time through gathers, their bits shifted in 64-bit
// lanes. Pairs (i0, t) next to each other (AxisWeight's layout) take no
// gathers: each 64-bit lane holds one, t in its upper half, so its bits
// move down 32 and shift by the lower half, four pairs a load (the node
// list at 1024 x 1024: gathers were most of its time).
__attribute__((target("avx2,fma"))) uint64_t weighingPlaneBitsAVX2(
  const int32_t* i0, const float* t, size_t stride, size_t n)
{
  const int s = static_cast<int>(stride);
  const __m256i idx = _mm256_setr_epi32(0, s, 2 * s, 3 * s, 4 * s, 5 * s, 6 * s, 7 * s);
  const __m256 one = _mm256_set1_ps(1.0f), zero = _mm256_setzero_ps();
  const __m256i bit0 = _mm256_set1_epi32(1), bit1 = _mm256_set1_epi32(2);
  __m256i acc = _mm256_setzero_si256();
  size_t i = 0;
  if (stride == 2 && static_cast<const void*>(t) == static_cast<const void*>(i0 + 1))
  {
    __m256i acc2 = _mm256_setzero_si256();
    for (; i + 8 <= n; i += 8)
    {
      acc = _mm256_or_si256(acc, weighingPairBitsAVX2(i0 + 2 * i));
      acc2 = _mm256_or_si256(acc2, weighingPairBitsAVX2(i0 + 2 * i + 8));
    }
    if (i + 4 <= n)
    {
      acc = _mm256_or_si256(acc, weighingPairBitsAVX2(i0 + 2 * i));
      i += 4;
    }
    acc = _mm256_or_si256(acc, acc2);
  }
  else
  {
    for (; i + 8 <= n; i += 8)
    {
      const __m256i vi = _mm256_i32gather_epi32(reinterpret_cast<const int*>(i0 + i * stride), idx, 4);
      const __m256 vt = _mm256_i32gather_ps(t + i * stride, idx, 4);
      const __m256i pair = _mm256_or_si256(
        _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps(vt, one, _CMP_NEQ_UQ)), bit0),
        _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps(vt, zero, _CMP_NEQ_UQ)), bit1));
      acc = _mm256_or_si256(acc, _mm256_sllv_epi64(_mm256_cvtepu32_epi64(_mm256_castsi256_si128(pair)),
                                   _mm256_cvtepu32_epi64(_mm256_castsi256_si128(vi))));
      acc = _mm256_or_si256(acc, _mm256_sllv_epi64(_mm256_cvtepu32_epi64(_mm256_extracti128_si256(pair, 1)),
                                   _mm256_cvtepu32_epi64(_mm256_extracti128_si256(vi, 1))));
    }
  }
  alignas(32) uint64_t lanes[4];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), acc);
  return lanes[0] | lanes[1] | lanes[2] | lanes[3] |
    weighingPlaneBitsScalar(i0 + i * stride, t + i * stride, stride, n - i);
}

__attribute__((target("avx2,fma"))) void bilinearRowsAVX2(float* const* d, size_t maps, const float* u,
  const float* v, size_t n, const float* a0, const float* da, const float* db, const float* dd)
{
  const size_t full = n / 8 * 8;
  const __m256i tail = firstLanes8(n - full);
  for (size_t i = 0; i < maps; ++i)
  {
    const __m256 A = _mm256_set1_ps(a0[i]), DA = _mm256_set1_ps(da[i]), DB = _mm256_set1_ps(db[i]),
                 DD = _mm256_set1_ps(dd[i]);
    float* di = d[i];
    for (size_t x = 0; x < full; x += 8)
    {
      const __m256 ux = _mm256_loadu_ps(u + x);
      _mm256_storeu_ps(di + x, _mm256_fmadd_ps(_mm256_loadu_ps(v + x), _mm256_fmadd_ps(ux, DD, DB), _mm256_fmadd_ps(ux, DA, A)));
    }
    if (full < n)
    {
      const __m256 ux = _mm256_maskload_ps(u + full, tail), vx = _mm256_maskload_ps(v + full, tail);
      _mm256_maskstore_ps(di + full, tail, _mm256_fmadd_ps(vx, _mm256_fmadd_ps(ux, DD, DB), _mm256_fmadd_ps(ux, DA, A)));
    }
  }
}

__attribute__((target("avx2,fma"))) void scaleAddAVX2(float* d, float v, const float* s, size_t n)
{
  const __m256 vv = _mm256_set1_ps(v);
  size_t i = 0;
  for (; i + 8 <= n; i += 8)
    _mm256_storeu_ps(d + i, _mm256_fmadd_ps(vv, _mm256_loadu_ps(s + i), _mm256_loadu_ps(d + i)));
  scaleAddScalar(d + i, v, s + i, n - i);
}

// The correlation vectorised across output pixels: each tap is broadcast
// and multiplies a run of consecutive source pixels. A block of NV vectors
// of outputs is held in registers over all the taps, in S copies that take
// the taps in turn (t mod S) and are summed at the end: at least eight
// independent multiply-add chains, so the adds' latency does not bound a
// narrow run. Taps are visited through a table of source pointers (tap t =
// i kw + j reads rows[i] + j). The last vector of a run is masked: a
// masked load reads nothing beyond the lanes it keeps (the source rows hold
// only n + kw - 1 values).
template <int NV, bool Masked>
__attribute__((target("avx2,fma"))) inline void correlateBlockAVX2(
  float* d, const float* w, const float* k, const float* const* tap, int taps, size_t x, int lastLanes)
{
  constexpr int S = NV >= 4 ? 2 : NV == 2 ? 4 : 8;
  const __m256i keep = _mm256_cmpgt_epi32(_mm256_set1_epi32(lastLanes), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  __m256 acc[S][NV];
  for (int s = 0; s < S; ++s)
    for (int v = 0; v < NV; ++v)
      acc[s][v] = _mm256_setzero_ps();
  int t = 0;
  for (; t + S <= taps; t += S)
    for (int s = 0; s < S; ++s)
    {
      const __m256 kv = _mm256_broadcast_ss(k + t + s);
      const float* p = tap[t + s] + x;
      for (int v = 0; v < NV; ++v)
        acc[s][v] = _mm256_fmadd_ps(kv, (Masked && v == NV - 1 ? _mm256_maskload_ps(p + 8 * v, keep) : _mm256_loadu_ps(p + 8 * v)), acc[s][v]);
    }
  for (; t < taps; ++t)
  {
    const __m256 kv = _mm256_broadcast_ss(k + t);
    const float* p = tap[t] + x;
    for (int v = 0; v < NV; ++v)
      acc[0][v] = _mm256_fmadd_ps(kv, (Masked && v == NV - 1 ? _mm256_maskload_ps(p + 8 * v, keep) : _mm256_loadu_ps(p + 8 * v)), acc[0][v]);
  }
  for (int v = 0; v < NV; ++v)
  {
    __m256 sum = acc[0][v];
    for (int s = 1; s < S; ++s)
      sum = _mm256_add_ps(sum, acc[s][v]);
    float* dv = d + x + 8 * v;
    const float* wv = w + x + 8 * v;
    if (Masked && v == NV - 1)
      _mm256_maskstore_ps(dv, keep, _mm256_fmadd_ps(_mm256_maskload_ps(wv, keep), sum, _mm256_maskload_ps(dv, keep)));
    else
      _mm256_storeu_ps(dv, _mm256_fmadd_ps(_mm256_loadu_ps(wv), sum, _mm256_loadu_ps(dv)));
  }
}

// The table of source pointers, one per tap.
inline void tapPointers(const float* const* rows, int kw, int kh, const float** tap)
{
  for (int i = 0; i < kh; ++i)
    for (int j = 0; j < kw; ++j)
      tap[i * kw + j] = rows[i] + j;
}

constexpr int kMaxStackTaps = 1024;

__attribute__((target("avx2,fma"))) void weightedCorrelateAddAVX2(
  float* d, const float* w, const float* k, int kw, int kh, const float* const* rows, size_t n)
{
  const int taps = kw * kh;
  const float* stackTaps[kMaxStackTaps];
  std::vector<const float*> heapTaps(taps > kMaxStackTaps ? taps : 0); // a kernel wider than 32 x 32
  const float** tap = taps > kMaxStackTaps ? heapTaps.data() : stackTaps;
  tapPointers(rows, kw, kh, tap);
  size_t x = 0;
  for (; x + 32 <= n; x += 32)
    correlateBlockAVX2<4, false>(d, w, k, tap, taps, x, 8);
  const size_t left = n - x; // 0 to 31: one block of 1 to 4 vectors, the last masked
  const int lanes = static_cast<int>(left % 8 == 0 ? 8 : left % 8);
  switch ((left + 7) / 8)
  {
    case 1:
      return lanes == 8 ? correlateBlockAVX2<1, false>(d, w, k, tap, taps, x, lanes)
                         : correlateBlockAVX2<1, true>(d, w, k, tap, taps, x, lanes);
    case 2:
      return lanes == 8 ? correlateBlockAVX2<2, false>(d, w, k, tap, taps, x, lanes)
                         : correlateBlockAVX2<2, true>(d, w, k, tap, taps, x, lanes);
    case 3:
      return lanes == 8 ? correlateBlockAVX2<3, false>(d, w, k, tap, taps, x, lanes)
                         : correlateBlockAVX2<3, true>(d, w, k, tap, taps, x, lanes);
    case 4:
      return lanes == 8 ? correlateBlockAVX2<4, false>(d, w, k, tap, taps, x, lanes)
                         : correlateBlockAVX2<4, true>(d, w, k, tap, taps, x, lanes);
    default:
      return;
  }
}

template <int NV, bool Masked>
__attribute__((target("avx512f"))) inline void correlateBlockAVX512(
  float* d, const float* w, const float* k, const float* const* tap, int taps, size_t x, int lastLanes)
{
  constexpr int S = NV >= 4 ? 2 : NV == 2 ? 4 : 8;
  const __mmask16 keep = static_cast<__mmask16>((1u << lastLanes) - 1u);
  __m512 acc[S][NV];
  for (int s = 0; s < S; ++s)
    for (int v = 0; v < NV; ++v)
      acc[s][v] = _mm512_setzero_ps();
  int t = 0;
  for (; t + S <= taps; t += S)
    for (int s = 0; s < S; ++s)
    {
      const __m512 kv = _mm512_set1_ps(k[t + s]);
      const float* p = tap[t + s] + x;
      for (int v = 0; v < NV; ++v)
        acc[s][v] = _mm512_fmadd_ps(kv, (Masked && v == NV - 1 ? _mm512_maskz_loadu_ps(keep, p + 16 * v) : _mm512_loadu_ps(p + 16 * v)), acc[s][v]);
    }
  for (; t < taps; ++t)
  {
    const __m512 kv = _mm512_set1_ps(k[t]);
    const float* p = tap[t] + x;
    for (int v = 0; v < NV; ++v)
      acc[0][v] = _mm512_fmadd_ps(kv, (Masked && v == NV - 1 ? _mm512_maskz_loadu_ps(keep, p + 16 * v) : _mm512_loadu_ps(p + 16 * v)), acc[0][v]);
  }
  for (int v = 0; v < NV; ++v)
  {
    __m512 sum = acc[0][v];
    for (int s = 1; s < S; ++s)
      sum = _mm512_add_ps(sum, acc[s][v]);
    float* dv = d + x + 16 * v;
    const float* wv = w + x + 16 * v;
    if (Masked && v == NV - 1)
      _mm512_mask_storeu_ps(dv, keep, _mm512_fmadd_ps(_mm512_maskz_loadu_ps(keep, wv), sum, _mm512_maskz_loadu_ps(keep, dv)));
    else
      _mm512_storeu_ps(dv, _mm512_fmadd_ps(_mm512_loadu_ps(wv), sum, _mm512_loadu_ps(dv)));
  }
}

__attribute__((target("avx512f"))) void weightedCorrelateAddAVX512(
  float* d, const float* w, const float* k, int kw, int kh, const float* const* rows, size_t n)
{
  const int taps = kw * kh;
  const float* stackTaps[kMaxStackTaps];
  std::vector<const float*> heapTaps(taps > kMaxStackTaps ? taps : 0); // a kernel wider than 32 x 32
  const float** tap = taps > kMaxStackTaps ? heapTaps.data() : stackTaps;
  tapPointers(rows, kw, kh, tap);
  size_t x = 0;
  for (; x + 64 <= n; x += 64)
    correlateBlockAVX512<4, false>(d, w, k, tap, taps, x, 16);
  const size_t left = n - x; // 0 to 63
  const int lanes = static_cast<int>(left % 16 == 0 ? 16 : left % 16);
  switch ((left + 15) / 16)
  {
    case 1:
      return lanes == 16 ? correlateBlockAVX512<1, false>(d, w, k, tap, taps, x, lanes)
                          : correlateBlockAVX512<1, true>(d, w, k, tap, taps, x, lanes);
    case 2:
      return lanes == 16 ? correlateBlockAVX512<2, false>(d, w, k, tap, taps, x, lanes)
                          : correlateBlockAVX512<2, true>(d, w, k, tap, taps, x, lanes);
    case 3:
      return lanes == 16 ? correlateBlockAVX512<3, false>(d, w, k, tap, taps, x, lanes)
                          : correlateBlockAVX512<3, true>(d, w, k, tap, taps, x, lanes);
    case 4:
      return lanes == 16 ? correlateBlockAVX512<4, false>(d, w, k, tap, taps, x, lanes)
                          : correlateBlockAVX512<4, true>(d, w, k, tap, taps, x, lanes);
    default:
      return;
  }
}

__attribute__((target("avx512f"))) void complexMultiplyAVX512(
  const float* a, const float* b, float* d, size_t n, bool accumulate)
{
  size_t i = 0;
  for (; i + 16 <= 2 * n; i += 16)
  {
    const __m512 av = _mm512_loadu_ps(a + i), bv = _mm512_loadu_ps(b + i);
    const __m512 swapped = _mm512_permute_ps(av, 0xB1);
    const __m512 prod =
      _mm512_fmaddsub_ps(av, _mm512_moveldup_ps(bv), _mm512_mul_ps(swapped, _mm512_movehdup_ps(bv)));
    _mm512_storeu_ps(d + i, accumulate ? _mm512_add_ps(_mm512_loadu_ps(d + i), prod) : prod);
  }
  complexMultiplyScalar(a + i, b + i, d + i, n - i / 2, accumulate);
}

__attribute__((target("avx512f"))) void multiplyAddAVX512(float* d, const float* w, const float* s, size_t n)
{
  size_t i = 0;
  for (; i + 16 <= n; i += 16)
    _mm512_storeu_ps(d + i, _mm512_fmadd_ps(_mm512_loadu_ps(w + i), _mm512_loadu_ps(s + i), _mm512_loadu_ps(d + i)));
  multiplyAddScalar(d + i, w + i, s + i, n - i);
}

__attribute__((target("avx512f"))) void bilinearRowsAVX512(float* const* d, size_t maps, const float* u,
  const float* v, size_t n, const float* a0, const float* da, const float* db, const float* dd)
{
  const size_t full = n / 16 * 16;
  const __mmask16 tail = static_cast<__mmask16>((1u << (n - full)) - 1u);
  for (size_t i = 0; i < maps; ++i)
  {
    const __m512 A = _mm512_set1_ps(a0[i]), DA = _mm512_set1_ps(da[i]), DB = _mm512_set1_ps(db[i]),
                 DD = _mm512_set1_ps(dd[i]);
    float* di = d[i];
    for (size_t x = 0; x < full; x += 16)
    {
      const __m512 ux = _mm512_loadu_ps(u + x);
      _mm512_storeu_ps(di + x, _mm512_fmadd_ps(_mm512_loadu_ps(v + x), _mm512_fmadd_ps(ux, DD, DB), _mm512_fmadd_ps(ux, DA, A)));
    }
    if (full < n)
    {
      const __m512 ux = _mm512_maskz_loadu_ps(tail, u + full), vx = _mm512_maskz_loadu_ps(tail, v + full);
      _mm512_mask_storeu_ps(di + full, tail, _mm512_fmadd_ps(vx, _mm512_fmadd_ps(ux, DD, DB), _mm512_fmadd_ps(ux, DA, A)));
    }
  }
}

__attribute__((target("avx512f"))) void scaleAddAVX512(float* d, float v, const float* s, size_t n)
{
  const __m512 vv = _mm512_set1_ps(v);
  size_t i = 0;
  for (; i + 16 <= n; i += 16)
    _mm512_storeu_ps(d + i, _mm512_fmadd_ps(vv, _mm512_loadu_ps(s + i), _mm512_loadu_ps(d + i)));
  scaleAddScalar(d + i, v, s + i, n - i);
}
#endif

// The default: AVX2 where the processor has it. Measured on this project's
// machine (Benchmarks.md): AVX-512 is no faster than AVX2 on these
// memory-bound loops (the 9 x 9 x 8 grid at 1024: 187 ms against 182 ms,
// scalar 207 ms) and lowers the clock of the whole core on some processors.
SimdPath preferred()
{
  if (simdPathSupported(SimdPath::AVX2))
    return SimdPath::AVX2;
  if (simdPathSupported(SimdPath::AVX512))
    return SimdPath::AVX512;
  return SimdPath::Scalar;
}

SimdPath fromEnvironment()
{
  const char* e = std::getenv("LENSSIM_SIMD");
  if (!e || !*e)
    return preferred();
  const std::string v = e;
  SimdPath p;
  if (v == "scalar")
    p = SimdPath::Scalar;
  else if (v == "avx2")
    p = SimdPath::AVX2;
  else if (v == "avx512")
    p = SimdPath::AVX512;
  else
    throw LensError("LENSSIM_SIMD '" + v + "': expected scalar, avx2 or avx512");
  if (!simdPathSupported(p))
    throw LensError("LENSSIM_SIMD '" + v + "': this processor cannot run that path");
  return p;
}

std::atomic<int>& current()
{
  static std::atomic<int> p{ -1 };
  return p;
}
} // namespace

bool simdPathSupported(SimdPath p)
{
#ifdef LENSSIM_X86
  switch (p)
  {
    case SimdPath::Scalar:
      return true;
    case SimdPath::AVX2:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case SimdPath::AVX512:
      return __builtin_cpu_supports("avx512f");
  }
  return false;
#else
  return p == SimdPath::Scalar;
#endif
}

const char* simdPathName(SimdPath p)
{
  return p == SimdPath::AVX512 ? "avx512" : p == SimdPath::AVX2 ? "avx2" : "scalar";
}

SimdPath simdPath()
{
  int p = current().load(std::memory_order_relaxed);
  if (p < 0)
  {
    // Decided once; every thread then sees the same path.
    static const SimdPath chosen = fromEnvironment();
    int expected = -1;
    current().compare_exchange_strong(expected, static_cast<int>(chosen));
    p = current().load();
  }
  return static_cast<SimdPath>(p);
}

void setSimdPath(SimdPath p)
{
  if (!simdPathSupported(p))
    throw LensError(std::string("SIMD path ") + simdPathName(p) + ": this processor cannot run it");
  current().store(static_cast<int>(p));
}

void complexMultiply(const float* a, const float* b, float* d, size_t n, bool accumulate)
{
#ifdef LENSSIM_X86
  switch (simdPath())
  {
    case SimdPath::AVX512:
      return complexMultiplyAVX512(a, b, d, n, accumulate);
    case SimdPath::AVX2:
      return complexMultiplyAVX2(a, b, d, n, accumulate);
    case SimdPath::Scalar:
      break;
  }
#endif
  complexMultiplyScalar(a, b, d, n, accumulate);
}

uint64_t weighingPlaneBits(const int32_t* i0, const float* t, size_t stride, size_t n)
{
#ifdef LENSSIM_X86
  // AVX-512 takes the AVX2 path here: memory, not the width, sets the pace
  // (the gathers did before the pairs' path).
  if (simdPath() != SimdPath::Scalar)
    return weighingPlaneBitsAVX2(i0, t, stride, n);
#endif
  return weighingPlaneBitsScalar(i0, t, stride, n);
}

void bilinearRows(float* const* d, size_t maps, const float* u, const float* v, size_t n, const float* a0,
  const float* da, const float* db, const float* dd)
{
#ifdef LENSSIM_X86
  switch (simdPath())
  {
    case SimdPath::AVX512:
      return bilinearRowsAVX512(d, maps, u, v, n, a0, da, db, dd);
    case SimdPath::AVX2:
      return bilinearRowsAVX2(d, maps, u, v, n, a0, da, db, dd);
    case SimdPath::Scalar:
      break;
  }
#endif
  bilinearRowsScalar(d, maps, u, v, n, a0, da, db, dd);
}

void multiplyAdd(float* d, const float* w, const float* s, size_t n)
{
#ifdef LENSSIM_X86
  switch (simdPath())
  {
    case SimdPath::AVX512:
      return multiplyAddAVX512(d, w, s, n);
    case SimdPath::AVX2:
      return multiplyAddAVX2(d, w, s, n);
    case SimdPath::Scalar:
      break;
  }
#endif
  multiplyAddScalar(d, w, s, n);
}

void weightedCorrelateAdd(float* d, const float* w, const float* k, int kw, int kh, const float* const* rows, size_t n)
{
#ifdef LENSSIM_X86
  switch (simdPath())
  {
    case SimdPath::AVX512:
      return weightedCorrelateAddAVX512(d, w, k, kw, kh, rows, n);
    case SimdPath::AVX2:
      return weightedCorrelateAddAVX2(d, w, k, kw, kh, rows, n);
    case SimdPath::Scalar:
      break;
  }
#endif
  weightedCorrelateAddScalar(d, w, k, kw, kh, rows, n);
}

void scaleAdd(float* d, float v, const float* s, size_t n)
{
#ifdef LENSSIM_X86
  switch (simdPath())
  {
    case SimdPath::AVX512:
      return scaleAddAVX512(d, v, s, n);
    case SimdPath::AVX2:
      return scaleAddAVX2(d, v, s, n);
    case SimdPath::Scalar:
      break;
  }
#endif
  scaleAddScalar(d, v, s, n);
}

void turnColors3Clamped(
  const float* const* src, size_t rows, const float* m, float* const* dst, size_t dstStride, size_t n)
{
#ifdef LENSSIM_X86
  switch (simdPath())
  {
    case SimdPath::AVX512:
      return turnColors3AVX512<true>(src, rows, m, dst, dstStride, n, n, nullptr, nullptr);
    case SimdPath::AVX2:
      return turnColors3AVX2<true>(src, rows, m, dst, dstStride, n, n, nullptr, nullptr);
    case SimdPath::Scalar:
      break;
  }
#endif
  turnColors3Scalar<true>(src, rows, m, dst, dstStride, n, n, nullptr, nullptr);
}

void turnColors3(const float* const* src, size_t rows, const float* m, float* const* dst, size_t dstStride, size_t n,
  size_t padTo, float* lo, float* hi)
{
  if (padTo < n)
    throw LensError("internal: a colour turn's rows padded to fewer samples than they hold");
#ifdef LENSSIM_X86
  switch (simdPath())
  {
    case SimdPath::AVX512:
      return turnColors3AVX512<false>(src, rows, m, dst, dstStride, n, padTo, lo, hi);
    case SimdPath::AVX2:
      return turnColors3AVX2<false>(src, rows, m, dst, dstStride, n, padTo, lo, hi);
    case SimdPath::Scalar:
      break;
  }
#endif
  turnColors3Scalar<false>(src, rows, m, dst, dstStride, n, padTo, lo, hi);
}
bool factorRow(float* d, const float* f, const int32_t* i0, const float* t, size_t stride, size_t n, int32_t idx)
{
#ifdef LENSSIM_X86
  // AVX-512 takes the AVX2 path, as weighingPlaneBits does.
  if (simdPath() != SimdPath::Scalar)
    return factorRowAVX2(d, f, i0, t, stride, n, idx);
#endif
  return factorRowScalar(d, f, i0, t, stride, n, idx);
}

bool splitWeights(const int32_t* i0, const float* t, size_t stride, size_t n, int32_t* i0Out, float* tOut, float* lo,
  float* hi)
{
#ifdef LENSSIM_X86
  if (simdPath() != SimdPath::Scalar)
    return splitWeightsAVX2(i0, t, stride, n, i0Out, tOut, lo, hi);
#endif
  return splitWeightsScalar(i0, t, stride, n, i0Out, tOut, lo, hi);
}

bool blockDepthRange(const int32_t* i0, const float* t, size_t stride, size_t rowStride, size_t rows, size_t n,
  float* lo, float* hi)
{
#ifdef LENSSIM_X86
  if (simdPath() != SimdPath::Scalar)
    return blockDepthRangeAVX2(i0, t, stride, rowStride, rows, n, lo, hi);
#endif
  return blockDepthRangeScalar(i0, t, stride, rowStride, rows, n, lo, hi);
}

void cellRanges(const float* rows, size_t stride, size_t nrows, size_t n, size_t cell, float* lo, float* hi)
{
#ifdef LENSSIM_X86
  // AVX-512 takes the AVX2 path, as colorMoments3 does: the frame's rows
  // stream from memory.
  if (simdPath() != SimdPath::Scalar && cell % 8 == 0)
    return cellRangesAVX2(rows, stride, nrows, n, cell, lo, hi);
#endif
  cellRangesScalar(rows, stride, nrows, n, cell, lo, hi);
}

void depthWeightsRow(const float* d, size_t n, const double* nodes, int count, bool vergence, int32_t* i0, float* t,
  size_t stride, uint64_t* planeBits, size_t* clamped)
{
#ifdef LENSSIM_X86
  // AVX-512 takes the AVX2 path: the divisions set the pace.
  if (simdPath() != SimdPath::Scalar)
    return depthWeightsRowAVX2(d, n, nodes, count, vergence, i0, t, stride, planeBits, clamped);
#endif
  depthWeightsRowScalar(d, n, nodes, count, vergence, i0, t, stride, planeBits, clamped);
}

void colorMoments3(const float* const* rows, size_t nrows, size_t n, double* m)
{
#ifdef LENSSIM_X86
  // AVX-512 takes the AVX2 path: memory, not the width, sets the pace (the
  // block's rows come from the frame, a few cache lines each).
  if (simdPath() != SimdPath::Scalar)
    return colorMoments3AVX2(rows, nrows, n, m);
#endif
  colorMoments3Scalar(rows, nrows, n, m);
}
} // namespace lenssim
