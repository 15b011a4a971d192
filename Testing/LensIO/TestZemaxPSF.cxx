#include "LensError.h"
#include "ZemaxPSF.h"

#include <gtest/gtest.h>

#include <sstream>

using namespace lenssim;

namespace
{
// A 4 x 4 listing whose centre (row 3, column 3, 1-based) holds the peak.
std::string listing(const std::string& spacingLine = "Data spacing is 0.500 \xC2\xB5m.")
{
  std::ostringstream s;
  s << "Listing of FFT PSF Data\r\n\r\nFile : C:\\lens.zmx\r\nTitle: test\r\n\r\n"
    << "0.5500 um at 0.0000, 0.0000 (deg).\r\n"
    << spacingLine << "\r\nData area is 2.000 um wide.\r\n"
    << "Pupil grid size: 32 by 32\r\nImage grid size: 4 by 4\r\n"
    << "Center point is: row 3, column 3\r\n"
    << "Values are normalized to peak.\r\n\r\n";
  const double v[4][4] = { { 0, 0, 0, 0 }, { 0, 0.1, 0.2, 0 }, { 0, 0.3, 1.0, 0.4 }, { 0, 0, 0.5, 0 } };
  for (auto& row : v)
  {
    for (double x : row)
      s << "  " << std::scientific << x;
    s << "\r\n";
  }
  return s.str();
}

std::string utf16le(const std::string& s)
{
  std::string out = "\xFF\xFE";
  for (char c : s)
  {
    out.push_back(c);
    out.push_back('\0');
  }
  return out;
}
} // namespace

TEST(ZemaxPSF, ParsesSpacingAndMovesCentreToGeometricCentre)
{
  const std::string text = listing();
  ASSERT_TRUE(looksLikeZemaxListing(text));
  PSFImage p = parseZemaxListing(text, "z.txt");
  ASSERT_TRUE(p.spacingMm);
  EXPECT_NEAR(*p.spacingMm, 0.5e-3, 1e-12);
  // Centre at 0-based (2, 2) in a 4 x 4 grid: padded to 5 x 5 with the peak
  // in the middle.
  EXPECT_EQ(p.width, 5);
  EXPECT_EQ(p.height, 5);
  EXPECT_FLOAT_EQ(p.at(0, 2, 2), 1.0f);
  EXPECT_FLOAT_EQ(p.at(0, 2, 3), 0.4f); // right of the peak stays right
  EXPECT_FLOAT_EQ(p.at(0, 3, 2), 0.5f); // below stays below (top row first)
  EXPECT_FLOAT_EQ(p.at(0, 1, 1), 0.1f);
  EXPECT_FLOAT_EQ(p.at(0, 4, 4), 0.0f);
}

TEST(ZemaxPSF, ReadsUtf16Exports)
{
  const std::string text = utf16le(listing("Data spacing is 0.250 mm."));
  ASSERT_TRUE(looksLikeZemaxListing(text));
  PSFImage p = parseZemaxListing(text, "z.txt");
  EXPECT_NEAR(*p.spacingMm, 0.25, 1e-12);
  EXPECT_FLOAT_EQ(p.at(0, 2, 2), 1.0f);
}

TEST(ZemaxPSF, MalformedListingsAreErrors)
{
  std::string noSpacing = listing("");
  EXPECT_THROW(parseZemaxListing(noSpacing, "z.txt"), LensError);
  std::string shortRows = listing();
  shortRows.resize(shortRows.size() - 30); // cut into the last row
  try
  {
    parseZemaxListing(shortRows, "z.txt");
    FAIL();
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("z.txt"), std::string::npos);
  }
  EXPECT_FALSE(looksLikeZemaxListing("\x89PNG\r\n"));
}
