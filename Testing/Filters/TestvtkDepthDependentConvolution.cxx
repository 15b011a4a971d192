#include "LensError.h"
#include "LensGenerator.h"
#include "TestLenses.h"
#include "vtkDepthDependentConvolution.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkImageShiftScale.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkUnsignedCharArray.h>

#include <gtest/gtest.h>

#include <random>

using namespace lenssim;

namespace
{
// Colour (VTK bottom-up) and the same as a picture (top-down).
struct Frame
{
  vtkNew<vtkImageData> color, depth;
  PlanarImage picture, depthPicture;
  Frame(int W, int H, int type)
    : picture(W, H, 3), depthPicture(W, H, 1)
  {
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u(0, 1);
    color->SetDimensions(W, H, 1);
    color->AllocateScalars(type, 3);
    depth->SetDimensions(W, H, 1);
    depth->AllocateScalars(VTK_FLOAT, 1);
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i)
      {
        const int r = H - 1 - j;
        for (int k = 0; k < 3; ++k)
        {
          const double v = type == VTK_UNSIGNED_CHAR ? std::floor(u(rng) * 256) : u(rng);
          color->SetScalarComponentFromDouble(i, j, 0, k, v);
          picture.at(k, r, i) = static_cast<float>(v);
        }
        const float z = static_cast<float>(0.3 + 3.0 * i / W);
        depth->SetScalarComponentFromFloat(i, j, 0, 0, z);
        depthPicture.at(0, r, i) = z;
      }
  }
};

// The filter on a frame through a lens at 50 degrees, exact fft.
void setUpFFT(vtkDepthDependentConvolution* filter, Frame& f, std::shared_ptr<const LensModel> lens)
{
  filter->SetColorInputData(f.color);
  filter->SetDepthInputData(f.depth);
  filter->SetLens(std::move(lens));
  filter->SetFieldOfViewH(50);
  filter->SetMethod(2);
}

std::shared_ptr<LensModel> smallProgressive()
{
  LensGeneratorOptions o;
  o.hAnglesDeg = { -20, 0, 20 };
  o.vAnglesDeg = { -15, 0, 15 };
  o.depths = { 0, 1.5, 3 };
  o.pitchArcmin = 3;
  return std::make_shared<LensModel>(generateLens(o));
}
} // namespace

TEST(vtkDepthDependentConvolution, MatchesTheCoreWithTheRowFlip)
{
  auto lens = smallProgressive();
  Frame f(96, 64, VTK_FLOAT);
  vtkNew<vtkDepthDependentConvolution> filter;
  setUpFFT(filter, f, lens);
  filter->Update();
  vtkImageData* out = filter->GetOutput();

  DisplayGeometry display{ 96, 64, 50 };
  auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(*lens, display, {}));
  BlurOptions o;
  o.method = BlurMethod::FFT;
  const PlanarImage expected = DepthDependentConvolution(grid, display, o).apply(f.picture, f.depthPicture);
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 96; ++i)
      for (int k = 0; k < 3; ++k)
        ASSERT_FLOAT_EQ(out->GetScalarComponentAsFloat(i, j, 0, k), expected.at(k, 63 - j, i));
  EXPECT_GT(filter->GetLastStats().nodesUsed, 0u);
  EXPECT_EQ(filter->GetPixelPSFGrid()->width, grid->width);
}

TEST(vtkDepthDependentConvolution, TheFarPlaneIsInfinityForEitherDepthKind)
{
  // A depth buffer's background (VTK_FLOAT_MAX) is at infinity, read in
  // vectors for distances and pixel by pixel for z-depths; both give the
  // core's blur of the same depths with infinity there.
  auto lens = smallProgressive();
  const int W = 80, H = 56;
  Frame f(W, H, VTK_FLOAT);
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i)
      if ((i * 7 + j * 3) % 5 == 0 || j < 4)
      {
        f.depth->SetScalarComponentFromFloat(i, j, 0, 0, VTK_FLOAT_MAX);
        f.depthPicture.at(0, H - 1 - j, i) = INFINITY;
      }
  DisplayGeometry display{ W, H, 50 };
  auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(*lens, display, {}));
  BlurOptions o;
  o.method = BlurMethod::FFT;
  for (int kind : { 0, 1 })
  {
    PlanarImage depth = f.depthPicture;
    if (kind == 1) // z-depths: the filter turns them into distances along each line of sight
    {
      const double p = display.pixelTangent();
      for (int r = 0; r < H; ++r)
        for (int c = 0; c < W; ++c)
        {
          const double xt = display.xTangent(c, p), yt = display.yTangent(r, p);
          float& z = depth.at(0, r, c);
          z = static_cast<float>(z * std::sqrt(1 + xt * xt + yt * yt));
        }
    }
    const PlanarImage expected = DepthDependentConvolution(grid, display, o).apply(f.picture, depth);
    vtkNew<vtkDepthDependentConvolution> filter;
    setUpFFT(filter, f, lens);
    filter->SetDepthKind(kind);
    filter->Update();
    vtkImageData* out = filter->GetOutput();
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i)
        for (int k = 0; k < 3; ++k)
          ASSERT_FLOAT_EQ(out->GetScalarComponentAsFloat(i, j, 0, k), expected.at(k, H - 1 - j, i))
            << "depth kind " << kind << " at " << i << ", " << j;
  }
}

