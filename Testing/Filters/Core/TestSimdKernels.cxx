// Every vector path of the engine's inner loops against the scalar path, to
// float rounding, on lengths that exercise every remainder loop; and the
// path forced by LENSSIM_SIMD as the engine sees it.
#include "SimdKernels.h"

#include "LensError.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

using namespace lenssim;

namespace
{
std::vector<float> randoms(size_t n, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  std::vector<float> v(n);
  for (float& x : v)
    x = u(rng);
  return v;
}

std::vector<SimdPath> supportedPaths()
{
  std::vector<SimdPath> p;
  for (SimdPath s : { SimdPath::Scalar, SimdPath::AVX2, SimdPath::AVX512 })
    if (simdPathSupported(s))
      p.push_back(s);
  return p;
}

struct RestorePath
{
  SimdPath saved = simdPath();
  ~RestorePath() { setSimdPath(saved); }
};
} // namespace

TEST(SimdKernels, ComplexProductsAgreeWithScalar)
{
  RestorePath restore;
  // 0 to 40 complex numbers: below, at and past every vector width (4 and
  // 8 complex) and their remainders.
  for (size_t n = 0; n <= 40; ++n)
    for (bool acc : { false, true })
    {
      const auto a = randoms(2 * n, 1 + static_cast<unsigned>(n)), b = randoms(2 * n, 100 + static_cast<unsigned>(n));
      const auto start = randoms(2 * n, 200 + static_cast<unsigned>(n));
      setSimdPath(SimdPath::Scalar);
      std::vector<float> want = start;
      complexMultiply(a.data(), b.data(), want.data(), n, acc);
      // The definition, in double.
      for (size_t i = 0; i < n; ++i)
      {
        const double re = double(a[2 * i]) * b[2 * i] - double(a[2 * i + 1]) * b[2 * i + 1];
        const double im = double(a[2 * i]) * b[2 * i + 1] + double(a[2 * i + 1]) * b[2 * i];
        ASSERT_NEAR(want[2 * i], (acc ? start[2 * i] : 0) + re, 1e-5);
        ASSERT_NEAR(want[2 * i + 1], (acc ? start[2 * i + 1] : 0) + im, 1e-5);
      }
      for (SimdPath p : supportedPaths())
      {
        setSimdPath(p);
        std::vector<float> got = start;
        complexMultiply(a.data(), b.data(), got.data(), n, acc);
        for (size_t i = 0; i < got.size(); ++i)
          ASSERT_NEAR(got[i], want[i], 4e-6f * (1 + std::abs(want[i]))) << simdPathName(p) << " n=" << n << " i=" << i;
      }
    }
}

TEST(SimdKernels, MultiplyAddAgreesWithScalar)
{
  RestorePath restore;
  for (size_t n = 0; n <= 70; ++n)
  {
    const auto w = randoms(n, 7 + static_cast<unsigned>(n)), s = randoms(n, 70 + static_cast<unsigned>(n));
    const auto start = randoms(n, 700 + static_cast<unsigned>(n));
    std::vector<float> want = start;
    for (size_t i = 0; i < n; ++i)
      want[i] += w[i] * s[i];
    for (SimdPath p : supportedPaths())
    {
      setSimdPath(p);
      std::vector<float> got = start;
      multiplyAdd(got.data(), w.data(), s.data(), n);
      for (size_t i = 0; i < n; ++i)
        ASSERT_NEAR(got[i], want[i], 4e-6f * (1 + std::abs(want[i]))) << simdPathName(p) << " n=" << n;
    }
  }
}

