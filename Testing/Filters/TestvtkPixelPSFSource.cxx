#include "TestLenses.h"
#include "vtkPixelPSFSource.h"

#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkStringArray.h>

#include <gtest/gtest.h>

using namespace lenssim;

TEST(vtkPixelPSFSource, MatchesTheCoreAndFlipsRows)
{
  auto lens = std::make_shared<LensModel>(test::gaussianLens(3, 2, 2, 21, 3, DepthAxis::VergenceD));
  // Make node 5 asymmetric so a missing flip shows.
  lens->psfs[5] = test::gaussianPSF(21, 21, 1.0, 1.0, 0.0, -4.0, 3);
  checkAndNormalisePSF(lens->psfs[5], "x");
  vtkNew<vtkPixelPSFSource> src;
  src->SetLens(lens);
  src->SetDisplayWidth(640);
  src->SetFieldOfViewH(30);
  src->SetEnergyThreshold(1e-3);
  src->Update();
  vtkImageData* out = src->GetOutput();
  auto grid = src->GetPixelPSFGrid();
  ASSERT_TRUE(grid);
  PixelPSFGrid direct = makePixelPSFs(*lens, { 640, 0, 30 }, { 1e-3, PSFScale::Local });
  int dims[3];
  out->GetDimensions(dims);
  EXPECT_EQ(dims[0], direct.width);
  EXPECT_EQ(dims[1], direct.height);
  EXPECT_EQ(dims[2], 12);
  EXPECT_EQ(out->GetNumberOfScalarComponents(), 3);
  for (size_t node = 0; node < direct.nodeCount(); ++node)
  {
    for (int r = 0; r < direct.height; ++r)
    {
      for (int c = 0; c < direct.width; ++c)
      {
        for (int ch = 0; ch < 3; ++ch)
        {
          // VTK's j counts from the bottom.
          const float v = out->GetScalarComponentAsFloat(c, direct.height - 1 - r, static_cast<int>(node), ch);
          ASSERT_EQ(v, direct.psfs[node].at(ch, r, c));
        }
      }
    }
  }
  EXPECT_EQ(vtkStringArray::SafeDownCast(out->GetFieldData()->GetAbstractArray("DepthAxis"))->GetValue(0),
    "vergence_D");
  auto* h = vtkDoubleArray::SafeDownCast(out->GetFieldData()->GetArray("HorizontalAnglesDeg"));
  ASSERT_TRUE(h);
  EXPECT_EQ(h->GetNumberOfTuples(), 3);
  EXPECT_DOUBLE_EQ(h->GetValue(2), lens->hAnglesDeg[2]);
  EXPECT_DOUBLE_EQ(out->GetOrigin()[0], -direct.radiusX());
}

TEST(vtkPixelPSFSource, ChangingAKnobOrTheLensReexecutes)
{
  auto lens = std::make_shared<LensModel>(test::gaussianLens(2, 2, 1, 31));
  vtkNew<vtkPixelPSFSource> src;
  src->SetLens(lens);
  src->SetDisplayWidth(512);
  src->SetFieldOfViewH(40);
  src->Update();
  int before[3];
  src->GetOutput()->GetDimensions(before);
  src->SetDisplayWidth(2048); // four times the pixels per degree
  src->Update();
  int after[3];
  src->GetOutput()->GetDimensions(after);
  EXPECT_GT(after[0], 3 * before[0] - 6);
  auto small = std::make_shared<LensModel>(test::gaussianLens(1, 1, 1, 5));
  src->SetLens(small);
  src->Update();
  int one[3];
  src->GetOutput()->GetDimensions(one);
  EXPECT_EQ(one[2], 1);
  src->SetPSFScaleToUniform();
  EXPECT_EQ(src->GetPSFScale(), 1);
}
