// The FFTW plan registry: one plan per size and kind, fast sizes, and the
// wisdom file that keeps measured plans from one run to the next.
#include "FFTWPlans.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

using namespace lenssim;

TEST(FFTWPlans, OnePlanPerSizeAndKind)
{
  const fftwf_plan a = fftwPlan(FFTKind::RealToComplex2D, 24, 40, false);
  EXPECT_NE(a, nullptr);
  EXPECT_EQ(a, fftwPlan(FFTKind::RealToComplex2D, 24, 40, false));
  EXPECT_NE(a, fftwPlan(FFTKind::RealToComplex2D, 40, 24, false)); // rows and columns differ
  EXPECT_NE(a, fftwPlan(FFTKind::ComplexToReal2D, 24, 40, false));
  EXPECT_EQ(fftwPlan(FFTKind::RealToComplex2D, 32, false), fftwPlan(FFTKind::RealToComplex2D, 32, 32, false));
}

TEST(FFTWPlans, FriendlySizesAreEvenAndSevenSmooth)
{
  for (int n = 1; n < 600; ++n)
  {
    const int m = fftFriendlySize(n);
    ASSERT_GE(m, n);
    ASSERT_EQ(m % 2, 0) << n;
    int rest = m;
    for (int f : { 2, 3, 5, 7 })
      while (rest % f == 0)
        rest /= f;
    ASSERT_EQ(rest, 1) << n << " -> " << m;
    for (int k = std::max(n, 8); k < m; ++k) // the smallest such size
    {
      int r = k;
      for (int f : { 2, 3, 5, 7 })
        while (r % f == 0)
          r /= f;
      ASSERT_TRUE(r != 1 || k % 2) << n << ": " << k << " would do";
    }
  }
}

// Measured plans are written to the wisdom file as they are made; a file of
// garbage is ignored and replaced; a path that cannot be written costs
// nothing but the file.
TEST(FFTWPlans, WisdomFileKeepsMeasuredPlans)
{
  test::TempDir dir;
  const std::string path = dir.str("cache/fftw-wisdom.txt");
  useFFTWWisdomFile(path);
  EXPECT_NE(fftwPlan(FFTKind::RealToComplex2D, 18, 22, true), nullptr);
  ASSERT_TRUE(std::filesystem::exists(path));
  std::string text;
  {
    std::ifstream f(path);
    std::getline(f, text);
  }
  EXPECT_NE(text.find("fftw"), std::string::npos) << text;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "cache"))
    EXPECT_EQ(e.path().filename(), "fftw-wisdom.txt") << "a staged file was left behind";

  std::ofstream(path) << "not wisdom at all\n";
  useFFTWWisdomFile(path);
  EXPECT_NE(fftwPlan(FFTKind::ComplexToReal2D, 18, 26, true), nullptr);
  {
    std::ifstream f(path);
    std::getline(f, text);
  }
  EXPECT_NE(text.find("fftw"), std::string::npos) << "the garbage was replaced by wisdom: " << text;

  useFFTWWisdomFile("/proc/lenssim-cannot-write-here/fftw-wisdom.txt");
  EXPECT_NE(fftwPlan(FFTKind::RealToComplex2D, 14, 22, true), nullptr);
  useFFTWWisdomFile("");
}

// The file is written when FFTW measured something new, not for every plan
// the registry makes: a plan FFTW's wisdom already holds (here made by FFTW
// itself, as the file's import would) leaves the file alone.
TEST(FFTWPlans, WisdomFileIsWrittenOnlyForNewMeasurements)
{
  test::TempDir dir;
  const std::string path = dir.str("fftw-wisdom.txt");
  useFFTWWisdomFile(path);
  const size_t before = fftwWisdomWrites();
  EXPECT_NE(fftwPlan(FFTKind::RealToComplex2D, 20, 28, true), nullptr);
  EXPECT_EQ(fftwWisdomWrites(), before + 1) << "a new measurement is written";
  ASSERT_TRUE(std::filesystem::exists(path));
  std::filesystem::remove(path);

  // Wisdom for a 20 x 30 c2r that the registry has not planned.
  fftwf_complex* c = fftwf_alloc_complex(20 * 16);
  float* re = fftwf_alloc_real(20 * 30);
  fftwf_destroy_plan(fftwf_plan_dft_c2r_2d(20, 30, c, re, FFTW_MEASURE));
  fftwf_free(c);
  fftwf_free(re);
  EXPECT_NE(fftwPlan(FFTKind::ComplexToReal2D, 20, 30, true), nullptr);
  EXPECT_EQ(fftwWisdomWrites(), before + 1) << "a plan from wisdom rewrote the file";
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_NE(fftwPlan(FFTKind::RealToComplex2D, 20, 28, false), nullptr); // estimated: nothing to keep
  EXPECT_EQ(fftwWisdomWrites(), before + 1);

  EXPECT_NE(fftwPlan(FFTKind::ComplexToReal2D, 20, 34, true), nullptr);
  EXPECT_EQ(fftwWisdomWrites(), before + 2);
  EXPECT_TRUE(std::filesystem::exists(path)) << "a new measurement writes the file again";
  useFFTWWisdomFile("");
}

// The engine's split inverse (FFTConvolution.cxx): the column pass (in place,
// interleaved columns) then one row's c2r per row gives what FFTW's own 2D
// c2r gives, to float rounding, on even and odd-half widths.
TEST(FFTWPlans, ColumnThenRowPassesEqualTheTwoDimensionalInverse)
{
  for (const auto& [rows, cols] : { std::pair<int, int>{ 12, 20 }, { 40, 24 }, { 30, 18 } })
  {
    const int half = cols / 2 + 1;
    const size_t nc = static_cast<size_t>(rows) * half;
    float* real = fftwf_alloc_real(static_cast<size_t>(rows) * cols);
    float* want = fftwf_alloc_real(static_cast<size_t>(rows) * cols);
    fftwf_complex* spec = fftwf_alloc_complex(nc);
    fftwf_complex* copy = fftwf_alloc_complex(nc);
    // A real signal's spectrum (so the c2r has a real answer to agree on).
    for (int i = 0; i < rows * cols; ++i)
      real[i] = static_cast<float>(std::sin(0.7 * i) + 0.3 * std::cos(1.9 * i * i));
    fftwf_execute_dft_r2c(fftwPlan(FFTKind::RealToComplex2D, rows, cols, false), real, spec);
    std::copy(&spec[0][0], &spec[0][0] + 2 * nc, &copy[0][0]);
    fftwf_execute_dft_c2r(fftwPlan(FFTKind::ComplexToReal2D, rows, cols, false), copy, want);
    fftwf_execute_dft(fftwPlan(FFTKind::ComplexColumnsBackward, rows, half, true), spec, spec);
    float* row = fftwf_alloc_real(cols);
    for (int r = 0; r < rows; ++r)
    {
      fftwf_execute_dft_c2r(fftwPlan(FFTKind::ComplexToRealRow, 1, cols, true), spec + static_cast<size_t>(r) * half, row);
      for (int c = 0; c < cols; ++c)
      {
        const float w = want[static_cast<size_t>(r) * cols + c];
        ASSERT_NEAR(row[c], w, 1e-5f * rows * cols) << rows << " x " << cols << " at " << r << ", " << c;
        // Unnormalised: rows x cols times the original signal.
        ASSERT_NEAR(row[c] / (rows * cols), real[static_cast<size_t>(r) * cols + c], 1e-4f);
      }
    }
    fftwf_free(row);
    fftwf_free(copy);
    fftwf_free(spec);
    fftwf_free(want);
    fftwf_free(real);
  }
}
