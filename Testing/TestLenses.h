#pragma once
// Lenses made in code for tests: Gaussian PSFs on small grids, written to a
// fresh temporary folder when a test needs files.
#include "LensModel.h"

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

namespace lenssim::test
{
// A w x h Gaussian picture of standard deviations (sx, sy) samples centred
// (dx, dy) samples off the geometric centre, not normalised.
inline PSFImage gaussianPSF(int w, int h, double sx, double sy, double dx = 0, double dy = 0, int channels = 1)
{
  PSFImage p(w, h, channels);
  for (int c = 0; c < channels; ++c)
  {
    const double scale = 1.0 + 0.25 * c; // channels differ a little
    for (int r = 0; r < h; ++r)
    {
      for (int col = 0; col < w; ++col)
      {
        const double x = col - (w - 1) / 2.0 - dx, y = r - (h - 1) / 2.0 - dy;
        p.at(c, r, col) = static_cast<float>(
          std::exp(-0.5 * (x * x / (sx * sx * scale * scale) + y * y / (sy * sy * scale * scale))));
      }
    }
  }
  return p;
}

inline LensModel gaussianLens(size_t nh, size_t nv, size_t nd, int size, int channels = 1,
  DepthAxis axis = DepthAxis::DistanceM)
{
  LensModel m;
  m.name = "test-gaussian";
  m.description = "Gaussian PSFs for tests";
  for (size_t i = 0; i < nh; ++i)
    m.hAnglesDeg.push_back(-20.0 + 40.0 * i / std::max<size_t>(1, nh - 1));
  for (size_t i = 0; i < nv; ++i)
    m.vAnglesDeg.push_back(-15.0 + 30.0 * i / std::max<size_t>(1, nv - 1));
  m.depthAxis = axis;
  for (size_t i = 0; i < nd; ++i)
    m.depths.push_back(axis == DepthAxis::DistanceM ? 0.5 + i : 0.5 * i);
  m.psfPitchArcmin = 1.5;
  m.psfs.resize(m.nodeCount());
  m.files.resize(m.nodeCount());
  m.nodeExtentMm.assign(m.nodeCount(), 0.0);
  for (size_t node = 0; node < m.nodeCount(); ++node)
  {
    const double s = 1.5 + 0.3 * static_cast<double>(node % 7);
    m.psfs[node] = gaussianPSF(size, size, s, 0.7 * s + 0.5, 0, 0, channels);
    checkAndNormalisePSF(m.psfs[node], "test");
    m.files[node] = "psf" + std::to_string(node) + ".exr";
  }
  return m;
}

// A fresh empty folder under the system's temporary folder, removed when the
// object goes.
class TempDir
{
public:
  TempDir()
  {
    static std::mt19937_64 rng{ std::random_device{}() };
    path_ = std::filesystem::temp_directory_path() / ("lenssim-test-" + std::to_string(rng()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir()
  {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string str(const std::string& child = "") const { return (path_ / child).string(); }

private:
  std::filesystem::path path_;
};
} // namespace lenssim::test
