#include "WindowCapture.h"

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkRenderWindow.h>
#include <vtkWindowToImageFilter.h>

namespace lenssim
{
PlanarImage vtkImageToPicture(vtkImageData* img, double scale)
{
  int dims[3];
  img->GetDimensions(dims);
  vtkDataArray* a = img->GetPointData()->GetScalars();
  const int C = a->GetNumberOfComponents();
  PlanarImage p(dims[0], dims[1], C);
  for (int j = 0; j < dims[1]; ++j)
    for (int i = 0; i < dims[0]; ++i)
      for (int k = 0; k < C; ++k)
        p.at(k, dims[1] - 1 - j, i) =
          static_cast<float>(a->GetComponent(static_cast<vtkIdType>(j) * dims[0] + i, k) * scale);
  return p;
}

PlanarImage captureWindow(vtkRenderWindow* window)
{
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  return vtkImageToPicture(grab->GetOutput(), 1.0 / 255.0);
}
} // namespace lenssim
