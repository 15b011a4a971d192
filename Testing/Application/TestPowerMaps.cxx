#include "PowerMaps.h"

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkRenderWindow.h>
#include <vtkRendererCollection.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

using namespace lenssim;

namespace
{
// A field over 40 x 40 mm of lens: a bowl, or a ramp across.
vtkSmartPointer<vtkImageData> field(bool bowl)
{
  auto img = vtkSmartPointer<vtkImageData>::New();
  const int n = 81;
  img->SetDimensions(n, n, 1);
  img->SetOrigin(-20, -20, 0);
  img->SetSpacing(0.5, 0.5, 1);
  img->AllocateScalars(VTK_DOUBLE, 1);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
    {
      const double x = -20 + 0.5 * i, y = -20 + 0.5 * j;
      img->SetScalarComponentFromDouble(i, j, 0, 0, bowl ? (x * x + y * y) / 200 : 1 + (x + 20) / 20);
    }
  return img;
}

bool samePixels(const PlanarImage& a, const PlanarImage& b)
{
  return a.width == b.width && a.height == b.height && a.channels == b.channels &&
    std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}
} // namespace

TEST(PowerMaps, MapsSharingAWindowAreThoseOfWindowsOfTheirOwn)
{
  // writePowerMaps and writeDistortionMaps render their maps one after the
  // other in one window: each must come out as it does alone (nothing of
  // the map before it left in the window).
  MapMarks marks;
  marks.fittingCross = glm::dvec2(0, 4);
  marks.nodes = { { 0, 0 }, { 5, -10 } };
  const auto bowl = field(true), ramp = field(false);
  const PlanarImage bowlAlone = renderLensMap(nullptr, bowl, 4.0, "bowl", marks);
  const PlanarImage rampAlone = renderLensMap(nullptr, ramp, 3.0, "ramp", {}, 1.0, 0.25, "x");
  ASSERT_EQ(bowlAlone.width, 720);
  ASSERT_EQ(bowlAlone.height, 640);
  ASSERT_EQ(bowlAlone.channels, 3);
  EXPECT_FALSE(samePixels(bowlAlone, rampAlone));
  const auto win = lensMapWindow();
  const PlanarImage first = renderLensMap(win, bowl, 4.0, "bowl", marks);
  const PlanarImage second = renderLensMap(win, ramp, 3.0, "ramp", {}, 1.0, 0.25, "x");
  const PlanarImage third = renderLensMap(win, bowl, 4.0, "bowl", marks);
  EXPECT_TRUE(samePixels(first, bowlAlone));
  EXPECT_TRUE(samePixels(second, rampAlone));
  EXPECT_TRUE(samePixels(third, bowlAlone));
  EXPECT_EQ(win->GetRenderers()->GetNumberOfItems(), 0); // each map takes its renderer away again
}
