#include "vtkPixelPSFSource.h"

#include "LensError.h"

#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkInformationVector.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkStringArray.h>

vtkStandardNewMacro(vtkPixelPSFSource);

vtkPixelPSFSource::vtkPixelPSFSource()
{
  this->SetNumberOfInputPorts(0);
  this->SetNumberOfOutputPorts(1);
}

void vtkPixelPSFSource::SetLens(std::shared_ptr<const lenssim::LensModel> lens)
{
  if (lens != this->Lens)
  {
    this->Lens = std::move(lens);
    this->Modified();
  }
}

void vtkPixelPSFSource::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Lens: " << (this->Lens ? this->Lens->name : std::string("(none)")) << "\n";
  os << indent << "DisplayWidth: " << this->DisplayWidth << "\n";
  os << indent << "FieldOfViewH: " << this->FieldOfViewH << "\n";
  os << indent << "EnergyThreshold: " << this->EnergyThreshold << "\n";
  os << indent << "PSFScale: " << (this->PSFScale == 0 ? "local" : "uniform") << "\n";
}

void vtkPixelPSFSource::Compute()
{
  lenssim::DisplayGeometry display;
  display.width = this->DisplayWidth;
  display.fovHDeg = this->FieldOfViewH;
  lenssim::PixelPSFOptions options;
  options.eps = this->EnergyThreshold;
  options.scale = this->PSFScale == 0 ? lenssim::PSFScale::Local : lenssim::PSFScale::Uniform;
  this->Grid = std::make_shared<lenssim::PixelPSFGrid>(lenssim::makePixelPSFs(*this->Lens, display, options));
}

int vtkPixelPSFSource::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  if (!this->Lens)
  {
    vtkErrorMacro("No lens set.");
    return 0;
  }
  // The support depends on every PSF, so it is computed here; RequestData
  // only copies the result out.
  try
  {
    this->Compute();
  }
  catch (const lenssim::LensError& e)
  {
    vtkErrorMacro(<< e.what());
    return 0;
  }
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  int extent[6] = { 0, this->Grid->width - 1, 0, this->Grid->height - 1, 0,
    static_cast<int>(this->Grid->nodeCount()) - 1 };
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  vtkDataObject::SetPointDataActiveScalarInfo(outInfo, VTK_FLOAT, this->Grid->channels);
  return 1;
}

int vtkPixelPSFSource::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkImageData* out = vtkImageData::GetData(outputVector);
  const lenssim::PixelPSFGrid& g = *this->Grid;
  out->SetExtent(0, g.width - 1, 0, g.height - 1, 0, static_cast<int>(g.nodeCount()) - 1);
  out->SetSpacing(1, 1, 1);
  out->SetOrigin(-g.radiusX(), -g.radiusY(), 0);
  vtkNew<vtkFloatArray> scalars;
  scalars->SetName("PSF");
  scalars->SetNumberOfComponents(g.channels);
  scalars->SetNumberOfTuples(static_cast<vtkIdType>(g.width) * g.height * g.nodeCount());
  float* dst = scalars->GetPointer(0);
  for (size_t node = 0; node < g.nodeCount(); ++node)
  {
    for (int r = 0; r < g.height; ++r)
    {
      // Pictures are top-down, VTK images bottom-up: flip here, once.
      const int vtkRow = g.height - 1 - r;
      for (int c = 0; c < g.width; ++c)
      {
        const size_t t = (node * g.height + vtkRow) * g.width + c;
        for (int ch = 0; ch < g.channels; ++ch)
        {
          dst[t * g.channels + ch] = g.psf(node, ch)[static_cast<size_t>(r) * g.width + c];
        }
      }
    }
  }
  out->GetPointData()->SetScalars(scalars);

  auto addArray = [out](const char* name, const std::vector<double>& values) {
    vtkNew<vtkDoubleArray> a;
    a->SetName(name);
    for (double v : values)
    {
      a->InsertNextValue(v);
    }
    out->GetFieldData()->AddArray(a);
  };
  addArray("HorizontalAnglesDeg", g.hAnglesDeg);
  addArray("VerticalAnglesDeg", g.vAnglesDeg);
  addArray("Depths", g.depths);
  addArray("ScaleX", g.scaleX);
  addArray("ScaleY", g.scaleY);
  addArray("EnergyKept", g.energyKept);
  vtkNew<vtkStringArray> axis;
  axis->SetName("DepthAxis");
  axis->InsertNextValue(lenssim::depthAxisName(g.depthAxis));
  out->GetFieldData()->AddArray(axis);
  return 1;
}
