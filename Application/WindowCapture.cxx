#include "WindowCapture.h"

#include "ColorImage.h"

#include <algorithm>
#include <array>
#include <type_traits>

#include <vtkDataArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkSMPTools.h>
#include <vtkUnsignedCharArray.h>
#include <vtkRenderWindow.h>
#include <vtkWindowToImageFilter.h>

namespace lenssim
{
PlanarImage vtkImageToPicture(vtkImageData* img, double scale)
{
  PlanarImage p;
  vtkImageToPicture(img, scale, p);
  return p;
}

void vtkImageToPicture(vtkImageData* img, double scale, PlanarImage& p, int m)
{
  int dims[3];
  img->GetDimensions(dims);
  vtkDataArray* a = img->GetPointData()->GetScalars();
  const int C = a->GetNumberOfComponents();
  m = std::clamp(m, 0, std::min(dims[0], dims[1]) / 2);
  const int w = dims[0] - 2 * m, h = dims[1] - 2 * m;
  p.reshape(w, h, C);
  // The frame's arrays (8-bit colour, float depth) read through their
  // pointers, others through GetComponent: the same values (a sample as a
  // double times the scale), without a virtual call per sample. Picture row
  // r is VTK row dims[1] - 1 - m - r.
  // With the component count known to the compiler for the frame's layouts
  // (1 and 3), each row is read once and the strided loads become vector
  // shuffles: the same values.
  auto rows = [&](const auto* s, auto channels) {
    constexpr int NC = decltype(channels)::value;
    const int nc = NC > 0 ? NC : C;
    vtkSMPTools::For(0, h, [&](int r0, int r1) {
      for (int r = r0; r < r1; ++r)
      {
        const auto* row = s + (static_cast<size_t>(dims[1] - 1 - m - r) * dims[0] + m) * nc;
        if constexpr (NC > 0)
        {
          float* out[NC];
          for (int k = 0; k < NC; ++k)
            out[k] = p.channel(k) + static_cast<size_t>(r) * w;
          for (int i = 0; i < w; ++i)
            for (int k = 0; k < NC; ++k)
              out[k][i] = static_cast<float>(static_cast<double>(row[static_cast<size_t>(i) * NC + k]) * scale);
        }
        else
          for (int k = 0; k < nc; ++k)
          {
            float* out = p.channel(k) + static_cast<size_t>(r) * w;
            for (int i = 0; i < w; ++i)
              out[i] = static_cast<float>(static_cast<double>(row[static_cast<size_t>(i) * nc + k]) * scale);
          }
      }
    });
  };
  auto fill = [&](const auto* s) {
    if (C == 1)
      rows(s, std::integral_constant<int, 1>{});
    else if (C == 3)
      rows(s, std::integral_constant<int, 3>{});
    else
      rows(s, std::integral_constant<int, 0>{});
  };
  if (auto* u = vtkUnsignedCharArray::SafeDownCast(a))
    fill(u->GetPointer(0));
  else if (auto* f = vtkFloatArray::SafeDownCast(a))
    fill(f->GetPointer(0));
  else
    for (int r = 0; r < h; ++r)
      for (int i = 0; i < w; ++i)
        for (int k = 0; k < C; ++k)
          p.at(k, r, i) = static_cast<float>(
            a->GetComponent(static_cast<vtkIdType>(dims[1] - 1 - m - r) * dims[0] + m + i, k) * scale);
}

void vtkSrgbImageToPictures(vtkImageData* img, int m, PlanarImage& codes, PlanarImage& linear)
{
  vtkUnsignedCharArray* u = vtkUnsignedCharArray::SafeDownCast(img->GetPointData()->GetScalars());
  if (!u || u->GetNumberOfComponents() != 3)
  {
    vtkImageToPicture(img, 1.0 / 255.0, codes, m);
    linear = codes;
    decodeSrgbInPlace(linear.data.data(), linear.data.size());
    return;
  }
  // Per code, the two calls' values: k / 255 as vtkImageToPicture forms it
  // (a double times the scale, to float), and decodeSrgbInPlace's value of
  // that float (srgbToLinear of it, whichever branch it takes). Three
  // passes over 12 MB (convert, copy, decode) were 3.9 ms of a 1024 x 1024
  // frame, uncounted after its blur.
  static const auto tables = [] {
    std::array<std::array<float, 256>, 2> t{};
    for (int k = 0; k < 256; ++k)
    {
      t[0][static_cast<size_t>(k)] = static_cast<float>(static_cast<double>(k) * (1.0 / 255.0));
      t[1][static_cast<size_t>(k)] = static_cast<float>(srgbToLinear(t[0][static_cast<size_t>(k)]));
    }
    return t;
  }();
  int dims[3];
  img->GetDimensions(dims);
  m = std::clamp(m, 0, std::min(dims[0], dims[1]) / 2);
  const int w = dims[0] - 2 * m, h = dims[1] - 2 * m;
  codes.reshape(w, h, 3);
  linear.reshape(w, h, 3);
  const unsigned char* s = u->GetPointer(0);
  vtkSMPTools::For(0, h, [&](int r0, int r1) {
    for (int r = r0; r < r1; ++r)
    {
      const unsigned char* row = s + (static_cast<size_t>(dims[1] - 1 - m - r) * dims[0] + m) * 3;
      for (int k = 0; k < 3; ++k)
      {
        float* c = codes.channel(k) + static_cast<size_t>(r) * w;
        float* l = linear.channel(k) + static_cast<size_t>(r) * w;
        for (int i = 0; i < w; ++i)
        {
          const unsigned char code = row[static_cast<size_t>(i) * 3 + k];
          c[i] = tables[0][code];
          l[i] = tables[1][code];
        }
      }
    }
  });
}

PlanarImage captureWindow(vtkRenderWindow* window)
{
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  // What the caller last rendered: the filter would render the window again
  // (its default), which doubled the cost of every lens map and snapshot.
  grab->ShouldRerenderOff();
  grab->Update();
  return vtkImageToPicture(grab->GetOutput(), 1.0 / 255.0);
}
} // namespace lenssim
