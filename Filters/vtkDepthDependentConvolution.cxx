#include "vtkDepthDependentConvolution.h"
#include "vtkPictureRows.h"

#include "ColorImage.h"
#include "LensError.h"

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkInformationVector.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkSMPTools.h>
#include <vtkStreamingDemandDrivenPipeline.h>

#include <algorithm>
#include <cmath>

vtkStandardNewMacro(vtkDepthDependentConvolution);

vtkDepthDependentConvolution::vtkDepthDependentConvolution()
{
  this->SetNumberOfInputPorts(2);
  this->SetNumberOfOutputPorts(1);
}

vtkDepthDependentConvolution::~vtkDepthDependentConvolution() = default;

void vtkDepthDependentConvolution::SetLens(std::shared_ptr<const lenssim::LensModel> lens)
{
  if (lens != this->Lens)
  {
    this->Lens = std::move(lens);
    this->Modified();
  }
}

void vtkDepthDependentConvolution::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Lens: " << (this->Lens ? this->Lens->name : std::string("(none)")) << "\n";
  os << indent << "FieldOfViewH: " << this->FieldOfViewH << "\n";
  os << indent << "Method: " << lenssim::blurMethodName(static_cast<lenssim::BlurMethod>(this->Method)) << "\n";
  os << indent << "Mode: " << lenssim::blurModeName(static_cast<lenssim::BlurMode>(this->Mode)) << "\n";
  os << indent << "Rank: " << this->Rank << "\n";
  os << indent << "Tolerance: " << this->Tolerance << "\n";
  os << indent << "EnergyThreshold: " << this->EnergyThreshold << "\n";
  os << indent << "PSFScale: " << (this->PSFScale ? "uniform" : "local") << "\n";
  os << indent << "DepthKind: " << (this->DepthKind ? "z" : "distance") << "\n";
  os << indent << "OutputLinearFloat: " << this->OutputLinearFloat << "\n";
}

int vtkDepthDependentConvolution::FillInputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  (void)port;
  return 1;
}

int vtkDepthDependentConvolution::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  // The output has the colour input's extent and scalar type.
  vtkInformation* inColor = inputVector[0]->GetInformationObject(0);
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  int extent[6];
  inColor->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  return 1;
}

int vtkDepthDependentConvolution::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  int ext[6], whole[6];
  outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), ext);
  vtkInformation* inColor = inputVector[0]->GetInformationObject(0);
  inColor->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
  // Pad by the PSF support (known once the engine exists; else the whole
  // extent, which the first execution needs anyway to size the PSFs).
  int rx = whole[1] - whole[0], ry = whole[3] - whole[2];
  if (this->Grid && this->EngineTime >= this->GetMTime())
  {
    rx = this->Grid->radiusX();
    ry = this->Grid->radiusY();
  }
  int padded[6] = { std::max(whole[0], ext[0] - rx), std::min(whole[1], ext[1] + rx),
    std::max(whole[2], ext[2] - ry), std::min(whole[3], ext[3] + ry), whole[4], whole[5] };
  for (int port = 0; port < 2; ++port)
    inputVector[port]->GetInformationObject(0)->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), padded, 6);
  return 1;
}

void vtkDepthDependentConvolution::RunEngine(
  const lenssim::PlanarImage& colour, const lenssim::PlanarImage& depth, int ox, int oy)
{
  this->Engine->setProgressCallback([this](double f) {
    this->UpdateProgress(f);
    return !this->GetAbortExecute();
  });
  // The last picture's storage back to the engine: the frame blurs into
  // memory it already holds (a fresh picture is faulted in page by page).
  this->Engine->recycle(std::move(this->OutputPicture));
  this->OutputPicture = lenssim::PlanarImage();
  this->OutputPicture = this->Engine->applyRegion(colour, depth, ox, oy, &this->LastStats);
}

bool vtkDepthDependentConvolution::BlurPicture(const lenssim::PlanarImage& colour, const lenssim::PlanarImage& depth)
{
  if (!this->Lens)
    throw lenssim::LensError("vtkDepthDependentConvolution: no lens set");
  if (colour.width != depth.width || colour.height != depth.height || depth.channels != 1)
    throw lenssim::LensError("vtkDepthDependentConvolution: the colour picture is " + std::to_string(colour.width) +
      " x " + std::to_string(colour.height) + ", the depth " + std::to_string(depth.width) + " x " +
      std::to_string(depth.height) + " with " + std::to_string(depth.channels) +
      " channels; expected the same size and one depth channel");
  this->PrepareEngine(colour.width, colour.height);
  const lenssim::PlanarImage* d = &depth;
  if (this->DepthKind == 1) // z-depth: along the line of sight, as RequestData converts it
  {
    this->DepthIn = depth;
    lenssim::zDepthToDistance(this->DepthIn, lenssim::DisplayGeometry{ colour.width, colour.height, this->FieldOfViewH });
    d = &this->DepthIn;
  }
  try
  {
    this->RunEngine(colour, *d, 0, 0);
  }
  catch (const lenssim::BlurAborted&)
  {
    return false;
  }
  return true;
}

