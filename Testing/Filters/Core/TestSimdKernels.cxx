// Every vector path of the engine's inner loops against the scalar path, to
// float rounding, on lengths that exercise every remainder loop; and the
// path forced by LENSSIM_SIMD as the engine sees it.
#include "SimdKernels.h"

#include "LensError.h"
#include "TestSimdPaths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <random>
#include <vector>

using namespace lenssim;
using test::RestorePath;
using test::supportedPaths;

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

// A depth weight's pair as the frame's weights hold it (i0, then t).
struct AxisPair
{
  int32_t i0;
  float t;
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

// Depth weights as the tile loop stores them: (i0, t) pairs `stride` words
// apart (stride 2: t right after i0, the pairs' path; 3 and 1 the general
// one), i0 among a few nodes around `around` (all `around` with `same`), t
// 0, 1 or between; NaN t with `nan`.
namespace
{
struct WeightRow
{
  std::vector<int32_t> words;
  std::vector<float> ts; // stride 1: the t in an array of their own
  const int32_t* i0() const { return words.data(); }
  const float* t(size_t stride) const
  {
    return stride > 1 ? reinterpret_cast<const float*>(words.data() + 1) : ts.data();
  }
};
WeightRow weightRow(std::mt19937& rng, size_t stride, size_t n, int around, bool same, bool nan)
{
  std::uniform_int_distribution<int> node(around - 2, around + 2), kind(0, nan ? 4 : 3);
  std::uniform_real_distribution<float> u(0, 1);
  WeightRow w;
  w.words.assign(stride * n + 1, 0);
  w.ts.assign(n, 0.0f);
  for (size_t i = 0; i < n; ++i)
  {
    const int k = kind(rng);
    const float t = k == 0 ? 0.0f : k == 1 ? 1.0f : k == 4 ? NAN : u(rng);
    w.words[i * stride] = same ? around : node(rng);
    if (stride > 1)
      std::memcpy(&w.words[i * stride + 1], &t, sizeof(float));
    w.ts[i] = t;
  }
  return w;
}
} // namespace

// A row's factors of one node (the exact tiles' group weights), on every
// path, bit for bit against nodeFactor's formula one pixel at a time, with
// whether any is not 0: every remainder, NaN t, and rows where the node
// weighs nowhere.
TEST(SimdKernels, FactorRowIsNodeFactorOneAtATime)
{
  RestorePath restore;
  std::mt19937 rng(11);
  for (size_t stride : { 3, 2, 1 })
    for (size_t n = 0; n <= 40; ++n)
      for (int trial = 0; trial < 6; ++trial)
      {
        const int idx = 10;
        // Trials 4 and 5: the nodes 20 and more away, so idx weighs nowhere.
        const WeightRow w = weightRow(rng, stride, n, trial >= 4 ? 30 : idx, false, trial % 2 == 1);
        const std::vector<float> f = randoms(n, 40 + static_cast<unsigned>(n));
        std::vector<float> want(n);
        bool wantAny = false;
        for (size_t i = 0; i < n; ++i)
        {
          const int32_t k = w.i0()[i * stride];
          const float t = w.t(stride)[i * stride];
          want[i] = f[i] * ((k == idx ? 1.0f - t : 0.0f) + (k + 1 == idx ? t : 0.0f));
          wantAny |= want[i] != 0.0f;
        }
        if (trial >= 4)
          ASSERT_FALSE(wantAny);
        for (SimdPath p : supportedPaths())
        {
          setSimdPath(p);
          std::vector<float> got(n + 1, 7.0f);
          const bool any = factorRow(got.data(), f.data(), w.i0(), w.t(stride), stride, n, idx);
          EXPECT_EQ(any, wantAny) << simdPathName(p) << " stride " << stride << " n " << n << " trial " << trial;
          EXPECT_EQ(got[n], 7.0f) << "wrote past the row";
          for (size_t i = 0; i < n; ++i)
            ASSERT_EQ(std::memcmp(&got[i], &want[i], sizeof(float)), 0)
              << simdPathName(p) << " stride " << stride << " n " << n << " trial " << trial << " i " << i << ": "
              << got[i] << " vs " << want[i];
        }
      }
}

// A row's weights split into arrays of their own, on every path: the same
// i0 and t, the t's range extending the one passed in, and whether the row
// lies in one depth cell (rows all in one cell, and rows with one pixel in
// another, at every place: in a vector or in the remainder).
TEST(SimdKernels, SplitWeightsKeepEveryPairAndFindOneCell)
{
  RestorePath restore;
  std::mt19937 rng(13);
  for (size_t stride : { 3, 2, 1 })
    for (size_t n = 1; n <= 40; ++n)
      for (size_t odd = 0; odd <= n; ++odd) // odd == n: every pixel in one cell
      {
        WeightRow w = weightRow(rng, stride, n, 5, true, false);
        if (odd < n)
          w.words[odd * stride] = odd % 2 ? 6 : 4;
        float wantLo = 0.25f, wantHi = 0.75f; // passed in
        for (size_t i = 0; i < n; ++i)
        {
          wantLo = std::min(wantLo, w.t(stride)[i * stride]);
          wantHi = std::max(wantHi, w.t(stride)[i * stride]);
        }
        for (SimdPath p : supportedPaths())
        {
          setSimdPath(p);
          std::vector<int32_t> cells(n + 1, -7);
          std::vector<float> ts(n + 1, -7.0f);
          float lo = 0.25f, hi = 0.75f;
          const bool same = splitWeights(w.i0(), w.t(stride), stride, n, cells.data(), ts.data(), &lo, &hi);
          const std::string where =
            std::string(simdPathName(p)) + " stride " + std::to_string(stride) + " n " + std::to_string(n) + " odd " + std::to_string(odd);
          EXPECT_EQ(same, odd == n || n == 1) << where; // one pixel is always one cell
          EXPECT_EQ(lo, wantLo) << where;
          EXPECT_EQ(hi, wantHi) << where;
          EXPECT_EQ(cells[n], -7) << where << ": wrote past the row";
          EXPECT_EQ(ts[n], -7.0f) << where << ": wrote past the row";
          for (size_t i = 0; i < n; ++i)
          {
            ASSERT_EQ(cells[i], w.i0()[i * stride]) << where << " i " << i;
            ASSERT_EQ(ts[i], w.t(stride)[i * stride]) << where << " i " << i;
          }
          // Without a range (lo and hi null): the same split and cell.
          std::vector<int32_t> cells2(n + 1, -7);
          std::vector<float> ts2(n + 1, -7.0f);
          EXPECT_EQ(splitWeights(w.i0(), w.t(stride), stride, n, cells2.data(), ts2.data(), nullptr, nullptr), same)
            << where << ", no range";
          EXPECT_EQ(cells2, cells) << where << ", no range";
          EXPECT_EQ(ts2, ts) << where << ", no range";
        }
      }
}

// A block's one depth cell and range (tileRanges): every path finds the
// cell the same and the same least and greatest t, over rows below, at and
// past the vector width (the last pixels of each row one at a time), with
// a pixel of another cell anywhere (the first and last rows, a vector's
// lanes, the tail), which leaves lo and hi as they were; rows apart by more
// than a row (a tile in a frame), and pixels three words apart.
TEST(SimdKernels, BlockDepthRangeFindsOneCellAndItsRange)
{
  RestorePath restore;
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0, 1);
  for (size_t stride : { 2, 3 })
    for (size_t rows : { 1, 2, 5 })
      for (size_t n = 1; n <= 27; ++n)
      {
        const size_t rowStride = stride * (n + 3);
        std::vector<int32_t> words(rows * rowStride, 9);
        for (size_t r = 0; r < rows; ++r)
          for (size_t i = 0; i < n; ++i)
          {
            const float t = i % 5 == 0 ? 0.0f : i % 7 == 0 ? 1.0f : u(rng);
            std::memcpy(&words[r * rowStride + i * stride + 1], &t, sizeof t);
          }
        // Past each row's pixels: t's the block must not read (-1, 2).
        for (size_t r = 0; r < rows; ++r)
          for (size_t i = n; i < n + 3; ++i)
          {
            const float t = i % 2 ? -1.0f : 2.0f;
            std::memcpy(&words[r * rowStride + i * stride + 1], &t, sizeof t);
            words[r * rowStride + i * stride] = 4;
          }
        const float* t = reinterpret_cast<const float*>(words.data() + 1);
        float wantLo = 0.5f, wantHi = 0.5f; // passed in
        for (size_t r = 0; r < rows; ++r)
          for (size_t i = 0; i < n; ++i)
          {
            wantLo = std::min(wantLo, t[r * rowStride + i * stride]);
            wantHi = std::max(wantHi, t[r * rowStride + i * stride]);
          }
        // odd == rows * n: every pixel in the first's cell.
        for (size_t odd = 0; odd <= rows * n; ++odd)
        {
          std::vector<int32_t> block = words;
          const bool one = odd == rows * n || (odd == 0 && rows * n == 1);
          if (odd < rows * n)
            block[(odd / n) * rowStride + (odd % n) * stride] = odd % 2 ? 10 : 8;
          if (odd == 0 && rows * n > 1)
            block[0] = 10, block[rowStride * (rows - 1) + (n - 1) * stride] = 9; // the first pixel differs from the rest
          for (SimdPath p : supportedPaths())
          {
            setSimdPath(p);
            float lo = 0.5f, hi = 0.5f;
            const bool same = blockDepthRange(block.data(), reinterpret_cast<const float*>(block.data() + 1), stride,
              rowStride, rows, n, &lo, &hi);
            const std::string where = std::string(simdPathName(p)) + " stride " + std::to_string(stride) + " rows " +
              std::to_string(rows) + " n " + std::to_string(n) + " odd " + std::to_string(odd);
            ASSERT_EQ(same, one) << where;
            EXPECT_EQ(lo, one ? wantLo : 0.5f) << where;
            EXPECT_EQ(hi, one ? wantHi : 0.5f) << where;
          }
        }
      }
}

