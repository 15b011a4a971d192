#include "vtkDistortionWarp.h"
#include "vtkPictureRows.h"

#include "ColorImage.h"
#include "LensError.h"

#include <vtkDataArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkInformationVector.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkSMPTools.h>
#include <vtkStreamingDemandDrivenPipeline.h>

#include <cmath>

vtkStandardNewMacro(vtkDistortionWarp);

vtkDistortionWarp::vtkDistortionWarp()
{
  this->SetNumberOfInputPorts(2);
  this->SetNumberOfOutputPorts(2);
}

vtkDistortionWarp::~vtkDistortionWarp() = default;

void vtkDistortionWarp::SetLens(std::shared_ptr<const lenssim::LensModel> lens)
{
  if (lens != this->Lens)
  {
    this->Lens = std::move(lens);
    this->Modified();
  }
}

void vtkDistortionWarp::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Lens: " << (this->Lens ? this->Lens->name : std::string("(none)"))
     << (this->Lens && this->Lens->deviation ? " (deviation map)" : " (no deviation map)") << "\n";
  os << indent << "InputFieldOfViewH: " << this->InputFieldOfViewH << "\n";
  os << indent << "OutputFieldOfViewH: " << this->OutputFieldOfViewH << "\n";
  os << indent << "OutputSize: " << this->OutputSize[0] << " x " << this->OutputSize[1] << "\n";
}

int vtkDistortionWarp::MarginFor(const lenssim::LensModel& lens, int width, int height, double fovHDeg)
{
  const lenssim::StoredDeviation d = lenssim::storedDeviation(lens, lens.channels());
  if (d.perChannel.empty())
    return 0;
  return lenssim::requiredMarginPx(d.perChannel, { width, height, fovHDeg });
}

int vtkDistortionWarp::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

int vtkDistortionWarp::RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  // Both outputs have the output geometry, whatever the input's.
  const int whole[6] = { 0, this->OutputSize[0] - 1, 0, this->OutputSize[1] - 1, 0, 0 };
  for (int port = 0; port < 2; ++port)
  {
    vtkInformation* info = outputVector->GetInformationObject(port);
    info->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole, 6);
    vtkDataObject::SetPointDataActiveScalarInfo(info, VTK_FLOAT, -1);
  }
  return 1;
}

int vtkDistortionWarp::RequestUpdateExtent(vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  // Any output pixel may look anywhere in the input: ask for all of it.
  for (int port = 0; port < 2; ++port)
  {
    vtkInformation* in = inputVector[port]->GetInformationObject(0);
    int whole[6];
    in->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
    in->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), whole, 6);
  }
  return 1;
}

