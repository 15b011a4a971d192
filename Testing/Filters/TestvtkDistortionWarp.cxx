#include "ColorImage.h"
#include "TestLenses.h"
#include "vtkDistortionWarp.h"

#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWeakPointer.h>

#include <gtest/gtest.h>

#include <sstream>

using namespace lenssim;

namespace
{
// A lens model with a stored map of a -4 D sphere (what make-lens writes).
std::shared_ptr<LensModel> minusLens(double F = -4.0)
{
  auto lens = std::make_shared<LensModel>(test::gaussianLens(1, 1, 1, 9));
  LensDeviation::Options o;
  o.prescription = glm::dmat2(F);
  const LensDeviation dev(o);
  lens->deviation = sampleDeviationMap({ &dev }, { 550 }, 50, 0.5);
  return lens;
}

// A VTK image (bottom-up) of unsigned char sRGB colour and float depth.
void makeInputs(int W, int H, vtkImageData* colour, vtkImageData* depth, int seed)
{
  colour->SetDimensions(W, H, 1);
  colour->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  depth->SetDimensions(W, H, 1);
  depth->AllocateScalars(VTK_FLOAT, 1);
  auto* c = static_cast<unsigned char*>(colour->GetScalarPointer());
  auto* d = static_cast<float*>(depth->GetScalarPointer());
  for (int i = 0; i < W * H; ++i)
  {
    for (int k = 0; k < 3; ++k)
      c[3 * i + k] = static_cast<unsigned char>((i * 37 + k * 91 + seed * 13) % 256);
    d[i] = 0.5f + static_cast<float>((i + seed) % 5);
  }
}

// The picture (row 0 at the top) of a bottom-up VTK image.
PlanarImage picture(vtkImageData* img, bool srgb)
{
  int dims[3];
  img->GetDimensions(dims);
  vtkDataArray* a = img->GetPointData()->GetScalars();
  PlanarImage p(dims[0], dims[1], a->GetNumberOfComponents());
  for (int j = 0; j < dims[1]; ++j)
    for (int i = 0; i < dims[0]; ++i)
      for (int k = 0; k < p.channels; ++k)
      {
        const double v = a->GetComponent(static_cast<vtkIdType>(j) * dims[0] + i, k);
        p.at(k, dims[1] - 1 - j, i) = static_cast<float>(srgb ? srgbToLinear(v / 255.0) : v);
      }
  return p;
}
// A warp of those inputs through the lens, from the input geometry to the output's.
void setUpWarp(vtkDistortionWarp* warp, vtkImageData* colour, vtkImageData* depth, std::shared_ptr<const LensModel> lens,
  const DisplayGeometry& in, const DisplayGeometry& out)
{
  warp->SetColorInputData(colour);
  warp->SetDepthInputData(depth);
  warp->SetLens(std::move(lens));
  warp->SetInputFieldOfViewH(in.fovHDeg);
  warp->SetOutputFieldOfViewH(out.fovHDeg);
  warp->SetOutputSize(out.width, out.height);
}
} // namespace

TEST(vtkDistortionWarp, MatchesTheCoreFlipsRowsAndKeepsItsPlan)
{
  auto lens = minusLens();
  const int margin = vtkDistortionWarp::MarginFor(*lens, 64, 48, 50.0);
  EXPECT_GT(margin, 2); // a minus lens shows more of the world
  const DisplayGeometry out{ 64, 48, 50.0 };
  const DisplayGeometry in = marginGeometry(out, margin);
  vtkNew<vtkImageData> colour, depth;
  makeInputs(in.width, in.height, colour, depth, 0);
  vtkNew<vtkDistortionWarp> warp;
  setUpWarp(warp, colour, depth, lens, in, out);
  warp->Update();
  // The core on the same pictures.
  const StoredDeviation dev = storedDeviation(*lens, 3);
  PlanarImage c2, d2;
  warpToEyeDirections(picture(colour, true), picture(depth, false), in, dev.perChannel, out, c2, d2);
  const PlanarImage vc = picture(warp->GetOutput(0), false), vd = picture(warp->GetOutput(1), false);
  ASSERT_EQ(vc.width, 64);
  ASSERT_EQ(vc.height, 48);
  for (size_t i = 0; i < c2.data.size(); ++i)
    ASSERT_NEAR(vc.data[i], c2.data[i], 1e-6) << i;
  EXPECT_EQ(vd.data, d2.data);
  // The output pictures hold what the ports hold, rows top-down (what
  // vtkDepthDependentConvolution::BlurPicture takes from the warp).
  EXPECT_EQ(warp->GetColorOutputPicture().data, vc.data);
  EXPECT_EQ(warp->GetDepthOutputPicture().data, vd.data);
  EXPECT_EQ(warp->GetColorOutputPicture().channels, 3);
  EXPECT_EQ(warp->GetLastStats().outsideShare, 0.0);
  // New input, same lens and geometry: the kept plan gives what a fresh warp gives.
  makeInputs(in.width, in.height, colour, depth, 7);
  colour->Modified();
  depth->Modified();
  warp->Update();
  warpToEyeDirections(picture(colour, true), picture(depth, false), in, dev.perChannel, out, c2, d2);
  const PlanarImage vc2 = picture(warp->GetOutput(0), false);
  for (size_t i = 0; i < c2.data.size(); ++i)
    ASSERT_NEAR(vc2.data[i], c2.data[i], 1e-6) << i;
  // Another lens: the plan is made again (a plus lens magnifies: it looks
  // at fewer input pixels, and differently).
  warp->SetLens(minusLens(+3.0));
  warp->Update();
  const StoredDeviation plus = storedDeviation(*warp->GetLens(), 3);
  warpToEyeDirections(picture(colour, true), picture(depth, false), in, plus.perChannel, out, c2, d2);
  const PlanarImage vc3 = picture(warp->GetOutput(0), false);
  for (size_t i = 0; i < c2.data.size(); ++i)
    ASSERT_NEAR(vc3.data[i], c2.data[i], 1e-6) << i;
  std::ostringstream s;
  warp->Print(s);
  EXPECT_NE(s.str().find("OutputSize: 64 x 48"), std::string::npos);
  EXPECT_NE(s.str().find("(deviation map)"), std::string::npos);
}

