#include "WindowCapture.h"

#include <vtkDataArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkUnsignedCharArray.h>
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
  // The frame's arrays (8-bit colour, float depth) read through their
  // pointers, others through GetComponent: the same values (a sample as a
  // double times the scale), without a virtual call per sample.
  auto fill = [&](const auto* s) {
    for (int j = 0; j < dims[1]; ++j)
    {
      const auto* row = s + static_cast<size_t>(j) * dims[0] * C;
      for (int k = 0; k < C; ++k)
      {
        float* out = p.channel(k) + static_cast<size_t>(dims[1] - 1 - j) * dims[0];
        for (int i = 0; i < dims[0]; ++i)
          out[i] = static_cast<float>(static_cast<double>(row[static_cast<size_t>(i) * C + k]) * scale);
      }
    }
  };
  if (auto* u = vtkUnsignedCharArray::SafeDownCast(a))
    fill(u->GetPointer(0));
  else if (auto* f = vtkFloatArray::SafeDownCast(a))
    fill(f->GetPointer(0));
  else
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