// The planes that weigh, as bits, from an array of structs (stride 2
// words, as AxisWeight; and 3 and 1): t at 0, 1, NaN and between, i0 over
// [0, 63] and runs of one i0, every remainder; against the bits set one
// element at a time, bit for bit.
TEST(SimdKernels, WeighingPlaneBitsAgreeWithOneAtATime)
{
  RestorePath restore;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> plane(0, 63), kind(0, 4);
  std::uniform_real_distribution<float> u(0, 1);
  for (size_t stride : { 3, 2, 1 })
    for (size_t n = 0; n <= 70; ++n)
      for (int trial = 0; trial < 4; ++trial)
      {
        std::vector<int32_t> words(stride * n + 1, 0);
        const int run = plane(rng);
        for (size_t i = 0; i < n; ++i)
        {
          const int k = kind(rng);
          const float t = k == 0 ? 0.0f : k == 1 ? 1.0f : k == 2 ? NAN : u(rng);
          words[i * stride] = trial % 2 ? run : plane(rng);
          if (stride > 1)
            std::memcpy(&words[i * stride + 1], &t, sizeof(float));
        }
        // Stride 1: the i0 in words, the t in an array of their own.
        std::vector<float> ts(n);
        for (size_t i = 0; i < n; ++i)
          ts[i] = kind(rng) == 0 ? 0.0f : u(rng);
        const float* t = stride > 1 ? reinterpret_cast<const float*>(words.data() + 1) : ts.data();
        uint64_t want = 0;
        for (size_t i = 0; i < n; ++i)
        {
          const float v = t[i * stride];
          want |= static_cast<uint64_t>((v != 1.0f ? 1u : 0u) | (v != 0.0f ? 2u : 0u)) << words[i * stride];
        }
        for (SimdPath p : supportedPaths())
        {
          setSimdPath(p);
          EXPECT_EQ(weighingPlaneBits(words.data(), t, stride, n), want)
            << simdPathName(p) << " stride " << stride << " n " << n << " trial " << trial;
        }
      }
}

TEST(SimdKernels, BilinearRowAgreesWithADoubleSum)
{
  RestorePath restore;
  for (size_t n = 0; n <= 70; ++n)
  {
    const auto u = randoms(n, 27 + static_cast<unsigned>(n)), v = randoms(n, 270 + static_cast<unsigned>(n));
    const float a0 = 0.3f, da = -0.7f + 0.01f * static_cast<float>(n), db = 0.45f, dd = -0.2f;
    for (SimdPath p : supportedPaths())
    {
      setSimdPath(p);
      std::vector<float> got(n + 1, -7.0f); // one past the end, left alone
      bilinearRow(got.data(), u.data(), v.data(), n, a0, da, db, dd);
      for (size_t i = 0; i < n; ++i)
      {
        const double want = double(a0) + double(u[i]) * da + double(v[i]) * (double(db) + double(u[i]) * dd);
        ASSERT_NEAR(got[i], want, 4e-6 * (1 + std::abs(want))) << simdPathName(p) << " n=" << n << " i=" << i;
      }
      EXPECT_EQ(got[n], -7.0f) << simdPathName(p) << " n=" << n;
    }
  }
}

TEST(SimdKernels, ScaleAddAgreesWithScalar)
{
  RestorePath restore;
  for (size_t n = 0; n <= 70; ++n)
  {
    const auto s = randoms(n, 17 + static_cast<unsigned>(n));
    const auto start = randoms(n, 170 + static_cast<unsigned>(n));
    const float v = 0.37f - 0.01f * static_cast<float>(n);
    std::vector<float> want = start;
    for (size_t i = 0; i < n; ++i)
      want[i] += v * s[i];
    for (SimdPath p : supportedPaths())
    {
      setSimdPath(p);
      std::vector<float> got = start;
      scaleAdd(got.data(), v, s.data(), n);
      for (size_t i = 0; i < n; ++i)
        ASSERT_NEAR(got[i], want[i], 4e-6f * (1 + std::abs(want[i]))) << simdPathName(p) << " n=" << n;
    }
  }
}

