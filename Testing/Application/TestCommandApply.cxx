// The apply job end to end: files in, file out, as a user runs it.
#include "ColorImage.h"
#include "CommandApply.h"
#include "LensError.h"
#include "TestLenses.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

using namespace lenssim;

namespace
{
// A fine checker of black and white columns, far away (5 m) through the
// paper lens at a narrow field, where the blur spans many columns.
struct Inputs
{
  test::TempDir dir;
  std::string color, depth;
  Inputs(bool eightBit, bool alpha = false)
  {
    PlanarImage c(64, 48, alpha ? 4 : 3), d(64, 48, 1);
    for (int r = 0; r < 48; ++r)
      for (int x = 0; x < 64; ++x)
      {
        for (int ch = 0; ch < 3; ++ch)
          c.at(ch, r, x) = (x % 2) ? 1.0f : 0.0f;
        if (alpha)
          c.at(3, r, x) = 0.25f;
        d.at(0, r, x) = 5.0f;
      }
    color = dir.str(eightBit ? "checker.png" : "checker.exr");
    depth = dir.str("depth.exr");
    if (eightBit)
      writeImageFile(color, c, {}); // raw 0 and 255: the same in sRGB and linear
    else
      writeColorImage(color, c);
    writeImageFile(depth, d, { "Z" });
  }
};

ApplyRequest request(const Inputs& in, const std::string& out)
{
  ApplyRequest r;
  r.lens = "builtin:paper";
  r.color = in.color;
  r.depth = in.depth;
  r.fovH = 5;
  r.out = out;
  return r;
}
} // namespace

TEST(CommandApply, SRGBInputsAreBlurredInLinearLight)
{
  Inputs in(true);
  const std::string out = in.dir.str("blurred.png");
  const std::string summary = runApply(request(in, out), "lenssim apply ...");
  EXPECT_NE(summary.find("sRGB input decoded to linear light"), std::string::npos) << summary;
  ImageFileInfo info;
  PlanarImage o = readImageFile(out, &info);
  EXPECT_EQ(info.bitsPerSample, 8);
  // Half the light: linear 0.5 is sRGB 188/255 (blurring the encoded values
  // would give 128).
  EXPECT_NEAR(o.at(0, 24, 32) * 255, 188, 1.5);
}

TEST(CommandApply, FloatInputsAreLinearAndOutputCarriesMetadata)
{
  Inputs in(false);
  const std::string out = in.dir.str("blurred.exr");
  runApply(request(in, out), "lenssim apply --the command line");
  PlanarImage o = readImageFile(out);
  EXPECT_NEAR(o.at(1, 24, 32), 0.5, 0.01);
  auto file = OIIO::ImageInput::open(out);
  ASSERT_TRUE(file);
  EXPECT_NE(file->spec().get_string_attribute("Software").find("lenssim"), std::string::npos);
  EXPECT_EQ(file->spec().get_string_attribute("lenssim:command_line"), "lenssim apply --the command line");
}

TEST(CommandApply, AlphaIsIgnoredAndSaid)
{
  Inputs in(false, true);
  const std::string out = in.dir.str("blurred.tif");
  const std::string summary = runApply(request(in, out), "x");
  EXPECT_NE(summary.find("alpha channel ignored"), std::string::npos);
  EXPECT_EQ(readImageFile(out).channels, 3);
}

TEST(CommandApply, NeverOverwritesAnInputAndLeavesNoPartialOutput)
{
  Inputs in(false);
  ApplyRequest r = request(in, in.color);
  EXPECT_THROW(runApply(r, "x"), LensError);
  // A failing job (bad depth) leaves no output behind.
  PlanarImage d(64, 48, 1);
  std::fill(d.data.begin(), d.data.end(), -1.0f);
  writeImageFile(in.depth, d, { "Z" });
  r.out = in.dir.str("never.exr");
  EXPECT_THROW(runApply(r, "x"), LensError);
  EXPECT_FALSE(std::filesystem::exists(r.out));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(in.dir.path()), {}), 2);
}

TEST(CommandApply, ZDepthIsConvertedToDistance)
{
  Inputs in(false);
  ApplyRequest r = request(in, in.dir.str("z.exr"));
  r.depthKind = "z";
  r.fovH = 60;
  EXPECT_NO_THROW(runApply(r, "x"));
  // A bad z map is refused before conversion, naming the file and the pixel.
  PlanarImage bad(64, 48, 1);
  std::fill(bad.data.begin(), bad.data.end(), 2.0f);
  bad.at(0, 5, 7) = NAN;
  writeImageFile(in.depth, bad, { "Z" });
  r.depth = in.depth;
  r.out = in.dir.str("never-z.exr");
  try
  {
    runApply(r, "x");
    ADD_FAILURE() << "a NaN z depth was accepted";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find(in.depth), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("row 5, col 7"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(r.out));
}
