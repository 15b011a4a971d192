#include "vtkZBufferToDistance.h"

#include "DepthBuffer.h"
#include "LensError.h"

#include <vtkCamera.h>
#include <vtkDataArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkInformationVector.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkSMPTools.h>
#include <vtkStreamingDemandDrivenPipeline.h>

#include <algorithm>
#include <cmath>

vtkStandardNewMacro(vtkZBufferToDistance);
vtkCxxSetObjectMacro(vtkZBufferToDistance, Camera, vtkCamera);

double vtkCameraHorizontalFieldOfView(vtkCamera* camera, double aspect)
{
  const double a = camera->GetViewAngle();
  if (camera->GetUseHorizontalViewAngle())
    return a;
  return 2.0 * std::atan(std::tan(a * M_PI / 360.0) * aspect) * 180.0 / M_PI;
}

vtkZBufferToDistance::vtkZBufferToDistance() = default;

vtkZBufferToDistance::~vtkZBufferToDistance()
{
  this->SetCamera(nullptr);
}

vtkMTimeType vtkZBufferToDistance::GetMTime()
{
  vtkMTimeType t = this->Superclass::GetMTime();
  if (this->Camera)
    t = std::max(t, this->Camera->GetMTime());
  return t;
}

void vtkZBufferToDistance::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Camera: " << this->Camera << "\n";
  os << indent << "LastFieldOfViewH: " << this->LastFieldOfViewH << "\n";
}

int vtkZBufferToDistance::RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector* out)
{
  vtkDataObject::SetPointDataActiveScalarInfo(out->GetInformationObject(0), VTK_FLOAT, 1);
  return 1;
}

int vtkZBufferToDistance::RequestData(vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* in = vtkImageData::GetData(inputVector[0]);
  vtkImageData* out = vtkImageData::GetData(outputVector);
  if (!this->Camera)
  {
    vtkErrorMacro("No camera set.");
    return 0;
  }
  vtkDataArray* zs = in ? in->GetPointData()->GetScalars() : nullptr;
  if (!zs || zs->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("Input needs one-component z-buffer scalars.");
    return 0;
  }
  int dims[3];
  in->GetDimensions(dims);
  const int W = dims[0], H = dims[1];
  // Into top-down rows, in parallel, through the array's pointer where it
  // holds floats (the render window's z-buffer does): a virtual call per
  // sample on one thread was most of this filter.
  lenssim::PlanarImage zb;
  zb.reshape(W, H, 1);
  vtkFloatArray* zf = vtkFloatArray::SafeDownCast(zs);
  vtkSMPTools::For(0, H, [&](int j0, int j1) {
    for (int j = j0; j < j1; ++j)
    {
      float* row = zb.channel(0) + static_cast<size_t>(H - 1 - j) * W;
      const vtkIdType first = static_cast<vtkIdType>(j) * W;
      if (zf)
        std::copy(zf->GetPointer(first), zf->GetPointer(first) + W, row);
      else
        for (int i = 0; i < W; ++i)
          row[i] = static_cast<float>(zs->GetComponent(first + i, 0));
    }
  });
  double range[2];
  this->Camera->GetClippingRange(range);
  this->LastClippingRange[0] = range[0];
  this->LastClippingRange[1] = range[1];
  this->LastFieldOfViewH = vtkCameraHorizontalFieldOfView(this->Camera, static_cast<double>(W) / H);
  lenssim::PlanarImage dist;
  try
  {
    dist = lenssim::zBufferToDistance(zb, { W, H, this->LastFieldOfViewH }, { range[0], range[1] },
      this->Camera->GetParallelProjection() != 0);
  }
  catch (const lenssim::LensError& e)
  {
    vtkErrorMacro(<< e.what());
    return 0;
  }
  out->CopyStructure(in);
  vtkNew<vtkFloatArray> a;
  a->SetName("Distance");
  a->SetNumberOfTuples(static_cast<vtkIdType>(W) * H);
  float* const dst = a->GetPointer(0);
  vtkSMPTools::For(0, H, [&](int j0, int j1) {
    for (int j = j0; j < j1; ++j)
    {
      const float* row = dist.channel(0) + static_cast<size_t>(H - 1 - j) * W;
      std::copy(row, row + W, dst + static_cast<vtkIdType>(j) * W);
    }
  });
  out->GetPointData()->SetScalars(a);
  return 1;
}