int vtkDistortionWarp::RequestData(vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* colorIn = vtkImageData::GetData(inputVector[0]);
  vtkImageData* depthIn = vtkImageData::GetData(inputVector[1]);
  vtkDataArray* cs = colorIn ? colorIn->GetPointData()->GetScalars() : nullptr;
  vtkDataArray* ds = depthIn ? depthIn->GetPointData()->GetScalars() : nullptr;
  if (!cs || !ds || ds->GetNumberOfComponents() != 1 || !this->Lens)
  {
    vtkErrorMacro("Needs colour and one-component depth inputs, and a lens.");
    return 0;
  }
  int dims[3], ddims[3];
  colorIn->GetDimensions(dims);
  depthIn->GetDimensions(ddims);
  if (dims[0] != ddims[0] || dims[1] != ddims[1])
  {
    vtkErrorMacro("Colour and depth differ in size.");
    return 0;
  }
  const int W = dims[0], H = dims[1];
  const int comps = std::min(3, cs->GetNumberOfComponents());
  // VTK images are bottom-up; the core works on pictures (row 0 at the top).
  lenssim::PlanarImage& colour = this->ColourIn;
  lenssim::PlanarImage& depth = this->DepthIn;
  colour.reshape(W, H, comps);
  depth.reshape(W, H, 1);
  // Typed access where the render window gives it (unsigned char colour,
  // float depth): a virtual call per sample costs more than the warp here.
  // Rows in parallel: on one thread this copy was a quarter of the stage.
  const std::array<float, 256>* lut = &lenssim::srgb8ToLinear();
  vtkSMPTools::For(0, H, [&](int j0, int j1) {
    std::vector<float*> rows(static_cast<size_t>(comps));
    for (int j = j0; j < j1; ++j)
    {
      const int r = H - 1 - j;
      const vtkIdType first = static_cast<vtkIdType>(j) * W;
      for (int k = 0; k < comps; ++k)
        rows[k] = colour.channel(k) + static_cast<size_t>(r) * W;
      lenssim::readTupleRow(cs, first, comps, W, lut, rows.data());
      float* depthRow = depth.channel(0) + static_cast<size_t>(r) * W;
      lenssim::readTupleRow(ds, first, 1, W, nullptr, &depthRow);
    }
  });
  const lenssim::DisplayGeometry in{ W, H, this->InputFieldOfViewH };
  const lenssim::DisplayGeometry out{ this->OutputSize[0], this->OutputSize[1], this->OutputFieldOfViewH };
  lenssim::PlanarImage& c2 = this->ColourOut;
  lenssim::PlanarImage& d2 = this->DepthOut;
  try
  {
    if (!this->Plan || this->PlanTime < this->GetMTime() || this->PlanChannels != comps ||
      this->Plan->input.width != W || this->Plan->input.height != H)
    {
      lenssim::StoredDeviation d = lenssim::storedDeviation(*this->Lens, comps);
      const lenssim::LensDeviation none(lenssim::LensDeviation::Options{});
      if (d.perChannel.empty())
        d.perChannel = { &none };
      this->Plan = std::make_unique<lenssim::WarpPlan>(lenssim::makeWarpPlan(d.perChannel, in, out));
      this->PlanTime = this->GetMTime();
      this->PlanChannels = comps;
    }
    lenssim::warpToEyeDirections(*this->Plan, colour, depth, c2, d2, &this->LastStats);
  }
  catch (const lenssim::LensError& e)
  {
    vtkErrorMacro(<< e.what());
    return 0;
  }
  auto write = [&](int port, const lenssim::PlanarImage& p, const char* name) {
    vtkImageData* img = vtkImageData::GetData(outputVector, port);
    img->SetExtent(0, out.width - 1, 0, out.height - 1, 0, 0);
    // The last frame's array where no one but this filter and this output
    // holds it: a fresh one (12 MB at 1024 x 1024 RGB) was faulted in page
    // by page, 1.7 to 9 ms a frame instead of 1.2.
    vtkSmartPointer<vtkFloatArray>& a = this->OutArrays[port];
    const int ours = 1 + (a && img->GetPointData()->GetScalars() == a.GetPointer() ? 1 : 0);
    if (!a || a->GetReferenceCount() > ours)
      a = vtkSmartPointer<vtkFloatArray>::New();
    a->SetName(name);
    a->SetNumberOfComponents(p.channels);
    a->SetNumberOfTuples(static_cast<vtkIdType>(out.width) * out.height);
    float* dst = a->GetPointer(0);
    vtkSMPTools::For(0, out.height, [&](int j0, int j1) {
      std::vector<const float*> rows(static_cast<size_t>(p.channels));
      for (int j = j0; j < j1; ++j)
      {
        for (int k = 0; k < p.channels; ++k)
          rows[k] = p.channel(k) + static_cast<size_t>(out.height - 1 - j) * out.width;
        lenssim::writeTupleRow(rows.data(), out.width, p.channels, dst + static_cast<size_t>(j) * out.width * p.channels);
      }
    });
    a->Modified();
    img->GetPointData()->SetScalars(a);
  };
  write(0, c2, "Color");
  write(1, d2, "Distance");
  return 1;
}