TEST(vtkDepthDependentConvolution, FloatAndDoubleColourReadAlike)
{
  // Float colour (the warp's output) is read through its pointer, other
  // types through GetComponent: the same samples give the same blur, and a
  // second frame into the kept buffers gives a fresh filter's result.
  auto lens = smallProgressive();
  Frame f(70, 50, VTK_FLOAT), g(70, 50, VTK_DOUBLE);
  auto run = [&](vtkImageData* colour, vtkImageData* depth, vtkDepthDependentConvolution* filter) {
    filter->SetColorInputData(colour);
    filter->SetDepthInputData(depth);
    filter->SetLens(lens);
    filter->SetFieldOfViewH(50);
    filter->SetMethod(2);
    filter->Update();
    vtkNew<vtkImageData> copy;
    copy->DeepCopy(filter->GetOutput());
    return vtkSmartPointer<vtkImageData>(copy.GetPointer());
  };
  vtkNew<vtkDepthDependentConvolution> a, b, kept;
  const auto fromFloat = run(f.color, f.depth, a), fromDouble = run(g.color, g.depth, b);
  run(g.color, g.depth, kept);
  const auto second = run(f.color, f.depth, kept);
  for (vtkImageData* other : { fromDouble.GetPointer(), second.GetPointer() })
    for (int j = 0; j < 50; ++j)
      for (int i = 0; i < 70; ++i)
        for (int k = 0; k < 3; ++k)
          ASSERT_EQ(other->GetScalarComponentAsFloat(i, j, 0, k), fromFloat->GetScalarComponentAsFloat(i, j, 0, k))
            << i << ", " << j;
}

TEST(vtkDepthDependentConvolution, PaddedUpdateExtentGivesTheWholeFrameResult)
{
  auto lens = smallProgressive();
  Frame f(120, 80, VTK_FLOAT);
  // Upstream filters that produce only the extent asked of them.
  vtkNew<vtkImageShiftScale> colorUp, depthUp;
  colorUp->SetInputData(f.color);
  depthUp->SetInputData(f.depth);
  vtkNew<vtkDepthDependentConvolution> filter;
  filter->SetColorInputConnection(colorUp->GetOutputPort());
  filter->SetDepthInputConnection(depthUp->GetOutputPort());
  filter->SetLens(lens);
  filter->SetFieldOfViewH(60);
  filter->Update();
  vtkNew<vtkImageData> whole;
  whole->DeepCopy(filter->GetOutput());
  const int rx = filter->GetPixelPSFGrid()->radiusX(), ry = filter->GetPixelPSFGrid()->radiusY();
  // A piece in the middle, asked for on its own.
  f.color->Modified();
  int piece[6] = { 40, 79, 20, 49, 0, 0 };
  filter->UpdateExtent(piece);
  int upstream[6];
  colorUp->GetOutput()->GetExtent(upstream);
  EXPECT_EQ(upstream[0], 40 - rx); // padded by the PSF support, no more
  EXPECT_EQ(upstream[1], 79 + rx);
  EXPECT_EQ(upstream[2], 20 - ry);
  EXPECT_EQ(upstream[3], 49 + ry);
  vtkImageData* part = filter->GetOutput();
  int ext[6];
  part->GetExtent(ext);
  EXPECT_EQ(ext[0], 40);
  EXPECT_EQ(ext[3], 49);
  for (int j = piece[2]; j <= piece[3]; ++j)
    for (int i = piece[0]; i <= piece[1]; ++i)
      for (int k = 0; k < 3; ++k)
        ASSERT_NEAR(part->GetScalarComponentAsFloat(i, j, 0, k), whole->GetScalarComponentAsFloat(i, j, 0, k), 1e-6);
}

TEST(vtkDepthDependentConvolution, UnsignedCharIsSRGBInAndOut)
{
  auto lens = smallProgressive();
  Frame f(64, 48, VTK_UNSIGNED_CHAR);
  vtkNew<vtkDepthDependentConvolution> filter;
  filter->SetColorInputData(f.color);
  filter->SetDepthInputData(f.depth);
  filter->SetLens(lens);
  filter->SetFieldOfViewH(40);
  filter->Update();
  EXPECT_EQ(filter->GetOutput()->GetScalarType(), VTK_UNSIGNED_CHAR);
  // A constant grey stays the same grey.
  for (int j = 0; j < 48; ++j)
    for (int i = 0; i < 64; ++i)
      for (int k = 0; k < 3; ++k)
        f.color->SetScalarComponentFromDouble(i, j, 0, k, 100);
  f.color->Modified();
  filter->Update();
  for (int j = 0; j < 48; ++j)
    for (int i = 0; i < 64; ++i)
      ASSERT_EQ(filter->GetOutput()->GetScalarComponentAsDouble(i, j, 0, 1), 100);
}