TEST(SimdKernels, BilinearRowsAgreeWithADoubleSumMapByMap)
{
  RestorePath restore;
  // Stretches below, at and past both vector widths (8, 16) and their
  // masked remainders; 0 to 5 maps, each with its own coefficients and row.
  for (size_t maps = 0; maps <= 5; ++maps)
    for (size_t n = 0; n <= 40; ++n)
    {
      const auto u = randoms(n, 31 + static_cast<unsigned>(n)), v = randoms(n, 310 + static_cast<unsigned>(n));
      const auto a0 = randoms(maps, 5), da = randoms(maps, 6), db = randoms(maps, 7), dd = randoms(maps, 8);
      for (SimdPath p : supportedPaths())
      {
        setSimdPath(p);
        std::vector<std::vector<float>> rows(maps, std::vector<float>(n + 1, -7.0f)); // one past the end, left alone
        std::vector<float*> d(maps);
        for (size_t i = 0; i < maps; ++i)
          d[i] = rows[i].data();
        bilinearRows(d.data(), maps, u.data(), v.data(), n, a0.data(), da.data(), db.data(), dd.data());
        for (size_t i = 0; i < maps; ++i)
        {
          for (size_t x = 0; x < n; ++x)
          {
            const double want =
              double(a0[i]) + double(u[x]) * da[i] + double(v[x]) * (double(db[i]) + double(u[x]) * dd[i]);
            ASSERT_NEAR(rows[i][x], want, 4e-6 * (1 + std::abs(want)))
              << simdPathName(p) << " maps " << maps << " n " << n << " map " << i << " x " << x;
          }
          EXPECT_EQ(rows[i][n], -7.0f) << simdPathName(p) << " n " << n << " map " << i << ": wrote past the stretch";
        }
        // Each map is what a call for it alone makes, bit for bit: the maps
        // do not reach into one another.
        for (size_t i = 0; i < maps; ++i)
        {
          std::vector<float> one(n + 1, -7.0f);
          float* alone = one.data();
          bilinearRows(&alone, 1, u.data(), v.data(), n, &a0[i], &da[i], &db[i], &dd[i]);
          for (size_t x = 0; x <= n; ++x)
            ASSERT_EQ(std::memcmp(&rows[i][x], &one[x], sizeof(float)), 0)
              << simdPathName(p) << " n " << n << " map " << i << " x " << x;
        }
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
// and three random colour planes of `rows` rows of n samples, stored with a
// row stride of n + 3 (so a row's end is not the next row's start).
namespace
{
constexpr size_t kTurnLengths[] = { 0, 1, 7, 8, 9, 15, 16, 17, 31, 33, 64, 79, 100 };
constexpr size_t kTurnRows = 3;
std::vector<std::vector<float>> threePlanes(size_t n, unsigned seed)
{
  seed += static_cast<unsigned>(n);
  const size_t size = kTurnRows * (n + 3);
  return { randoms(size, seed), randoms(size, seed + 1), randoms(size, seed + 2) };
}
// The turns' source rows: src[3 r + c] is row r of plane c.
std::vector<const float*> turnRows(const std::vector<std::vector<float>>& planes, size_t n)
{
  std::vector<const float*> src;
  for (size_t r = 0; r < kTurnRows; ++r)
    for (int c = 0; c < 3; ++c)
      src.push_back(planes[c].data() + r * (n + 3));
  return src;
}
} // namespace

// Colours turned by a matrix, a block of rows at a time, against a
// double-precision product written out here, on every path, with lengths
// through each remainder loop (16 and 8 lanes) and padding of every length
// up to 21 past them (+0, and nothing written past it: the destination's
// stride leaves a sentinel there). The ranges must be those of the values the
// path itself wrote, over every row, and must extend the ranges passed in,
// not replace them. With positive colours and matrix every value is above
// 2.4, so a lane past a row's end (its colours loaded as 0) that reached the
// ranges would show.
TEST(SimdKernels, TurnColorsAgreesWithADoubleProductAndKeepsItsRanges)
{
  RestorePath restore;
  for (bool positive : { false, true })
  for (size_t n : kTurnLengths)
    for (size_t pad : { size_t(0), size_t(1), size_t(5), size_t(8), size_t(17), size_t(21) })
    {
      std::vector<float> m = randoms(9, 5);
      const size_t padTo = n + pad, stride = padTo + 2;
      std::vector<std::vector<float>> planes = threePlanes(n, 900);
      if (positive)
      {
        for (float& v : m)
          v = std::abs(v) + 0.2f;
        for (auto& plane : planes)
          for (float& v : plane)
            v = std::abs(v) + 4.0f;
      }
      const std::vector<const float*> src = turnRows(planes, n);
      for (SimdPath p : supportedPaths())
      {
        setSimdPath(p);
        std::vector<std::vector<float>> out(3, std::vector<float>(kTurnRows * stride, NAN));
        float* dst[3] = { out[0].data(), out[1].data(), out[2].data() };
        // Ranges passed in: one that the values will pass, one they cannot.
        float lo[3] = { 0.0f, -100.0f, 0.5f }, hi[3] = { 0.0f, 100.0f, 0.5f };
        turnColors3(src.data(), kTurnRows, m.data(), dst, stride, n, padTo, lo, hi);
        const std::string where = std::string(simdPathName(p)) + " n=" + std::to_string(n) +
          " pad=" + std::to_string(pad) + (positive ? " positive" : "");
        for (int j = 0; j < 3; ++j)
        {
          float wantLo = j == 1 ? -100.0f : j == 0 ? 0.0f : 0.5f, wantHi = j == 1 ? 100.0f : j == 0 ? 0.0f : 0.5f;
          for (size_t r = 0; r < kTurnRows; ++r)
          {
            const float* row = out[j].data() + r * stride;
            for (size_t i = 0; i < n; ++i)
            {
              const double want = double(m[3 * j]) * src[3 * r][i] + double(m[3 * j + 1]) * src[3 * r + 1][i] +
                double(m[3 * j + 2]) * src[3 * r + 2][i];
              ASSERT_NEAR(row[i], want, 1e-5) << where << " axis " << j << " row " << r << " i=" << i;
              wantLo = std::min(wantLo, row[i]);
              wantHi = std::max(wantHi, row[i]);
            }
            for (size_t i = n; i < padTo; ++i)
              ASSERT_TRUE(row[i] == 0.0f && !std::signbit(row[i])) << where << " axis " << j << " padding " << i;
            for (size_t i = padTo; i < stride; ++i)
              ASSERT_TRUE(std::isnan(row[i])) << where << " axis " << j << ": wrote past the padding at " << i;
          }
          EXPECT_EQ(lo[j], wantLo) << where << " axis " << j;
          EXPECT_EQ(hi[j], wantHi) << where << " axis " << j;
        }
      }
    }
}

// The way back from the axes: on every path, bit for bit what turnColors3
// writes on the same path, then clamped at 0 (negatives, -0, NaN and +-inf
// among the inputs; every remainder loop; nothing written between a row's
// end and the next row).
TEST(SimdKernels, TurnColorsClampedIsTurnColorsThenClamped)
{
  RestorePath restore;
  const auto m = randoms(9, 7);
  for (size_t n : kTurnLengths)
  {
    std::vector<std::vector<float>> planes = threePlanes(n, 950);
    for (size_t i = 0; i < planes[0].size(); ++i)
    {
      if (i % 11 == 3)
        planes[i % 3][i] = NAN;
      if (i % 13 == 5)
        planes[1][i] = i % 2 ? INFINITY : -INFINITY;
      if (i % 7 == 2)
        planes[0][i] = planes[1][i] = planes[2][i] = -0.0f;
    }
    const std::vector<const float*> src = turnRows(planes, n);
    const size_t stride = n + 5;
    for (SimdPath p : supportedPaths())
    {
      setSimdPath(p);
      std::vector<std::vector<float>> want(3, std::vector<float>(kTurnRows * n)),
        got(3, std::vector<float>(kTurnRows * stride, 7.0f));
      float* w[3] = { want[0].data(), want[1].data(), want[2].data() };
      float* g[3] = { got[0].data(), got[1].data(), got[2].data() };
      float lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
      turnColors3(src.data(), kTurnRows, m.data(), w, n, n, n, lo, hi);
      turnColors3Clamped(src.data(), kTurnRows, m.data(), g, stride, n);
      size_t negatives = 0;
      for (int j = 0; j < 3; ++j)
        for (size_t r = 0; r < kTurnRows; ++r)
        {
          for (size_t i = 0; i < n; ++i)
          {
            const float v = want[j][r * n + i];
            negatives += !(v > 0.0f);
            const float clamped = v > 0.0f ? v : 0.0f;
            ASSERT_EQ(std::memcmp(&got[j][r * stride + i], &clamped, sizeof(float)), 0)
              << simdPathName(p) << " n=" << n << " axis " << j << " row " << r << " i=" << i << ": "
              << got[j][r * stride + i] << " vs " << clamped;
          }
          for (size_t i = n; i < stride; ++i)
            ASSERT_EQ(got[j][r * stride + i], 7.0f) << simdPathName(p) << " n=" << n << ": wrote past the row at " << i;
        }
      if (n >= 16)
        EXPECT_GT(negatives, 0u) << "n=" << n; // the clamp is exercised
    }
  }
}

// A block's colour moments (the principal axes' sums), on every path,
// against double sums written out here: every remainder loop, several rows,
// and added to what m held (not replacing it). Each row is summed in float:
// within 1e-5 of the sums' scale.
TEST(SimdKernels, ColorMomentsAgreeWithADoubleSum)
{
  RestorePath restore;
  for (size_t n : kTurnLengths)
  {
    const std::vector<std::vector<float>> planes = threePlanes(n, 970);
    const std::vector<const float*> rows = turnRows(planes, n);
    double want[9] = { 1, 2, 3, 4, 5, 6, 7, 8, 9 };
    for (size_t r = 0; r < kTurnRows; ++r)
      for (size_t i = 0; i < n; ++i)
      {
        const double a = rows[3 * r][i], b = rows[3 * r + 1][i], c = rows[3 * r + 2][i];
        const double v[9] = { a, b, c, a * a, a * b, a * c, b * b, b * c, c * c };
        for (int k = 0; k < 9; ++k)
          want[k] += v[k];
      }
    for (SimdPath p : supportedPaths())
    {
      setSimdPath(p);
      double m[9] = { 1, 2, 3, 4, 5, 6, 7, 8, 9 };
      colorMoments3(rows.data(), kTurnRows, n, m);
      for (int k = 0; k < 9; ++k)
        EXPECT_NEAR(m[k], want[k], 1e-5 * (4.0 * kTurnRows * n + 9)) << simdPathName(p) << " n=" << n << " sum " << k;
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

TEST(SimdKernels, CellRangesAreEachCellsLeastAndGreatest)
{
  RestorePath restore;
  std::mt19937 rng(41);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  // Widths below, at and past the vector (8) and the 8-row blocks, cells a
  // whole number of vectors wide (16, 8) and not (5, 12: the scalar loop
  // on every path); rows with a stride past the width; NaN samples.
  for (size_t cell : { 16, 8, 5, 12 })
    for (size_t n : { 1, 7, 8, 9, 15, 16, 17, 31, 33, 64, 100, 263 })
      for (size_t nrows : { 1, 3, 8, 9, 16, 17 })
      {
        const size_t stride = n + 3, cells = (n + cell - 1) / cell;
        std::vector<float> rows(stride * nrows);
        for (float& v : rows)
          v = u(rng);
        // A NaN in some cells, and one cell (the second) all NaN when there is one.
        for (size_t r = 0; r < nrows; ++r)
          rows[r * stride + (r * 7) % n] = NAN;
        if (cells > 1)
          for (size_t r = 0; r < nrows; ++r)
            for (size_t c = cell; c < std::min(n, 2 * cell); ++c)
              rows[r * stride + c] = NAN;
        // Nothing past the last cell is touched; the values passed in count.
        std::vector<float> startLo(cells + 1), startHi(cells + 1);
        for (size_t k = 0; k <= cells; ++k)
        {
          startLo[k] = k % 3 == 0 ? -2.5f : INFINITY;
          startHi[k] = k % 3 == 1 ? 2.5f : -INFINITY;
        }
        std::vector<float> wantLo = startLo, wantHi = startHi;
        for (size_t k = 0; k < cells; ++k)
          for (size_t r = 0; r < nrows; ++r)
            for (size_t c = k * cell; c < std::min(n, (k + 1) * cell); ++c)
            {
              const float v = rows[r * stride + c];
              if (std::isnan(v))
                continue;
              wantLo[k] = std::min(wantLo[k], v);
              wantHi[k] = std::max(wantHi[k], v);
            }
        for (SimdPath p : supportedPaths())
        {
          setSimdPath(p);
          std::vector<float> lo = startLo, hi = startHi;
          cellRanges(rows.data(), stride, nrows, n, cell, lo.data(), hi.data());
          const std::string where = std::string(simdPathName(p)) + " cell " + std::to_string(cell) + " n " +
            std::to_string(n) + " rows " + std::to_string(nrows);
          for (size_t k = 0; k <= cells; ++k)
          {
            ASSERT_EQ(lo[k], wantLo[k]) << where << " cell " << k;
            ASSERT_EQ(hi[k], wantHi[k]) << where << " cell " << k;
          }
        }
      }
}

TEST(SimdKernels, DepthWeightsRowIsTheScalarRowBitForBit)
{
  RestorePath restore;
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0.05f, 12.0f);
  for (const bool vergence : { false, true })
    for (const int count : { 1, 2, 3, 7, 66 })
    {
      std::vector<double> nodes;
      for (int k = 0; k < count; ++k)
        nodes.push_back(vergence ? 0.3 * k : 0.4 + 0.5 * k);
      for (size_t stride : { 2, 3 })
        for (size_t n = 0; n <= 37; ++n)
        {
          // Random depths, and now and then a node's own depth, its float
          // neighbours, 0, infinity and NaN.
          std::vector<float> d(n);
          for (size_t i = 0; i < n; ++i)
          {
            const double z = nodes[i % nodes.size()];
            const float atNode = vergence ? (z == 0 ? INFINITY : static_cast<float>(1.0 / z)) : static_cast<float>(z);
            switch (i % 9)
            {
              case 1: d[i] = atNode; break;
              case 3: d[i] = std::nextafter(atNode, 0.0f); break;
              case 5: d[i] = std::nextafter(atNode, INFINITY); break;
              case 7: d[i] = i % 2 ? NAN : (i % 3 ? INFINITY : 0.0f); break;
              default: d[i] = u(rng);
            }
          }
          std::vector<int32_t> want(stride * n + 1, -7), got(stride * n + 1, -7);
          uint64_t wantBits = 4, gotBits = 4; // bits passed in stay
          size_t wantOut = 3, gotOut = 3;
          setSimdPath(SimdPath::Scalar);
          depthWeightsRow(d.data(), n, nodes.data(), count, vergence, want.data(), reinterpret_cast<float*>(want.data() + 1),
            stride, &wantBits, &wantOut);
          for (SimdPath p : supportedPaths())
          {
            setSimdPath(p);
            std::fill(got.begin(), got.end(), -7);
            gotBits = 4;
            gotOut = 3;
            depthWeightsRow(d.data(), n, nodes.data(), count, vergence, got.data(), reinterpret_cast<float*>(got.data() + 1),
              stride, &gotBits, &gotOut);
            const std::string where = std::string(simdPathName(p)) + (vergence ? " vergence" : " distance") + " nodes " +
              std::to_string(count) + " stride " + std::to_string(stride) + " n " + std::to_string(n);
            ASSERT_EQ(got, want) << where; // i0 and t's bits, nothing written between or past the pairs
            EXPECT_EQ(gotBits, wantBits) << where;
            EXPECT_EQ(gotOut, wantOut) << where;
          }
        }
    }
  // Rows that ramp across the nodes (most vectors in the interval of the
  // one before, some ending on a node exactly, some crossing one), either
  // way, against the scalar row.
  for (const bool vergence : { false, true })
  {
    const std::vector<double> nodes =
      vergence ? std::vector<double>{ 0, 0.5, 1, 2, 3.5 } : std::vector<double>{ 0.3, 0.5, 1, 2, 4, 8 };
    for (const bool up : { true, false })
    {
      const size_t n = 203;
      std::vector<float> d(n);
      for (size_t i = 0; i < n; ++i)
      {
        const double f = static_cast<double>(up ? i : n - 1 - i) / (n - 1); // 0 .. 1
        const double z = nodes.front() - 0.2 + f * (nodes.back() - nodes.front() + 0.4);
        d[i] = vergence ? (z <= 0 ? INFINITY : static_cast<float>(1.0 / z)) : static_cast<float>(z);
        if (i % 41 == 7) // a node's own depth
        {
          const double zn = nodes[i % nodes.size()];
          d[i] = vergence ? (zn == 0 ? INFINITY : static_cast<float>(1.0 / zn)) : static_cast<float>(zn);
        }
      }
      std::vector<AxisPair> want(n), got(n);
      uint64_t wantBits = 0, gotBits = 0;
      size_t wantOut = 0, gotOut = 0;
      setSimdPath(SimdPath::Scalar);
      depthWeightsRow(d.data(), n, nodes.data(), static_cast<int>(nodes.size()), vergence, &want[0].i0, &want[0].t, 2,
        &wantBits, &wantOut);
      for (SimdPath p : supportedPaths())
      {
        setSimdPath(p);
        gotBits = 0;
        gotOut = 0;
        depthWeightsRow(d.data(), n, nodes.data(), static_cast<int>(nodes.size()), vergence, &got[0].i0, &got[0].t, 2,
          &gotBits, &gotOut);
        for (size_t i = 0; i < n; ++i)
        {
          ASSERT_EQ(got[i].i0, want[i].i0) << simdPathName(p) << " pixel " << i << " depth " << d[i];
          ASSERT_EQ(std::memcmp(&got[i].t, &want[i].t, sizeof(float)), 0) << simdPathName(p) << " pixel " << i;
        }
        EXPECT_EQ(gotBits, wantBits) << simdPathName(p);
        EXPECT_EQ(gotOut, wantOut) << simdPathName(p);
      }
    }
  }
  // Every pixel strictly between the first two nodes: planes 0 and 1, the
  // second only through t > 0; none clamped. And every pixel beyond the last
  // node: that node alone, every pixel clamped.
  const std::vector<double> nodes{ 0.5, 1.0, 2.0, 4.0 };
  std::vector<float> between(21, 0.75f), beyond(21, 9.0f);
  for (SimdPath p : supportedPaths())
  {
    setSimdPath(p);
    std::vector<AxisPair> pairs(between.size());
    uint64_t bits = 0;
    size_t out = 0;
    depthWeightsRow(between.data(), between.size(), nodes.data(), 4, false, &pairs[0].i0, &pairs[0].t, 2, &bits, &out);
    EXPECT_EQ(bits, 3u) << simdPathName(p);
    EXPECT_EQ(out, 0u) << simdPathName(p);
    for (const AxisPair& a : pairs)
    {
      EXPECT_EQ(a.i0, 0) << simdPathName(p);
      EXPECT_EQ(a.t, 0.5f) << simdPathName(p);
    }
    bits = 0;
    depthWeightsRow(beyond.data(), beyond.size(), nodes.data(), 4, false, &pairs[0].i0, &pairs[0].t, 2, &bits, &out);
    EXPECT_EQ(bits, uint64_t(1) << 3) << simdPathName(p);
    EXPECT_EQ(out, beyond.size()) << simdPathName(p);
    for (const AxisPair& a : pairs)
    {
      EXPECT_EQ(a.i0, 3) << simdPathName(p);
      EXPECT_EQ(a.t, 0.0f) << simdPathName(p);
    }
  }
}

TEST(SimdKernels, ThePathNamesAndTheEnvironment)
{
  EXPECT_STREQ(simdPathName(SimdPath::AVX2), "avx2");
  EXPECT_TRUE(simdPathSupported(SimdPath::Scalar));
  // CTest runs this test once per LENSSIM_SIMD value the processor has
  // (Testing/Filters/CMakeLists.txt); the engine must then be on it. Set
  // but empty is unset, as the engine reads it.
  const char* e = std::getenv("LENSSIM_SIMD");
  if (e && *e)
    EXPECT_STREQ(simdPathName(simdPath()), e);
}