// The spatial correlation against a double-precision sum written out here,
// on every path: output runs that end in each remainder loop (64/16 and the
// masked tail for AVX-512, 32/8 and the masked tail for AVX2), kernels from
// one tap to 35 x 33 (more taps than the pointer table on the stack), and source rows each held in a vector of exactly the
// n + kw - 1 values the kernel may read (AddressSanitizer sees a read beyond).
TEST(SimdKernels, WeightedCorrelateAddAgreesWithADoubleSum)
{
  RestorePath restore;
  const std::vector<std::pair<int, int>> shapes = { { 1, 1 }, { 3, 5 }, { 9, 11 }, { 4, 2 }, { 35, 33 } };
  for (const auto& [kw, kh] : shapes)
    for (size_t n : { 0, 1, 7, 8, 9, 15, 16, 17, 31, 32, 33, 47, 63, 64, 65, 79, 95, 96, 100, 129, 140 })
    {
      const unsigned seed = static_cast<unsigned>(n * 31 + kw * 7 + kh);
      const auto k = randoms(static_cast<size_t>(kw) * kh, seed);
      const auto w = randoms(n, seed + 1);
      const auto start = randoms(n, seed + 2);
      std::vector<std::vector<float>> rows;
      std::vector<const float*> ptrs;
      for (int i = 0; i < kh; ++i)
        rows.push_back(randoms(n + kw - 1, seed + 3 + static_cast<unsigned>(i)));
      for (const auto& r : rows)
        ptrs.push_back(r.data());
      std::vector<double> want(n), scale(n);
      for (size_t x = 0; x < n; ++x)
      {
        double sum = 0, mag = 0;
        for (int i = 0; i < kh; ++i)
          for (int j = 0; j < kw; ++j)
          {
            sum += static_cast<double>(k[static_cast<size_t>(i) * kw + j]) * rows[i][x + j];
            mag += std::abs(static_cast<double>(k[static_cast<size_t>(i) * kw + j]) * rows[i][x + j]);
          }
        want[x] = start[x] + static_cast<double>(w[x]) * sum;
        scale[x] = std::abs(start[x]) + std::abs(w[x]) * mag;
      }
      for (SimdPath p : supportedPaths())
      {
        setSimdPath(p);
        std::vector<float> got = start;
        weightedCorrelateAdd(got.data(), w.data(), k.data(), kw, kh, ptrs.data(), n);
        for (size_t x = 0; x < n; ++x)
          ASSERT_NEAR(got[x], want[x], 1e-6 * (1 + scale[x]) * kw * kh)
            << simdPathName(p) << " n=" << n << " kernel " << kw << " x " << kh << " x=" << x;
      }
    }
}

// Lengths through each remainder loop of the colour turns (16 and 8 lanes),
// and three random colour planes of n samples.
namespace
{
constexpr size_t kTurnLengths[] = { 0, 1, 7, 8, 9, 15, 16, 17, 31, 33, 64, 79, 100 };
std::vector<std::vector<float>> threePlanes(size_t n, unsigned seed)
{
  seed += static_cast<unsigned>(n);
  return { randoms(n, seed), randoms(n, seed + 1), randoms(n, seed + 2) };
}
} // namespace

// Colours turned by a matrix, against a double-precision product written out
// here, on every path, with lengths through each remainder loop (16 and 8
// lanes); the ranges must be those of the values the path itself wrote, and
// must extend the ranges passed in, not replace them.
TEST(SimdKernels, TurnColorsAgreesWithADoubleProductAndKeepsItsRanges)
{
  RestorePath restore;
  const auto m = randoms(9, 5);
  for (size_t n : kTurnLengths)
  {
    std::vector<std::vector<float>> planes = threePlanes(n, 900);
    const float* src[3] = { planes[0].data(), planes[1].data(), planes[2].data() };
    for (SimdPath p : supportedPaths())
    {
      setSimdPath(p);
      std::vector<std::vector<float>> out(3, std::vector<float>(n, NAN));
      float* dst[3] = { out[0].data(), out[1].data(), out[2].data() };
      // Ranges passed in: one that the values will pass, one they cannot.
      float lo[3] = { 0.0f, -100.0f, 0.5f }, hi[3] = { 0.0f, 100.0f, 0.5f };
      turnColors3(src, m.data(), dst, n, lo, hi);
      for (int j = 0; j < 3; ++j)
      {
        float wantLo = j == 1 ? -100.0f : j == 0 ? 0.0f : 0.5f, wantHi = j == 1 ? 100.0f : j == 0 ? 0.0f : 0.5f;
        for (size_t i = 0; i < n; ++i)
        {
          const double want =
            double(m[3 * j]) * planes[0][i] + double(m[3 * j + 1]) * planes[1][i] + double(m[3 * j + 2]) * planes[2][i];
          ASSERT_NEAR(out[j][i], want, 1e-5) << simdPathName(p) << " n=" << n << " axis " << j << " i=" << i;
          wantLo = std::min(wantLo, out[j][i]);
          wantHi = std::max(wantHi, out[j][i]);
        }
        EXPECT_EQ(lo[j], wantLo) << simdPathName(p) << " n=" << n << " axis " << j;
        EXPECT_EQ(hi[j], wantHi) << simdPathName(p) << " n=" << n << " axis " << j;
      }
    }
  }
}