void vtkDepthDependentConvolution::PrepareEngine(int width, int height)
{
  if (this->Engine && this->EngineTime >= this->GetMTime() && this->EngineSize[0] == width &&
    this->EngineSize[1] == height)
    return;
  lenssim::DisplayGeometry display{ width, height, this->FieldOfViewH };
  lenssim::PixelPSFOptions po;
  po.eps = this->EnergyThreshold;
  po.scale = this->PSFScale ? lenssim::PSFScale::Uniform : lenssim::PSFScale::Local;
  this->Grid = std::make_shared<lenssim::PixelPSFGrid>(lenssim::makePixelPSFs(*this->Lens, display, po));
  lenssim::BlurOptions bo;
  bo.method = static_cast<lenssim::BlurMethod>(this->Method);
  bo.mode = static_cast<lenssim::BlurMode>(this->Mode);
  bo.rank = this->Rank;
  bo.tolerance = this->Tolerance;
  this->Engine = std::make_unique<lenssim::DepthDependentConvolution>(this->Grid, display, bo);
  this->Engine->setParallelFor([](size_t b, size_t e, const std::function<void(size_t)>& body) {
    vtkSMPTools::For(static_cast<vtkIdType>(b), static_cast<vtkIdType>(e), [&](vtkIdType i0, vtkIdType i1) {
      for (vtkIdType i = i0; i < i1; ++i)
        body(static_cast<size_t>(i));
    });
  });
  this->EngineTime = this->GetMTime();
  this->EngineSize[0] = width;
  this->EngineSize[1] = height;
}