TEST(vtkDepthDependentConvolution, KnobsAndLensReexecuteAndProgressIsReported)
{
  auto lens = smallProgressive();
  Frame f(64, 48, VTK_FLOAT);
  vtkNew<vtkDepthDependentConvolution> filter;
  filter->SetColorInputData(f.color);
  filter->SetDepthInputData(f.depth);
  filter->SetLens(lens);
  int progressEvents = 0;
  vtkNew<vtkCallbackCommand> cb;
  cb->SetClientData(&progressEvents);
  cb->SetCallback([](vtkObject*, unsigned long, void* data, void*) { ++*static_cast<int*>(data); });
  filter->AddObserver(vtkCommand::ProgressEvent, cb);
  filter->Update();
  EXPECT_GT(progressEvents, 1);
  const vtkMTimeType t = filter->GetOutput()->GetMTime();
  filter->Update();
  EXPECT_EQ(filter->GetOutput()->GetMTime(), t); // nothing changed: no re-execution
  filter->SetMode(2);
  filter->Update();
  EXPECT_GT(filter->GetOutput()->GetMTime(), t);
  const vtkMTimeType t2 = filter->GetOutput()->GetMTime();
  filter->SetLens(std::make_shared<LensModel>(test::gaussianLens(2, 2, 2, 9)));
  filter->Update();
  EXPECT_GT(filter->GetOutput()->GetMTime(), t2);
}

TEST(vtkDepthDependentConvolution, BlurPictureIsTheWholeImagesRequestData)
{
  // Pictures in, a picture out: the same floats as the pipeline's output
  // (and GetOutputPicture after RequestData holds them too), for distances
  // and z-depths, exact and adaptive; the output port is left alone.
  auto lens = smallProgressive();
  const int W = 88, H = 60;
  Frame f(W, H, VTK_FLOAT);
  for (int method : { 2, 4 })
    for (int kind : { 0, 1 })
    {
      vtkNew<vtkDepthDependentConvolution> pipeline, pictures;
      for (vtkDepthDependentConvolution* filter : { pipeline.GetPointer(), pictures.GetPointer() })
      {
        setUpFFT(filter, f, lens);
        filter->SetMethod(method);
        filter->SetTolerance(method == 4 ? 1e-3 : 0.0);
        filter->SetDepthKind(kind);
      }
      pipeline->Update();
      vtkImageData* out = pipeline->GetOutput();
      const PlanarImage& kept = pipeline->GetOutputPicture();
      ASSERT_TRUE(pictures->BlurPicture(f.picture, f.depthPicture));
      const PlanarImage& blurred = pictures->GetOutputPicture();
      ASSERT_EQ(blurred.width, W);
      ASSERT_EQ(blurred.height, H);
      ASSERT_EQ(blurred.channels, 3);
      EXPECT_EQ(pictures->GetLastStats().method, method == 4 ? BlurMethod::Adaptive : BlurMethod::FFT);
      for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i)
          for (int k = 0; k < 3; ++k)
          {
            const float v = out->GetScalarComponentAsFloat(i, j, 0, k);
            ASSERT_EQ(v, blurred.at(k, H - 1 - j, i)) << "method " << method << ", depth kind " << kind;
            ASSERT_EQ(v, kept.at(k, H - 1 - j, i)) << "method " << method << ", depth kind " << kind;
          }
      EXPECT_EQ(pictures->GetOutput()->GetNumberOfPoints(), 0);
      // A second frame blurs into the first one's storage (handed back to
      // the engine): the same picture again.
      const std::vector<float> first = blurred.data;
      ASSERT_TRUE(pictures->BlurPicture(f.picture, f.depthPicture));
      EXPECT_EQ(pictures->GetOutputPicture().data, first);
    }
}

TEST(vtkDepthDependentConvolution, BlurPictureRefusesPicturesThatDoNotMatch)
{
  Frame f(40, 30, VTK_FLOAT);
  vtkNew<vtkDepthDependentConvolution> filter;
  try
  {
    filter->BlurPicture(f.picture, f.depthPicture);
    FAIL() << "no lens: expected an error";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("no lens"), std::string::npos) << e.what();
  }
  setUpFFT(filter, f, smallProgressive());
  const PlanarImage smaller(40, 29, 1), twoChannels(40, 30, 2);
  for (const PlanarImage* depth : { &smaller, &twoChannels })
    try
    {
      filter->BlurPicture(f.picture, *depth);
      FAIL() << "expected an error";
    }
    catch (const LensError& e)
    {
      EXPECT_NE(std::string(e.what()).find("expected the same size and one depth channel"), std::string::npos)
        << e.what();
    }
  // A bad depth is the core's error, named as for any caller.
  PlanarImage negative = f.depthPicture;
  negative.at(0, 3, 5) = -1.0f;
  EXPECT_THROW(filter->BlurPicture(f.picture, negative), LensError);
}
