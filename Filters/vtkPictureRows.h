#pragma once
// Rows between VTK arrays (tuples interleaved, rows bottom-up) and the core's
// pictures (planes, rows top-down), for the filters' adapters. Typed where
// the array's type allows: a virtual call per sample cost more than the
// warp or the blur's own copy.
#include <vtkDataArray.h>
#include <vtkType.h>

#include <array>
#include <cstddef>

namespace lenssim
{
// Component k of the n tuples from `first` of `a` into dst: with `lut`,
// 8-bit values through it (sRGB codes to linear light); floats as they are;
// anything else (8-bit values without a table too) through GetComponent.
inline void readComponentRow(
  vtkDataArray* a, vtkIdType first, int k, int n, const std::array<float, 256>* lut, float* dst)
{
  const int nc = a->GetNumberOfComponents();
  if (lut && a->GetDataType() == VTK_UNSIGNED_CHAR)
  {
    const auto* p = static_cast<const unsigned char*>(a->GetVoidPointer(0));
    for (int i = 0; i < n; ++i)
      dst[i] = (*lut)[p[(first + i) * nc + k]];
  }
  else if (a->GetDataType() == VTK_FLOAT)
  {
    const auto* p = static_cast<const float*>(a->GetVoidPointer(0));
    for (int i = 0; i < n; ++i)
      dst[i] = p[(first + i) * nc + k];
  }
  else
    for (int i = 0; i < n; ++i)
      dst[i] = static_cast<float>(a->GetComponent(first + i, k));
}

// A picture row of one channel into component k of n interleaved float
// tuples of `comps` components each.
inline void writeComponentRow(const float* src, int n, int k, int comps, float* dst)
{
  for (int i = 0; i < n; ++i)
    dst[static_cast<size_t>(i) * comps + k] = src[i];
}
} // namespace lenssim
