#pragma once
// vtkDistortionWarp: what the eye sees through a lens, sharp. A thin adapter
// over lenssim::warpToEyeDirections (Filters/Core/DistortionWarp.h).
//
// Input port 0: colour over object directions (vtkImageData, 1 to 4
// components; unsigned char is sRGB and is decoded, float is linear). Input
// port 1: depth (one component, metres from the eye's centre of rotation
// along each pixel's ray; inf = optical infinity). Both are rendered over
// InputFieldOfViewH (square pixels, principal point at the centre, as
// Documentation/Conventions.md). Output port 0: colour over eye directions,
// float linear, OutputSize pixels over OutputFieldOfViewH; output port 1:
// depth there (never interpolated: each value exists in the input). The
// lens is a member (its deviation map, format version 2), like the kernels
// of vtkImageSeparableConvolution; the per-pixel plan made from it is kept
// across frames until the lens or a geometry changes. A lens without one
// warps nothing (the input is resampled, which with the geometry
// MarginFor gives is an exact crop).
#include "LensSimFiltersModule.h"

#include "DistortionWarp.h"

#include <vtkFloatArray.h>
#include <vtkImageAlgorithm.h>
#include <vtkSmartPointer.h>

#include <memory>

class LENSSIMFILTERS_EXPORT vtkDistortionWarp : public vtkImageAlgorithm
{
public:
  static vtkDistortionWarp* New();
  vtkTypeMacro(vtkDistortionWarp, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void SetColorInputConnection(vtkAlgorithmOutput* port) { this->SetInputConnection(0, port); }
  void SetDepthInputConnection(vtkAlgorithmOutput* port) { this->SetInputConnection(1, port); }
  void SetColorInputData(vtkDataObject* d) { this->SetInputData(0, d); }
  void SetDepthInputData(vtkDataObject* d) { this->SetInputData(1, d); }
  vtkAlgorithmOutput* GetColorOutputPort() { return this->GetOutputPort(0); }
  vtkAlgorithmOutput* GetDepthOutputPort() { return this->GetOutputPort(1); }

  void SetLens(std::shared_ptr<const lenssim::LensModel> lens);
  std::shared_ptr<const lenssim::LensModel> GetLens() const { return this->Lens; }

  vtkSetClampMacro(InputFieldOfViewH, double, 1e-6, 179.999999);
  vtkGetMacro(InputFieldOfViewH, double);
  vtkSetClampMacro(OutputFieldOfViewH, double, 1e-6, 179.999999);
  vtkGetMacro(OutputFieldOfViewH, double);
  vtkSetVector2Macro(OutputSize, int);
  vtkGetVector2Macro(OutputSize, int);

  // The extra pixels each side an input needs (at the output's pixel pitch)
  // so that every output direction finds its object inside it: render the
  // input at OutputSize + 2 margin over the matching field of view.
  static int MarginFor(const lenssim::LensModel& lens, int width, int height, double fovHDeg);

  const lenssim::WarpStats& GetLastStats() const { return this->LastStats; }
  // The last outputs as the core's pictures (rows top-down, linear light and
  // metres): the values the output ports hold, for a caller that works on
  // pictures (vtkDepthDependentConvolution::BlurPicture) without
  // converting them back.
  const lenssim::PlanarImage& GetColorOutputPicture() const { return this->ColourOut; }
  const lenssim::PlanarImage& GetDepthOutputPicture() const { return this->DepthOut; }

protected:
  vtkDistortionWarp();
  ~vtkDistortionWarp() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  std::shared_ptr<const lenssim::LensModel> Lens;
  double InputFieldOfViewH = 60.0;
  double OutputFieldOfViewH = 60.0;
  int OutputSize[2] = { 256, 256 };
  lenssim::WarpStats LastStats;
  // Kept across frames while the lens, the geometries and the channel count
  // stay (the lens moves with the head): most of a warp's cost.
  std::unique_ptr<lenssim::WarpPlan> Plan;
  vtkMTimeType PlanTime = 0;
  int PlanChannels = 0;
  // The core's pictures of the inputs and outputs, refilled frame after
  // frame (fresh ones cost a page fault per 4 KB on every frame).
  lenssim::PlanarImage ColourIn, DepthIn, ColourOut, DepthOut;
  // The outputs' arrays of the last frame, refilled where only this filter
  // and its outputs hold them.
  vtkSmartPointer<vtkFloatArray> OutArrays[2];

private:
  vtkDistortionWarp(const vtkDistortionWarp&) = delete;
  void operator=(const vtkDistortionWarp&) = delete;
};
