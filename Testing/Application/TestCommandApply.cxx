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
#include <fstream>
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

namespace
{
// Frames that differ: a moving bar, its depth stepping from near to far.
void writeSequence(const test::TempDir& dir, int frames)
{
  std::filesystem::create_directories(dir.path() / "frames");
  for (int f = 1; f <= frames; ++f)
  {
    PlanarImage c(64, 48, 3), d(64, 48, 1);
    for (int r = 0; r < 48; ++r)
      for (int x = 0; x < 64; ++x)
      {
        const bool bar = x >= 8 * f && x < 8 * f + 6;
        for (int ch = 0; ch < 3; ++ch)
          c.at(ch, r, x) = bar ? 1.0f : 0.1f * ch + 0.02f * (r % 5);
        d.at(0, r, x) = bar ? 0.5f : 1.0f + 0.5f * f;
      }
    char name[64];
    std::snprintf(name, sizeof name, "frames/color_%04d.exr", f);
    writeColorImage(dir.str(name), c);
    std::snprintf(name, sizeof name, "frames/depth_%04d.exr", f);
    writeImageFile(dir.str(name), d, { "Z" });
  }
}

ApplyRequest sequenceRequest(const test::TempDir& dir, const std::string& method, const std::string& lens = "builtin:paper")
{
  ApplyRequest r;
  r.lens = lens;
  r.fovH = 8;
  r.method = method;
  r.color = dir.str("frames/color_%04d.exr");
  r.depth = dir.str("frames/depth_%04d.exr");
  r.out = dir.str("out/blurred_%04d.exr");
  return r;
}
} // namespace

TEST(CommandApply, ASequenceEqualsPerFrameRunsBitwise)
{
  // The progressive lens warps through its deviation first: the sequence
  // makes the warp's plan once and warps into the buffers it keeps, and the
  // engine blurs into outputs the writer hands back (recycle).
  for (const auto& [method, lens] : std::vector<std::pair<std::string, std::string>>{ { "fft", "builtin:paper" },
         { "direct", "builtin:paper" }, { "fft", "builtin:progressive" }, { "adaptive", "builtin:progressive" } })
  {
    test::TempDir dir;
    writeSequence(dir, 4);
    ApplyRequest seq = sequenceRequest(dir, method, lens);
    if (method == "adaptive")
      seq.tolerance = 1e-2;
    const std::string line = runApply(seq, "x");
    EXPECT_NE(line.find("apply: 4 frames (4 blurred)"), std::string::npos) << line;
    for (int f = 1; f <= 4; ++f)
    {
      char name[64];
      ApplyRequest one = seq;
      std::snprintf(name, sizeof name, "frames/color_%04d.exr", f);
      one.color = dir.str(name);
      std::snprintf(name, sizeof name, "frames/depth_%04d.exr", f);
      one.depth = dir.str(name);
      one.out = dir.str("one.exr");
      runApply(one, "x");
      std::snprintf(name, sizeof name, "out/blurred_%04d.exr", f);
      const PlanarImage a = readImageFile(dir.str(name)), b = readImageFile(one.out);
      ASSERT_EQ(a.data.size(), b.data.size());
      if (method != "adaptive")
        EXPECT_TRUE(a.data == b.data) << method << " " << lens << ": frame " << f << " differs from its own run";
      else
      {
        // Adaptive keeps the bases earlier frames made (a frame may take
        // one a lone run would not): each is within T of exact, so within
        // 2 T of each other (colours at most 1 here).
        double worst = 0;
        for (size_t i = 0; i < a.data.size(); ++i)
          worst = std::max(worst, static_cast<double>(std::abs(a.data[i] - b.data[i])));
        EXPECT_LE(worst, 2 * seq.tolerance) << lens << ": frame " << f;
      }
      if (lens == "builtin:progressive" && f == 1)
      {
        // The warp ran: without it the frame differs.
        ApplyRequest flat = one;
        flat.distortion = false;
        flat.out = dir.str("flat.exr");
        runApply(flat, "x");
        EXPECT_FALSE(readImageFile(flat.out).data == b.data) << method << ": the progressive lens did not warp";
      }
    }
  }
}

