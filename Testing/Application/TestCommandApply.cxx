// The apply job end to end: files in, file out, as a user runs it.
#include "ColorImage.h"
#include "CommandApply.h"
#include "DisplayGeometry.h"
#include "Distortion.h"
#include "LensGenerator.h"
#include "LensManifest.h"
#include "LensError.h"
#include "TestLenses.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>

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

TEST(CommandApply, ColourFringesThroughAPolycarbonatePrism)
{
  // A lens of 10 prism diopters base out (+x) in polycarbonate, made for
  // R, G, B (make-lens --rgb --material polycarbonate --prism 10,0), applied to
  // a black-white edge at infinity, 1024 px over 20 degrees: the red and blue
  // images of the edge lie 1.014 P / V_d apart (about 10 px), blue deviated
  // more (toward the apex, -x), within 5%.
  test::TempDir dir;
  LensGeneratorOptions o;
  o.preset = LensPreset::SingleVision;
  o.wavelengthsNm = { 610, 550, 465 };
  const LensMaterial m = parseLensMaterial("polycarbonate");
  o.index = m.index;
  o.abbe = m.abbe;
  o.prismD = 10;
  o.prismBaseDeg = 0;
  o.hAnglesDeg = { 0 };
  o.vAnglesDeg = { 0 };
  o.depths = { 0 };
  saveLensModel(generateLens(o), dir.str("prism-lens"));
  PlanarImage c(1024, 32, 3), d(1024, 32, 1);
  const DisplayGeometry g{ 1024, 32, 20.0 };
  // The edge at object tangent 0.1: the prism shows it near the centre.
  for (int r = 0; r < 32; ++r)
    for (int x = 0; x < 1024; ++x)
    {
      for (int ch = 0; ch < 3; ++ch)
        c.at(ch, r, x) = g.xTangent(x) >= 0.1 ? 1.0f : 0.0f;
      d.at(0, r, x) = INFINITY;
    }
  writeColorImage(dir.str("edge.exr"), c);
  writeImageFile(dir.str("edge-depth.exr"), d, { "Z" });
  ApplyRequest r;
  r.lens = dir.str("prism-lens");
  r.color = dir.str("edge.exr");
  r.depth = dir.str("edge-depth.exr");
  r.fovH = 20;
  r.out = dir.str("fringes.exr");
  runApply(r, "test");
  const PlanarImage out = readColorImage(r.out);
  auto crossing = [&](int ch) {
    for (int x = 1; x < out.width; ++x)
      if (out.at(ch, 16, x - 1) < 0.5f && out.at(ch, 16, x) >= 0.5f)
        return x - 1 + (0.5 - out.at(ch, 16, x - 1)) / static_cast<double>(out.at(ch, 16, x) - out.at(ch, 16, x - 1));
    return static_cast<double>(NAN);
  };
  const double expected = 0.01 * 10 * 1.014 / m.abbe / g.pixelTangent();
  EXPECT_NEAR(crossing(0) - crossing(2), expected, 0.05 * expected);
  EXPECT_GT(crossing(0), crossing(2)); // blue deviated more: its edge further toward -x
  std::cout << "fringes: R - B edge separation " << crossing(0) - crossing(2) << " px, 1.014 P / V_d = " << expected
            << " px\n";
}
