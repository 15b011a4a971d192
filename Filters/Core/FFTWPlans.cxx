#include "FFTWPlans.h"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <mutex>
#include <tuple>

namespace lenssim
{
namespace
{
struct PlanRegistry
{
  std::mutex mutex;
  std::map<std::tuple<int, int, int, bool>, fftwf_plan> plans;
  std::string wisdomPath;
  bool wisdomRead = false;
  size_t wisdomWrites = 0;
  ~PlanRegistry()
  {
    for (auto& p : plans)
      fftwf_destroy_plan(p.second);
    fftwf_cleanup();
  }
};

PlanRegistry& registry()
{
  static PlanRegistry r;
  return r;
}

// Under the registry's lock.
void writeWisdom(const std::string& path)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path target(path);
  if (target.has_parent_path())
    fs::create_directories(target.parent_path(), ec);
  const std::string staged = path + ".tmp-" + std::to_string(getpid());
  if (fftwf_export_wisdom_to_filename(staged.c_str()))
    fs::rename(staged, target, ec);
  if (ec || fs::exists(staged))
    fs::remove(staged, ec);
}
// The plan of that kind and size under FFTW's planner flags (nullptr where
// FFTW_WISDOM_ONLY finds no wisdom for it).
fftwf_plan makePlan(FFTKind kind, int rows, int cols, unsigned flags)
{
  fftwf_plan p = nullptr;
  const size_t nn = static_cast<size_t>(rows) * cols, nc = static_cast<size_t>(rows) * (cols / 2 + 1);
  if (kind == FFTKind::Complex2DForward)
  {
    fftwf_complex* c = fftwf_alloc_complex(nn);
    p = fftwf_plan_dft_2d(rows, cols, c, c, FFTW_FORWARD, flags);
    fftwf_free(c);
  }
  else if (kind == FFTKind::ComplexColumnsBackward || kind == FFTKind::ComplexColumnsForward)
  {
    fftwf_complex* c = fftwf_alloc_complex(nn);
    const int n[1] = { rows };
    p = fftwf_plan_many_dft(1, n, cols, c, nullptr, cols, 1, c, nullptr, cols, 1,
      kind == FFTKind::ComplexColumnsForward ? FFTW_FORWARD : FFTW_BACKWARD, flags);
    fftwf_free(c);
  }
  else if (kind == FFTKind::ComplexColumnsBackwardPadded)
  {
    const int S = paddedColumns(cols);
    fftwf_complex* in = fftwf_alloc_complex(nn);
    fftwf_complex* out = fftwf_alloc_complex(static_cast<size_t>(rows) * S);
    const int n[1] = { rows };
    p = fftwf_plan_many_dft(1, n, cols, in, nullptr, cols, 1, out, nullptr, S, 1, FFTW_BACKWARD, flags);
    fftwf_free(in);
    fftwf_free(out);
  }
  else if (kind == FFTKind::ComplexToRealRow || kind == FFTKind::RealToComplexRow)
  {
    float* re = fftwf_alloc_real(cols);
    fftwf_complex* c = fftwf_alloc_complex(cols / 2 + 1);
    p = kind == FFTKind::ComplexToRealRow ? fftwf_plan_dft_c2r_1d(cols, c, re, flags)
                                          : fftwf_plan_dft_r2c_1d(cols, re, c, flags);
    fftwf_free(re);
    fftwf_free(c);
  }
  else
  {
    float* re = fftwf_alloc_real(nn);
    fftwf_complex* c = fftwf_alloc_complex(nc);
    p = kind == FFTKind::RealToComplex2D ? fftwf_plan_dft_r2c_2d(rows, cols, re, c, flags)
                                         : fftwf_plan_dft_c2r_2d(rows, cols, c, re, flags);
    fftwf_free(re);
    fftwf_free(c);
  }
  return p;
}
} // namespace

void useFFTWWisdomFile(const std::string& path)
{
  PlanRegistry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.wisdomPath = path;
  r.wisdomRead = false;
}

size_t fftwWisdomWrites()
{
  PlanRegistry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.wisdomWrites;
}

fftwf_plan fftwPlan(FFTKind kind, int n, bool measure)
{
  return fftwPlan(kind, n, n, measure);
}

fftwf_plan fftwPlan(FFTKind kind, int rows, int cols, bool measure)
{
  PlanRegistry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const auto key = std::make_tuple(static_cast<int>(kind), rows, cols, measure);
  auto it = r.plans.find(key);
  if (it != r.plans.end())
    return it->second;
  if (!r.wisdomRead && !r.wisdomPath.empty())
  {
    r.wisdomRead = true;
    if (std::filesystem::exists(r.wisdomPath))
      fftwf_import_wisdom_from_filename(r.wisdomPath.c_str()); // a bad file is simply not used
  }
  // A measured plan that FFTW's wisdom (the file's, or this run's) already
  // holds comes from it without a measurement, and then there is nothing
  // new to write: rewriting the whole file for each such plan (and
  // checksumming it) under this lock had been a tenth of the first frame's
  // convolution at 1024 x 1024.
  fftwf_plan p = measure ? makePlan(kind, rows, cols, FFTW_MEASURE | FFTW_WISDOM_ONLY) : nullptr;
  const bool learned = measure && !p;
  if (!p)
    p = makePlan(kind, rows, cols, measure ? FFTW_MEASURE : FFTW_ESTIMATE);
  r.plans[key] = p;
  if (learned && !r.wisdomPath.empty())
  {
    writeWisdom(r.wisdomPath);
    ++r.wisdomWrites;
  }
  return p;
}

int fftFriendlySize(int n)
{
  for (int m = std::max(n, 8);; ++m)
  {
    if (m % 2)
      continue;
    int rest = m;
    for (int f : { 2, 3, 5, 7 })
      while (rest % f == 0)
        rest /= f;
    if (rest == 1)
      return m;
  }
}
} // namespace lenssim
