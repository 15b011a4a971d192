#pragma once
// Rows between VTK arrays (tuples interleaved, rows bottom-up) and the core's
// pictures (planes, rows top-down), for the filters' adapters. Typed where
// the array's type allows: a virtual call per sample cost more than the
// warp or the blur's own copy.
#include <vtkDataArray.h>
#include <vtkType.h>

#include <array>
#include <cstddef>
#include <type_traits>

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

namespace detail
{
// The row's K first components of tuples of NC, in one pass with both
// counts known to the compiler: it turns the strided loads into vector
// shuffles, which a component at a time with run-time counts (the loop
// above) it did not (the blur's copy in was 1.7 ms a frame at 1024 x 1024).
template <int NC, int K, typename T, typename Map>
inline void readTuples(const T* p, int n, float* const* dst, Map map)
{
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < K; ++k)
      dst[k][i] = map(p[static_cast<size_t>(i) * NC + k]);
}

template <int K>
inline void writeTuples(const float* const* src, int n, float* dst)
{
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < K; ++k)
      dst[static_cast<size_t>(i) * K + k] = src[k][i];
}
} // namespace detail

// Components 0 to k - 1 of the n tuples from `first` of `a`, component j
// into dst[j]: the same values as readComponentRow for each j, in one pass
// over the row for the frame's layouts (1, 3 or 4 components of float or of
// 8-bit codes through `lut`).
inline void readTupleRow(
  vtkDataArray* a, vtkIdType first, int k, int n, const std::array<float, 256>* lut, float* const* dst)
{
  const int nc = a->GetNumberOfComponents();
  const bool u8 = lut && a->GetDataType() == VTK_UNSIGNED_CHAR, f32 = a->GetDataType() == VTK_FLOAT;
  const auto run = [&](auto nck, auto kk) {
    constexpr int NC = decltype(nck)::value, K = decltype(kk)::value;
    if (u8)
      detail::readTuples<NC, K>(static_cast<const unsigned char*>(a->GetVoidPointer(0)) + first * NC, n, dst,
        [lut](unsigned char v) { return (*lut)[v]; });
    else
      detail::readTuples<NC, K>(
        static_cast<const float*>(a->GetVoidPointer(0)) + first * NC, n, dst, [](float v) { return v; });
  };
  using I1 = std::integral_constant<int, 1>;
  using I3 = std::integral_constant<int, 3>;
  using I4 = std::integral_constant<int, 4>;
  if ((u8 || f32) && nc == 1 && k == 1)
    run(I1{}, I1{});
  else if ((u8 || f32) && nc == 3 && k == 3)
    run(I3{}, I3{});
  else if ((u8 || f32) && nc == 4 && k == 3)
    run(I4{}, I3{});
  else
    for (int j = 0; j < k; ++j)
      readComponentRow(a, first, j, n, lut, dst[j]);
}

// Picture rows src[0] to src[comps - 1] into n interleaved float tuples of
// `comps` components: writeComponentRow for each, in one pass for 1 or 3.
inline void writeTupleRow(const float* const* src, int n, int comps, float* dst)
{
  if (comps == 1)
    detail::writeTuples<1>(src, n, dst);
  else if (comps == 3)
    detail::writeTuples<3>(src, n, dst);
  else
    for (int k = 0; k < comps; ++k)
      writeComponentRow(src[k], n, k, comps, dst);
}
} // namespace lenssim