int vtkDepthDependentConvolution::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* color = vtkImageData::GetData(inputVector[0]);
  vtkImageData* depth = vtkImageData::GetData(inputVector[1]);
  vtkImageData* out = vtkImageData::GetData(outputVector);
  if (!this->Lens)
  {
    vtkErrorMacro("No lens set.");
    return 0;
  }
  if (!color || !depth || !color->GetPointData()->GetScalars() || !depth->GetPointData()->GetScalars())
  {
    vtkErrorMacro("Both inputs (colour on port 0, depth on port 1) need point scalars.");
    return 0;
  }
  int whole[6], cExt[6], dExt[6], outExt[6];
  inputVector[0]->GetInformationObject(0)->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
  color->GetExtent(cExt);
  depth->GetExtent(dExt);
  outputVector->GetInformationObject(0)->Get(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), outExt);
  // The region both inputs hold (each may hold more than was asked).
  int inExt[6] = { std::max(cExt[0], dExt[0]), std::min(cExt[1], dExt[1]), std::max(cExt[2], dExt[2]),
    std::min(cExt[3], dExt[3]), 0, 0 };
  if (inExt[0] > outExt[0] || inExt[1] < outExt[1] || inExt[2] > outExt[2] || inExt[3] < outExt[3])
  {
    vtkErrorMacro("Colour and depth inputs do not cover the requested extent.");
    return 0;
  }
  vtkDataArray* cs = color->GetPointData()->GetScalars();
  vtkDataArray* ds = depth->GetPointData()->GetScalars();
  if (ds->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("Depth needs one component, found " << ds->GetNumberOfComponents());
    return 0;
  }
  const int W = whole[1] - whole[0] + 1, H = whole[3] - whole[2] + 1;
  const int w = inExt[1] - inExt[0] + 1, h = inExt[3] - inExt[2] + 1;
  const int comps = cs->GetNumberOfComponents();
  const bool srgb = cs->GetDataType() == VTK_UNSIGNED_CHAR;
  const bool alpha = comps == 2 || comps == 4;
  const int colorComps = alpha ? comps - 1 : comps;
  try
  {
    this->PrepareEngine(W, H);
    // VTK rows run bottom-up; pictures top-down: row r of the picture is
    // VTK j = top - r.
    lenssim::PlanarImage& c = this->ColourIn;
    lenssim::PlanarImage& d = this->DepthIn;
    c.reshape(w, h, colorComps);
    d.reshape(w, h, 1);
    // 8-bit colour decodes through a table of the same formula (a pow per
    // sample was half the blur stage of a 512 x 512 frame through the paper
    // lens), read typed where the render window (unsigned char) or the warp
    // (float) gives it: a virtual call per sample costs more than the
    // decoding. Rows in parallel: on one thread this copy was a tenth of the
    // stage behind the warp.
    const std::array<float, 256>* lut = &lenssim::srgb8ToLinear();
    const auto* df = ds->GetDataType() == VTK_FLOAT ? static_cast<const float*>(ds->GetVoidPointer(0)) : nullptr;
    const lenssim::DisplayGeometry display{ W, H, this->FieldOfViewH };
    const int ox = inExt[0] - whole[0], oy = whole[3] - inExt[3];
    const double pixel = display.pixelTangent();
    const int cRow = cExt[1] - cExt[0] + 1, dRow = dExt[1] - dExt[0] + 1;
    vtkSMPTools::For(0, h, [&](int r0, int r1) {
      std::vector<float*> rows(static_cast<size_t>(colorComps));
      for (int r = r0; r < r1; ++r)
      {
        const int j = inExt[3] - r;
        const vtkIdType first = static_cast<vtkIdType>(j - cExt[2]) * cRow + (inExt[0] - cExt[0]);
        const vtkIdType dfirst = static_cast<vtkIdType>(j - dExt[2]) * dRow + (inExt[0] - dExt[0]);
        for (int k = 0; k < colorComps; ++k)
          rows[k] = c.channel(k) + static_cast<size_t>(r) * w;
        lenssim::readTupleRow(cs, first, colorComps, w, lut, rows.data());
        float* dd = d.channel(0) + static_cast<size_t>(r) * w;
        if (df && this->DepthKind != 1)
        {
          // Distances as they are (the same values as the loop below, in
          // float: a float's value compares alike as a double), in vectors.
          const float* zr = df + dfirst;
          for (int i = 0; i < w; ++i)
            dd[i] = zr[i] >= VTK_FLOAT_MAX ? INFINITY : zr[i];
          continue;
        }
        for (int i = 0; i < w; ++i)
        {
          double z = df ? df[dfirst + i] : ds->GetComponent(dfirst + i, 0);
          if (z >= VTK_FLOAT_MAX)
            z = INFINITY;
          dd[i] = static_cast<float>(z);
          if (this->DepthKind == 1) // z-depth: along the line of sight
          {
            const double xt = display.xTangent(ox + i, pixel), yt = display.yTangent(oy + r, pixel);
            dd[i] = static_cast<float>(dd[i] * std::sqrt(1 + xt * xt + yt * yt));
          }
        }
      }
    });
    this->RunEngine(c, d, ox, oy);
    const lenssim::PlanarImage& blurred = this->OutputPicture;

    out->SetExtent(outExt);
    const bool encode = srgb && !this->OutputLinearFloat;
    out->AllocateScalars(this->OutputLinearFloat ? VTK_FLOAT : cs->GetDataType(), comps);
    vtkDataArray* os = out->GetPointData()->GetScalars();
    os->SetName(cs->GetName() ? cs->GetName() : "Blurred");
    const int ow = outExt[1] - outExt[0] + 1;
    // Without alpha, into 8-bit codes or floats, row by row through the
    // array's pointer (the same values as below: a virtual call and an
    // encoder call per sample were a tenth of the view's blur stage).
    const bool typed = comps == colorComps && blurred.channels == colorComps &&
      (encode ? os->GetDataType() == VTK_UNSIGNED_CHAR : os->GetDataType() == VTK_FLOAT);
    void* const outPtr = typed ? os->GetVoidPointer(0) : nullptr;
    if (typed)
      vtkSMPTools::For(outExt[2], outExt[3] + 1, [&](int j0, int j1) {
        std::vector<uint8_t> codes(encode ? static_cast<size_t>(ow) : 0);
        std::vector<const float*> rows(static_cast<size_t>(comps));
        for (int j = j0; j < j1; ++j)
        {
          const int r = inExt[3] - j;
          const size_t first = static_cast<size_t>(j - outExt[2]) * ow;
          for (int k = 0; k < comps; ++k)
            rows[k] = blurred.channel(k) + static_cast<size_t>(r) * blurred.width + (outExt[0] - inExt[0]);
          if (!encode)
          {
            lenssim::writeTupleRow(rows.data(), ow, comps, static_cast<float*>(outPtr) + first * comps);
            continue;
          }
          auto* o8 = static_cast<unsigned char*>(outPtr) + first * comps;
          for (int k = 0; k < comps; ++k)
          {
            lenssim::encodeSrgb8Codes(rows[k], static_cast<size_t>(ow), codes.data());
            for (int i = 0; i < ow; ++i)
              o8[static_cast<size_t>(i) * comps + k] = codes[static_cast<size_t>(i)];
          }
        }
      });
    for (int j = outExt[2]; !typed && j <= outExt[3]; ++j)
    {
      const int r = inExt[3] - j;
      for (int i = outExt[0]; i <= outExt[1]; ++i)
      {
        const vtkIdType oid = static_cast<vtkIdType>(j - outExt[2]) * ow + (i - outExt[0]);
        const vtkIdType iid = static_cast<vtkIdType>(j - cExt[2]) * (cExt[1] - cExt[0] + 1) + (i - cExt[0]);
        for (int k = 0; k < comps; ++k)
        {
          double v;
          if (k < colorComps)
          {
            v = blurred.at(std::min(k, blurred.channels - 1), r, i - inExt[0]);
            if (encode) // round(255 linearToSrgb(v)), by table (ColorImage.h)
              v = std::round(lenssim::encodeSrgb8(static_cast<float>(v)) * 255.0);
          }
          else
          {
            v = cs->GetComponent(iid, k); // alpha passes through
            if (srgb && this->OutputLinearFloat)
              v /= 255.0;
          }
          os->SetComponent(oid, k, v);
        }
      }
    }
  }
  catch (const lenssim::BlurAborted&)
  {
    return 1;
  }
  catch (const lenssim::LensError& e)
  {
    vtkErrorMacro(<< e.what());
    return 0;
  }
  return 1;
}