TEST(vtkDistortionWarp, RefusesMismatchedInputs)
{
  vtkNew<vtkImageData> colour, depth;
  makeInputs(16, 16, colour, depth, 0);
  vtkNew<vtkImageData> small;
  small->SetDimensions(8, 8, 1);
  small->AllocateScalars(VTK_FLOAT, 1);
  vtkNew<vtkDistortionWarp> warp;
  warp->SetColorInputData(colour);
  warp->SetDepthInputData(small);
  warp->SetLens(minusLens());
  warp->SetOutputSize(16, 16);
  vtkObject::GlobalWarningDisplayOff(); // the error is expected; keep the log clean
  warp->Update();
  vtkObject::GlobalWarningDisplayOn();
  // RequestData refused: nothing comes out.
  EXPECT_EQ(warp->GetOutput(0)->GetNumberOfPoints(), 0);
}

TEST(vtkDistortionWarp, RefillsItsOutputArraysOnlyWhereNoOneElseHoldsThem)
{
  // Frame after frame the warp refills its outputs' arrays (fresh ones were
  // faulted in page by page); an array someone else still holds, as a caller
  // keeping the last frame, is left as it was and a new one comes out.
  auto lens = minusLens();
  const DisplayGeometry out{ 40, 30, 50.0 };
  const DisplayGeometry in = marginGeometry(out, vtkDistortionWarp::MarginFor(*lens, 40, 30, 50.0));
  vtkNew<vtkImageData> colour, depth;
  makeInputs(in.width, in.height, colour, depth, 0);
  vtkNew<vtkDistortionWarp> warp;
  setUpWarp(warp, colour, depth, lens, in, out);
  const StoredDeviation dev = storedDeviation(*lens, 3);
  auto expectCore = [&](const char* when) {
    PlanarImage c2, d2;
    warpToEyeDirections(picture(colour, true), picture(depth, false), in, dev.perChannel, out, c2, d2);
    const PlanarImage vc = picture(warp->GetOutput(0), false), vd = picture(warp->GetOutput(1), false);
    for (size_t i = 0; i < c2.data.size(); ++i)
      ASSERT_NEAR(vc.data[i], c2.data[i], 1e-6) << when << ", sample " << i;
    EXPECT_EQ(vd.data, d2.data) << when;
  };
  warp->Update();
  expectCore("first frame");
  // Weak: it does not hold the array, and it reads null once the array is gone.
  vtkWeakPointer<vtkDataArray> first = warp->GetOutput(0)->GetPointData()->GetScalars();
  makeInputs(in.width, in.height, colour, depth, 5);
  colour->Modified();
  warp->Update();
  expectCore("second frame");
  ASSERT_NE(first.GetPointer(), nullptr) << "not refilled";
  EXPECT_EQ(warp->GetOutput(0)->GetPointData()->GetScalars(), first.GetPointer()) << "not refilled";
  // Held elsewhere: kept as it is.
  vtkSmartPointer<vtkDataArray> held = warp->GetOutput(0)->GetPointData()->GetScalars();
  vtkNew<vtkFloatArray> before;
  before->DeepCopy(held);
  makeInputs(in.width, in.height, colour, depth, 9);
  colour->Modified();
  warp->Update();
  expectCore("third frame");
  EXPECT_NE(warp->GetOutput(0)->GetPointData()->GetScalars(), held.GetPointer());
  ASSERT_EQ(held->GetNumberOfValues(), before->GetNumberOfValues());
  for (vtkIdType i = 0; i < held->GetNumberOfValues(); ++i)
    ASSERT_EQ(static_cast<vtkFloatArray*>(held.GetPointer())->GetValue(i), before->GetValue(i)) << i;
}
