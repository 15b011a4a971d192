#include "vtkPictureRows.h"

#include "ColorImage.h"

#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkUnsignedCharArray.h>

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

using namespace lenssim;

namespace
{
// Bitwise equality, so that NaN compares equal to itself.
bool sameBits(float a, float b)
{
  return std::memcmp(&a, &b, sizeof(float)) == 0;
}

// n tuples of nc components, 3 tuples before `first` so that an offset
// start is exercised; floats include the values a depth buffer holds.
template <typename A>
void fill(A* a, int nc, int tuples)
{
  a->SetNumberOfComponents(nc);
  a->SetNumberOfTuples(tuples);
  const float specials[] = { 0.0f, -0.0f, FLT_MAX, std::numeric_limits<float>::infinity(),
    std::numeric_limits<float>::quiet_NaN(), 1e-30f, -2.5f };
  for (int t = 0; t < tuples; ++t)
    for (int k = 0; k < nc; ++k)
    {
      const int i = t * nc + k;
      const double v = (i % 11 == 3) ? specials[(i / 11) % 7] : 0.001 * ((i * 7919) % 1000);
      a->SetComponent(t, k, std::is_same<A, vtkUnsignedCharArray>::value ? (i * 37) % 256 : v);
    }
}
} // namespace

// readTupleRow gives, component by component, what readComponentRow gives
// (which the filters' tests check against GetComponent), for every layout it
// has its own loop for and some it passes on, over lengths that are not
// multiples of a vector.
TEST(vtkPictureRows, TupleRowsReadAsComponentRows)
{
  const std::array<float, 256>* lut = &srgb8ToLinear();
  vtkNew<vtkFloatArray> f;
  vtkNew<vtkUnsignedCharArray> u;
  vtkNew<vtkDoubleArray> d;
  for (int nc = 1; nc <= 4; ++nc)
    for (int k = 1; k <= nc; ++k)
      for (int n : { 1, 2, 7, 15, 16, 17, 33, 100 })
        for (vtkDataArray* a : { static_cast<vtkDataArray*>(f), static_cast<vtkDataArray*>(u),
               static_cast<vtkDataArray*>(d) })
          for (const std::array<float, 256>* table : { lut, static_cast<const std::array<float, 256>*>(nullptr) })
          {
            const int tuples = n + 3;
            if (a == f)
              fill(f.GetPointer(), nc, tuples);
            else if (a == u)
              fill(u.GetPointer(), nc, tuples);
            else
              fill(d.GetPointer(), nc, tuples);
            std::vector<std::vector<float>> got(k, std::vector<float>(n, -7.0f)), want = got;
            std::vector<float*> rows;
            for (auto& g : got)
              rows.push_back(g.data());
            readTupleRow(a, 3, k, n, table, rows.data());
            for (int j = 0; j < k; ++j)
            {
              readComponentRow(a, 3, j, n, table, want[j].data());
              for (int i = 0; i < n; ++i)
                ASSERT_TRUE(sameBits(got[j][i], want[j][i]))
                  << a->GetClassName() << " nc " << nc << " k " << k << " n " << n << " component " << j << " tuple "
                  << i << ": " << got[j][i] << " vs " << want[j][i];
            }
          }
}

TEST(vtkPictureRows, TupleRowsWriteAsComponentRows)
{
  for (int comps = 1; comps <= 4; ++comps)
    for (int n : { 1, 2, 7, 15, 16, 17, 33, 100 })
    {
      std::vector<std::vector<float>> src(comps, std::vector<float>(n));
      for (int k = 0; k < comps; ++k)
        for (int i = 0; i < n; ++i)
          src[k][i] = i % 9 == 4 ? std::numeric_limits<float>::quiet_NaN() : 0.25f * i - k;
      std::vector<const float*> rows;
      for (auto& s : src)
        rows.push_back(s.data());
      // One tuple of guard after the row: neither way writes past it.
      std::vector<float> got(static_cast<size_t>(n + 1) * comps, -9.0f), want = got;
      writeTupleRow(rows.data(), n, comps, got.data());
      for (int k = 0; k < comps; ++k)
        writeComponentRow(src[k].data(), n, k, comps, want.data());
      for (size_t i = 0; i < got.size(); ++i)
        ASSERT_TRUE(sameBits(got[i], want[i])) << "comps " << comps << " n " << n << " sample " << i;
    }
}
