// Every vector path of the engine's inner loops against the scalar path, to
// float rounding, on lengths that exercise every remainder loop; and the
// path forced by LENSSIM_SIMD as the engine sees it.
#include "SimdKernels.h"

#include "LensError.h"

#include <gtest/gtest.h>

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
