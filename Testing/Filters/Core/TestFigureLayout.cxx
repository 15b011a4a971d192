// Figure layouts: the parts of a figure never cover each other and stay
// inside it, whatever the sizes.
#include "FigureLayout.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lenssim;

TEST(FigureLayout, TheLegendStripNeverCoversTheDepthBands)
{
  for (int vw : { 160, 256, 480, 640, 1152, 1920 })
    for (int vh : { 120, 256, 320, 480, 1080 })
      for (int iw : { 64, 256, 768, 1024 })
        for (int ih : { 48, 256, 768 })
          for (int entries : { 1, 3, 8 })
          {
            SCOPED_TRACE(std::to_string(vw) + "x" + std::to_string(vh) + " " + std::to_string(iw) + "x" +
              std::to_string(ih) + " " + std::to_string(entries));
            const BandsLayout L = bandsLayout(vw, vh, iw, ih, entries);
            const PixelBox view{ 0, 0, vw, vh };
            EXPECT_FALSE(L.image.empty());
            EXPECT_FALSE(L.legend.empty());
            EXPECT_FALSE(L.image.overlaps(L.legend));
            EXPECT_TRUE(L.image.inside(view));
            EXPECT_TRUE(L.legend.inside(view));
            EXPECT_GE(L.image.y0, 22); // below the title line
            // The picture keeps its aspect ratio (to a pixel).
            EXPECT_NEAR(L.image.width() * double(ih) / iw, L.image.height(), 1.0 + double(ih) / iw);
          }
}

TEST(FigureLayout, PSFSlicesPartsStayApart)
{
  for (int n : { 1, 3, 9, 15 })
    for (int nd : { 1, 3, 7, 12 })
      for (int psf : { 3, 11, 31, 81 })
      {
        SCOPED_TRACE(std::to_string(n) + " " + std::to_string(nd) + " " + std::to_string(psf));
        const PsfSlicesLayout L = psfSlicesLayout(n, n, nd, psf, psf, std::min(psf, 13));
        const PixelBox canvas{ 0, 0, L.width, L.height };
        std::vector<PixelBox> parts{ L.mosaic, L.magnified, L.info };
        for (const PixelBox& t : L.thumbs)
          parts.push_back(t);
        for (size_t i = 0; i < parts.size(); ++i)
        {
          EXPECT_TRUE(parts[i].inside(canvas)) << i;
          for (size_t j = i + 1; j < parts.size(); ++j)
            EXPECT_FALSE(parts[i].overlaps(parts[j])) << i << " " << j;
        }
        ASSERT_EQ(L.columnX.size(), size_t(n));
        for (int h = 1; h < n; ++h)
          EXPECT_EQ(L.columnX[h] - L.columnX[h - 1], L.cell);
        // Highest vertical angle on top.
        if (n > 1)
          EXPECT_LT(L.rowY.back(), L.rowY.front());
      }
}
