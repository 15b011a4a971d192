#pragma once
// vtkZBufferToDistance: a render window's z-buffer (normalised depth in
// [0, 1], as vtkWindowToImageFilter gives with SetInputBufferTypeToZBuffer)
// to metric distance along each pixel's ray, in metres; background (1) is
// +inf, optical infinity. The camera is a member, as in
// vtkDepthImageToPointCloud: its clipping range, projection and view angle
// at the time of the render are used (GetMTime includes the camera's), so
// capture depth from the scene's own window and keep the camera still until
// the frame is converted. A thin adapter over lenssim::zBufferToDistance.
#include "LensSimFiltersModule.h"

#include <vtkImageAlgorithm.h>

class vtkCamera;

class LENSSIMFILTERS_EXPORT vtkZBufferToDistance : public vtkImageAlgorithm
{
public:
  static vtkZBufferToDistance* New();
  vtkTypeMacro(vtkZBufferToDistance, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void SetCamera(vtkCamera* camera);
  vtkGetObjectMacro(Camera, vtkCamera);
  vtkMTimeType GetMTime() override;

  // The horizontal field of view the conversion used (degrees).
  double GetFieldOfViewH() const { return this->LastFieldOfViewH; }
  const double* GetLastClippingRange() const { return this->LastClippingRange; }

protected:
  vtkZBufferToDistance();
  ~vtkZBufferToDistance() override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  vtkCamera* Camera = nullptr;
  double LastFieldOfViewH = 0;
  double LastClippingRange[2] = { 0, 0 };

private:
  vtkZBufferToDistance(const vtkZBufferToDistance&) = delete;
  void operator=(const vtkZBufferToDistance&) = delete;
};

// The horizontal field of view of a camera for an image of the given aspect
// (width / height), whichever angle the camera holds.
double vtkCameraHorizontalFieldOfView(vtkCamera* camera, double aspect);
