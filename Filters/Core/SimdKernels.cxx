#include "SimdKernels.h"

#include "LensError.h"

#include <atomic>
#include <cstdlib>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define LENSSIM_X86 1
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

void scaleAddScalar(float* d, float v, const float* s, size_t n)
{
  for (size_t i = 0; i < n; ++i)
    d[i] += v * s[i];
}

#ifdef LENSSIM_X86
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

__attribute__((target("avx2,fma"))) void scaleAddAVX2(float* d, float v, const float* s, size_t n)
{
  const __m256 vv = _mm256_set1_ps(v);
  size_t i = 0;
  for (; i + 8 <= n; i += 8)
    _mm256_storeu_ps(d + i, _mm256_fmadd_ps(vv, _mm256_loadu_ps(s + i), _mm256_loadu_ps(d + i)));
  scaleAddScalar(d + i, v, s + i, n - i);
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
} // namespace lenssim
