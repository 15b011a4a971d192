// The invariant reference convolution against the sum that defines it.
#include "InvariantConvolution.h"

#include "LensError.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <random>

using namespace lenssim;

TEST(InvariantConvolution, EqualsTheDefiningSum)
{
  const PSFImage psf = test::gaussianPSF(7, 5, 1.3, 0.9, 0.6, -0.4);
  PlanarImage in(23, 17, 2);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0, 1);
  for (float& v : in.data)
    v = u(rng);
  const InvariantConvolution conv(23, 17, psf.data.data(), 7, 5);
  const PlanarImage out = conv.apply(in);
  for (int ch = 0; ch < 2; ++ch)
    for (int r = 0; r < 17; ++r)
      for (int c = 0; c < 23; ++c)
      {
        double want = 0;
        for (int i = 0; i < 5; ++i)
          for (int j = 0; j < 7; ++j)
          {
            const int sr = r - (i - 2), sc = c - (j - 3); // zero outside the frame
            if (sr >= 0 && sr < 17 && sc >= 0 && sc < 23)
              want += psf.at(0, i, j) * in.at(ch, sr, sc);
          }
        EXPECT_NEAR(out.at(ch, r, c), want, 2e-5) << ch << "," << r << "," << c;
      }
  EXPECT_GE(conv.transformSide(), 23 + 7);
  EXPECT_THROW(InvariantConvolution(10, 10, psf.data.data(), 6, 5), LensError);
}