// The way back from the axes: on every path, bit for bit what turnColors3
// writes on the same path, then clamped at 0 (negatives, -0, NaN and +-inf
// among the inputs; every remainder loop).
TEST(SimdKernels, TurnColorsClampedIsTurnColorsThenClamped)
{
  RestorePath restore;
  const auto m = randoms(9, 7);
  for (size_t n : kTurnLengths)
  {
    std::vector<std::vector<float>> planes = threePlanes(n, 950);
    for (size_t i = 0; i < n; ++i)
    {
      if (i % 11 == 3)
        planes[i % 3][i] = NAN;
      if (i % 13 == 5)
        planes[1][i] = i % 2 ? INFINITY : -INFINITY;
      if (i % 7 == 2)
        planes[0][i] = planes[1][i] = planes[2][i] = -0.0f;
    }
    const float* src[3] = { planes[0].data(), planes[1].data(), planes[2].data() };
    for (SimdPath p : supportedPaths())
    {
      setSimdPath(p);
      std::vector<std::vector<float>> want(3, std::vector<float>(n)), got(3, std::vector<float>(n, 7.0f));
      float* w[3] = { want[0].data(), want[1].data(), want[2].data() };
      float* g[3] = { got[0].data(), got[1].data(), got[2].data() };
      float lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
      turnColors3(src, m.data(), w, n, lo, hi);
      turnColors3Clamped(src, m.data(), g, n);
      size_t negatives = 0;
      for (int j = 0; j < 3; ++j)
        for (size_t i = 0; i < n; ++i)
        {
          negatives += !(want[j][i] > 0.0f);
          const float clamped = want[j][i] > 0.0f ? want[j][i] : 0.0f;
          ASSERT_EQ(std::memcmp(&got[j][i], &clamped, sizeof(float)), 0)
            << simdPathName(p) << " n=" << n << " axis " << j << " i=" << i << ": " << got[j][i] << " vs " << clamped;
        }
      if (n >= 16)
        EXPECT_GT(negatives, 0u) << "n=" << n; // the clamp is exercised
    }
  }
}

TEST(SimdKernels, TheScalarPathIsPlainArithmetic)
{
  RestorePath restore;
  setSimdPath(SimdPath::Scalar);
  const float a[2] = { 1.5f, -2.0f }, b[2] = { 0.5f, 3.0f };
  float d[2] = { 0, 0 };
  complexMultiply(a, b, d, 1, false);
  EXPECT_EQ(d[0], 1.5f * 0.5f - (-2.0f) * 3.0f);
  EXPECT_EQ(d[1], 1.5f * 3.0f + (-2.0f) * 0.5f);
}

TEST(SimdKernels, ThePathNamesAndTheEnvironment)
{
  EXPECT_STREQ(simdPathName(SimdPath::AVX2), "avx2");
  EXPECT_TRUE(simdPathSupported(SimdPath::Scalar));
  // CTest runs this test once per LENSSIM_SIMD value the processor has
  // (Testing/Filters/CMakeLists.txt); the engine must then be on it.
  if (const char* e = std::getenv("LENSSIM_SIMD"))
    EXPECT_STREQ(simdPathName(simdPath()), e);
}
