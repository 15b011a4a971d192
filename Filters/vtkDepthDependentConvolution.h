#pragma once
// vtkDepthDependentConvolution: the paper's depth-dependent blur as a VTK
// filter, a thin adapter over lenssim::DepthDependentConvolution.
//
// Input port 0: colour (vtkImageData, 1 to 4 components; unsigned char is
// sRGB and comes out sRGB, float is linear and comes out linear; a 4th
// component is alpha and passes through unblurred). Input port 1: depth
// (one component, metres along each pixel's ray, or z-depth with
// SetDepthKindToZ; VTK_FLOAT_MAX or inf = optical infinity).
// The lens is a member, like the kernels of vtkImageSeparableConvolution:
// SetLens and every knob re-execute the filter; the pixel PSFs and their
// spectra are kept across frames while lens, image size and knobs stay the
// same. Update extents are padded by the PSF support. Threads run through
// vtkSMPTools; progress is reported and AbortExecute honoured between
// batches of tiles.
#include "LensSimFiltersModule.h"

#include "DepthDependentConvolution.h"

#include <vtkImageAlgorithm.h>

#include <memory>

class LENSSIMFILTERS_EXPORT vtkDepthDependentConvolution : public vtkImageAlgorithm
{
public:
  static vtkDepthDependentConvolution* New();
  vtkTypeMacro(vtkDepthDependentConvolution, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void SetColorInputConnection(vtkAlgorithmOutput* port) { this->SetInputConnection(0, port); }
  void SetDepthInputConnection(vtkAlgorithmOutput* port) { this->SetInputConnection(1, port); }
  void SetColorInputData(vtkDataObject* d) { this->SetInputData(0, d); }
  void SetDepthInputData(vtkDataObject* d) { this->SetInputData(1, d); }

  void SetLens(std::shared_ptr<const lenssim::LensModel> lens);
  std::shared_ptr<const lenssim::LensModel> GetLens() const { return this->Lens; }

  // Full horizontal field of view of the images, degrees.
  vtkSetClampMacro(FieldOfViewH, double, 1e-6, 179.999999);
  vtkGetMacro(FieldOfViewH, double);
  // lenssim::BlurMethod: 0 auto, 1 direct, 2 fft, 3 lowrank, 4 adaptive.
  vtkSetClampMacro(Method, int, 0, 4);
  vtkGetMacro(Method, int);
  // lenssim::BlurMode: 0 gather, 1 scatter, 2 layered.
  vtkSetClampMacro(Mode, int, 0, 2);
  vtkGetMacro(Mode, int);
  vtkSetClampMacro(Rank, int, 1, 100000);
  vtkGetMacro(Rank, int);
  // adaptive (and auto): the largest error allowed relative to the brightest
  // colour, the PSF crop included; 0 = none (auto then picks an exact method).
  vtkSetClampMacro(Tolerance, double, 0.0, 1.0);
  vtkGetMacro(Tolerance, double);
  vtkSetClampMacro(EnergyThreshold, double, 0.0, 0.999999);
  vtkGetMacro(EnergyThreshold, double);
  // 0 local (default), 1 uniform.
  vtkSetClampMacro(PSFScale, int, 0, 1);
  vtkGetMacro(PSFScale, int);
  // 0 distance along the ray (default), 1 z-depth.
  vtkSetClampMacro(DepthKind, int, 0, 1);
  vtkGetMacro(DepthKind, int);
  void SetDepthKindToDistance() { this->SetDepthKind(0); }
  void SetDepthKindToZ() { this->SetDepthKind(1); }

  // Output float linear light whatever the input type (default off: the
  // output has the colour input's type, unsigned char encoded as sRGB again).
  vtkSetMacro(OutputLinearFloat, vtkTypeBool);
  vtkGetMacro(OutputLinearFloat, vtkTypeBool);
  vtkBooleanMacro(OutputLinearFloat, vtkTypeBool);

  // What the last execution used (nodes, planes, time, clamped shares).
  const lenssim::BlurStats& GetLastStats() const { return this->LastStats; }

  // Pictures in, a picture out, for a caller that holds the frame as the
  // core's pictures (rows top-down; vtkDistortionWarp's output pictures):
  // the same blur as RequestData of the whole image with these knobs,
  // without VTK's interleaved arrays on either side, whose conversions
  // were a tenth of the blur stage of render's pan (Benchmarks.md). The
  // colour is linear light, the depth as DepthKind says (inf = optical
  // infinity). The output port is not touched. Throws lenssim::LensError
  // (no lens, bad input); false where AbortExecute stopped it (then no
  // picture).
  bool BlurPicture(const lenssim::PlanarImage& colour, const lenssim::PlanarImage& depth);
  // The last blurred picture (RequestData's region or BlurPicture's
  // whole image), linear light: the values the output port holds after
  // RequestData.
  const lenssim::PlanarImage& GetOutputPicture() const { return this->OutputPicture; }
  // The pixel PSFs in use (null before the first execution).
  std::shared_ptr<const lenssim::PixelPSFGrid> GetPixelPSFGrid() const { return this->Grid; }

protected:
  vtkDepthDependentConvolution();
  ~vtkDepthDependentConvolution() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  std::shared_ptr<const lenssim::LensModel> Lens;
  double FieldOfViewH = 60.0;
  int Method = 0;
  int Mode = 0;
  int Rank = 8;
  double Tolerance = 0;
  double EnergyThreshold = 1e-4;
  int PSFScale = 0;
  int DepthKind = 0;
  vtkTypeBool OutputLinearFloat = 0;

private:
  vtkDepthDependentConvolution(const vtkDepthDependentConvolution&) = delete;
  void operator=(const vtkDepthDependentConvolution&) = delete;
  // Rebuilds the pixel PSFs and engine when the lens, size or a knob changed.
  void PrepareEngine(int width, int height);
  // Blurs colour and depth (distances), the region at (ox, oy) of the whole
  // image, into OutputPicture; throws lenssim::BlurAborted on AbortExecute.
  void RunEngine(const lenssim::PlanarImage& colour, const lenssim::PlanarImage& depth, int ox, int oy);

  std::shared_ptr<const lenssim::PixelPSFGrid> Grid;
  std::unique_ptr<lenssim::DepthDependentConvolution> Engine;
  vtkMTimeType EngineTime = 0;
  int EngineSize[2] = { 0, 0 };
  lenssim::BlurStats LastStats;
  // The core's pictures of the inputs, refilled frame after frame (fresh
  // ones cost a page fault per 4 KB on every frame).
  lenssim::PlanarImage ColourIn, DepthIn;
  lenssim::PlanarImage OutputPicture;
};