TEST(CommandApply, AListFileIsTheSameSequence)
{
  test::TempDir dir;
  writeSequence(dir, 2);
  runApply(sequenceRequest(dir, "fft"), "x");
  std::ofstream(dir.str("frames.txt")) << "# colour, depth, output (relative to this file)\n"
                                       << "frames/color_0001.exr, frames/depth_0001.exr, listed/a.exr\n\n"
                                       << "frames/color_0002.exr,frames/depth_0002.exr,listed/b.exr\n";
  ApplyRequest r;
  r.lens = "builtin:paper";
  r.fovH = 8;
  r.method = "fft";
  r.list = dir.str("frames.txt");
  EXPECT_NE(runApply(r, "x").find("apply: 2 frames"), std::string::npos);
  EXPECT_TRUE(readImageFile(dir.str("listed/b.exr")).data == readImageFile(dir.str("out/blurred_0002.exr")).data);
  // As a spreadsheet exports it: a byte order mark, \r\n, a quoted path
  // with a comma in it.
  std::filesystem::copy_file(dir.str("frames/color_0002.exr"), dir.str("frames/two, again.exr"));
  std::ofstream(dir.str("excel.csv")) << "\xEF\xBB\xBF\"frames/two, again.exr\",frames/depth_0002.exr,listed/c.exr\r\n";
  r.list = dir.str("excel.csv");
  EXPECT_NE(runApply(r, "x").find("apply: 1 frames"), std::string::npos);
  EXPECT_TRUE(readImageFile(dir.str("listed/c.exr")).data == readImageFile(dir.str("out/blurred_0002.exr")).data);
  // A list refused: its message ("" where it was accepted).
  auto refusal = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir.str(name)) << text;
    r.list = dir.str(name);
    try
    {
      runApply(r, "x");
    }
    catch (const LensError& e)
    {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string open = refusal("open.txt", "\"frames/color_0001.exr,frames/depth_0001.exr,listed/d.exr\n");
  EXPECT_NE(open.find("open.txt: line 1: the quote opened at column 1 is not closed"), std::string::npos)
    << "an open quote: " << open;
  const std::string bad = refusal("bad.txt", "frames/color_0001.exr,frames/depth_0001.exr\n");
  EXPECT_NE(bad.find("bad.txt: line 1: expected color,depth,out"), std::string::npos)
    << "a line without its output: " << bad;
}

TEST(CommandApply, SkipExistingLeavesFinishedFramesAlone)
{
  test::TempDir dir;
  writeSequence(dir, 3);
  ApplyRequest r = sequenceRequest(dir, "fft");
  r.skipExisting = true;
  runApply(r, "x");
  const auto first = std::filesystem::last_write_time(dir.str("out/blurred_0001.exr"));
  std::filesystem::remove(dir.str("out/blurred_0002.exr"));
  const std::string line = runApply(r, "x");
  EXPECT_NE(line.find("3 frames (1 blurred, 2 already there"), std::string::npos) << line;
  EXPECT_EQ(std::filesystem::last_write_time(dir.str("out/blurred_0001.exr")), first);
  EXPECT_TRUE(std::filesystem::exists(dir.str("out/blurred_0002.exr")));
}

TEST(CommandApply, SequenceErrorsNameTheFrame)
{
  test::TempDir dir;
  writeSequence(dir, 3);
  auto message = [](const ApplyRequest& r) {
    try
    {
      runApply(r, "x");
    }
    catch (const LensError& e)
    {
      return std::string(e.what());
    }
    return std::string();
  };
  ApplyRequest r = sequenceRequest(dir, "fft");
  r.out = dir.str("out.exr");
  EXPECT_NE(message(r).find("needs a frame pattern (%04d) in each of --color, --depth and --out"), std::string::npos);
  r = sequenceRequest(dir, "fft");
  std::filesystem::remove(dir.str("frames/depth_0002.exr"));
  EXPECT_NE(message(r).find("frame 2: " + dir.str("frames/depth_0002.exr") + " does not exist"), std::string::npos);
  writeImageFile(dir.str("frames/depth_0002.exr"), PlanarImage(32, 48, 1), { "Z" });
  writeColorImage(dir.str("frames/color_0002.exr"), PlanarImage(32, 48, 3));
  EXPECT_NE(message(r).find("color_0002.exr: 32 x 48, but the sequence's first frame is 64 x 48"), std::string::npos)
    << message(r);
  r.color = dir.str("frames/colour_%d%d.exr");
  EXPECT_NE(message(r).find("a frame pattern holds one %d or %0Nd"), std::string::npos);
  // %d finds color_1.exr, not color_0001.exr (as FFmpeg): the error says
  // which pattern would find what the folder holds.
  r.color = dir.str("frames/color_%d.exr");
  EXPECT_NE(message(r).find("no file matches the pattern; color_0001.exr and 2 more would match " +
              dir.str("frames/color_%04d.exr")),
    std::string::npos)
    << message(r);
  r.color = dir.str("frames/color_%05d.exr");
  EXPECT_NE(message(r).find("would match " + dir.str("frames/color_%04d.exr")), std::string::npos) << message(r);
  std::filesystem::copy_file(dir.str("frames/color_0001.exr"), dir.str("frames/plain_7.exr"));
  r.color = dir.str("frames/plain_%03d.exr");
  EXPECT_NE(message(r).find("plain_7.exr would match " + dir.str("frames/plain_%d.exr")), std::string::npos)
    << message(r);
}
