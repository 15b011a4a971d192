// Built-in lenses (Application/LensSource.cxx), including the variants a
// spectacle pair asks for: one eye's, with a fixed focus.
#include "LensError.h"
#include "LensSource.h"
#include "PSFMoments.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

namespace
{
// RMS radius (arcmin) of the central direction's PSF at the depth plane of
// vergence `diopters` (the built-in eye's axis is vergence).
double rmsArcminAt(const LensModel& m, double diopters)
{
  size_t at = 0;
  for (size_t d = 1; d < m.nd(); ++d)
    if (std::abs(m.depths[d] - diopters) < std::abs(m.depths[at] - diopters))
      at = d;
  const size_t node = m.nodeIndex(m.nh() / 2, m.nv() / 2, at);
  return psfMoments(m.psfs[node], 0).rmsRadius * m.samplePitchRad(node) * 180 / M_PI * 60;
}
} // namespace

TEST(LensSource, AFixedFocusKeepsTheFixationsAccommodation)
{
  // The 60-year-old eye (0.5 D of accommodation) focused at 2 m (0.5 D)
  // keeps that accommodation: far away it is then out of focus by 0.5 D,
  // where the eye that focuses each object sees it sharp; at 2 m both are sharp.
  std::vector<std::string> w;
  ASSERT_EQ(loadLens("builtin:eye", &w).depthAxis, DepthAxis::VergenceD);
  const LensModel best = loadLens("builtin:eye", &w);
  const LensModel fixed = loadLens("builtin:eye", &w, BuiltinVariant{ true, 2.0 });
  EXPECT_GT(rmsArcminAt(fixed, 0), 1.4 * rmsArcminAt(best, 0));
  EXPECT_NEAR(rmsArcminAt(fixed, 0.5), rmsArcminAt(best, 0.5), 0.05 * rmsArcminAt(best, 0.5));
  EXPECT_NE(fixed.name.find("focused at 2 m"), std::string::npos) << fixed.name;
  // Cached under its own key: loading again gives the same PSFs, and the
  // plain lens is untouched.
  const LensModel again = loadLens("builtin:eye", &w, BuiltinVariant{ true, 2.0 });
  EXPECT_EQ(again.psfs[0].data, fixed.psfs[0].data);
  EXPECT_EQ(loadLens("builtin:eye", &w).psfs[0].data, best.psfs[0].data);
  // A lens file cannot be refocused.
  EXPECT_THROW(loadLens("/nonexistent/lens", &w, BuiltinVariant{ false, 1.0 }), LensError);
}
