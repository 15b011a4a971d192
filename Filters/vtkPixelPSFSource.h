#pragma once
// vtkPixelPSFSource: the PSF preprocessing of the paper (section 4.2) as a
// VTK source. The lens model is a member, like the kernels of
// vtkImageSeparableConvolution: setting a new lens, display width, field of
// view, energy threshold or scale mode re-executes it.
//
// Output: a vtkImageData of dimensions (psfWidth, psfHeight, nodes); slice z
// is grid node z (index (d * nv + v) * nh + h), bottom-up as VTK images are,
// with as many float components as the lens has channels. Field data holds
// "HorizontalAnglesDeg", "VerticalAnglesDeg", "Depths" (in the unit named by
// the string array "DepthAxis"), "ScaleX", "ScaleY", "EnergyKept".
// The numerical work is lenssim::makePixelPSFs; GetPixelPSFGrid() gives the
// same result in its core form for downstream filters.
#include "LensSimFiltersModule.h"

#include "PixelPSF.h"

#include <vtkImageAlgorithm.h>

#include <memory>

class LENSSIMFILTERS_EXPORT vtkPixelPSFSource : public vtkImageAlgorithm
{
public:
  static vtkPixelPSFSource* New();
  vtkTypeMacro(vtkPixelPSFSource, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void SetLens(std::shared_ptr<const lenssim::LensModel> lens);
  std::shared_ptr<const lenssim::LensModel> GetLens() const { return this->Lens; }

  // Display width in pixels.
  vtkSetClampMacro(DisplayWidth, int, 1, 65536);
  vtkGetMacro(DisplayWidth, int);
  // Full horizontal field of view in degrees.
  vtkSetClampMacro(FieldOfViewH, double, 1e-6, 179.999999);
  vtkGetMacro(FieldOfViewH, double);
  // Fraction of each PSF's energy the common support may drop (--psf-eps).
  vtkSetClampMacro(EnergyThreshold, double, 0.0, 0.999999);
  vtkGetMacro(EnergyThreshold, double);
  // lenssim::PSFScale: 0 local (default), 1 uniform (the paper's).
  vtkSetClampMacro(PSFScale, int, 0, 1);
  vtkGetMacro(PSFScale, int);
  void SetPSFScaleToLocal() { this->SetPSFScale(0); }
  void SetPSFScaleToUniform() { this->SetPSFScale(1); }

  // The last result in core form (null before the first update).
  std::shared_ptr<const lenssim::PixelPSFGrid> GetPixelPSFGrid() const { return this->Grid; }

protected:
  vtkPixelPSFSource();
  ~vtkPixelPSFSource() override = default;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  std::shared_ptr<const lenssim::LensModel> Lens;
  int DisplayWidth = 1024;
  double FieldOfViewH = 40.0;
  double EnergyThreshold = 1e-4;
  int PSFScale = 0;
  std::shared_ptr<const lenssim::PixelPSFGrid> Grid;

private:
  vtkPixelPSFSource(const vtkPixelPSFSource&) = delete;
  void operator=(const vtkPixelPSFSource&) = delete;
  void Compute();
};
