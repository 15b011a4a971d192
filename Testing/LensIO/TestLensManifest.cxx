#include "ImageFile.h"
#include "LensError.h"
#include "LensManifest.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace lenssim;
namespace fs = std::filesystem;

namespace
{
Json validManifest()
{
  return Json::parse(R"({
    "format": "lenssim-psf-grid", "version": 1, "name": "two",
    "horizontal_angles_deg": [-10, 10], "vertical_angles_deg": [0],
    "depth_axis": "distance_m", "depths": [2.0], "psf_pitch_arcmin": 0.5,
    "psfs": [ {"h": 0, "v": 0, "d": 0, "file": "a.exr"},
              {"h": 1, "v": 0, "d": 0, "file": "b.exr"} ] })");
}

std::string errorOf(const Json& j)
{
  try
  {
    parseLensManifest(j.dump(), "m/lens.json");
  }
  catch (const LensError& e)
  {
    return e.what();
  }
  return "(no error)";
}

void writeManifest(const fs::path& dir, const Json& j)
{
  std::ofstream(dir / "lens.json") << j.dump(2);
}

void writePSF(const fs::path& path, const PlanarImage& img)
{
  writeImageFile(path.string(), img, img.channels == 3 ? std::vector<std::string>{ "R", "G", "B" }
                                                         : std::vector<std::string>{ "Y" });
}
} // namespace

TEST(LensManifest, ParsesAValidManifest)
{
  std::vector<std::string> warnings;
  Json j = validManifest();
  j["description"] = "d";
  j["wavelengths_nm"] = { 550 };
  j["pupil_mm"] = 4;
  j["provenance"] = { { "tool", "x" } };
  LensModel m = parseLensManifest(j.dump(), "lens.json", &warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(m.name, "two");
  EXPECT_EQ(m.description, "d");
  EXPECT_EQ(m.hAnglesDeg, (std::vector<double>{ -10, 10 }));
  EXPECT_EQ(m.depthAxis, DepthAxis::DistanceM);
  EXPECT_DOUBLE_EQ(*m.psfPitchArcmin, 0.5);
  EXPECT_EQ(m.files[m.nodeIndex(1, 0, 0)], "b.exr");
  EXPECT_DOUBLE_EQ(*m.pupilMm, 4.0);
  EXPECT_EQ(m.provenance["tool"], "x");
}

// Every validation error: the mutation, and words the message must hold
// besides the manifest's name.
Json validDeviation()
{
  Json d = Json::object();
  d["file"] = "deviation.exr";
  d["unit"] = "tangent";
  d["lever_mm"] = 25.5;
  d["fitting_cross_y_mm"] = 4;
  d["horizontal_angles_deg"] = { -10, 0, 10 };
  d["vertical_angles_deg"] = { -5, 5 };
  d["wavelengths_nm"] = { 550 };
  return d;
}

struct BadCase
{
  const char* what;
  std::function<void(Json&)> mutate;
  std::vector<std::string> expect;
};

TEST(LensManifest, EveryValidationErrorNamesFileAndField)
{
  const std::vector<BadCase> cases = {
    { "format missing", [](Json& j) { j.erase("format"); }, { "'format'", "missing" } },
    { "format wrong", [](Json& j) { j["format"] = "psf"; }, { "'format'", "lenssim-psf-grid" } },
    { "format not string", [](Json& j) { j["format"] = 3; }, { "'format'", "string" } },
    { "version 3", [](Json& j) { j["version"] = 3; }, { "'version'", "unsupported version 3", "versions 1 to 2" } },
    { "version 0", [](Json& j) { j["version"] = 0; }, { "'version'", "unsupported version 0" } },
    { "version 2 without deviation", [](Json& j) { j["version"] = 2; }, { "'deviation'", "required in version 2" } },
    { "deviation in version 1", [](Json& j) { j["deviation"] = validDeviation(); }, { "'deviation'", "needs version 2" } },
    { "deviation not object", [](Json& j) { j["version"] = 2; j["deviation"] = 3; }, { "'deviation'", "object" } },
    { "deviation unit", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"]["unit"] = "deg"; }, { "'deviation.unit'", "tangent" } },
    { "deviation no file", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"].erase("file"); }, { "'deviation.file'", "missing" } },
    { "deviation lever", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"]["lever_mm"] = 0; }, { "'deviation.lever_mm'", "positive" } },
    { "deviation one angle", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"]["vertical_angles_deg"] = { 0 }; }, { "'deviation.vertical_angles_deg'", "at least 2" } },
    { "deviation uneven", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"]["horizontal_angles_deg"] = { -10, 0, 15 }; }, { "'deviation.horizontal_angles_deg'", "evenly spaced" } },
    { "deviation 90", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"]["horizontal_angles_deg"] = { 0, 90 }; }, { "'deviation.horizontal_angles_deg'", "-90 and 90" } },
    { "deviation no wavelengths", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"]["wavelengths_nm"] = Json::array(); }, { "'deviation.wavelengths_nm'", "1 to 16" } },
    { "deviation unknown key", [](Json& j) { j["version"] = 2; j["deviation"] = validDeviation(); j["deviation"]["gain"] = 1; }, { "'deviation.gain'", "unknown" } },
    { "version string", [](Json& j) { j["version"] = "1"; }, { "'version'", "integer" } },
    { "name missing", [](Json& j) { j.erase("name"); }, { "'name'", "missing" } },
    { "description number", [](Json& j) { j["description"] = 5; }, { "'description'", "string" } },
    { "h axis missing", [](Json& j) { j.erase("horizontal_angles_deg"); }, { "'horizontal_angles_deg'", "missing" } },
    { "h axis not array", [](Json& j) { j["horizontal_angles_deg"] = 3; }, { "'horizontal_angles_deg'", "array" } },
    { "h axis empty", [](Json& j) { j["horizontal_angles_deg"] = Json::array(); }, { "'horizontal_angles_deg'", "empty" } },
    { "h axis decreasing", [](Json& j) { j["horizontal_angles_deg"] = { 10, -10 }; }, { "'horizontal_angles_deg'", "strictly increasing", "element 1" } },
    { "h axis repeated", [](Json& j) { j["horizontal_angles_deg"] = { 10, 10 }; }, { "strictly increasing" } },
    { "h axis text", [](Json& j) { j["horizontal_angles_deg"] = { 0, "x" }; }, { "'horizontal_angles_deg'", "element 1", "number" } },
    { "v angle 90", [](Json& j) { j["vertical_angles_deg"] = { 90 }; }, { "'vertical_angles_deg'", "-90 and 90" } },
    { "depth axis unknown", [](Json& j) { j["depth_axis"] = "metres"; }, { "'depth_axis'", "distance_m", "vergence_D" } },
    { "depths missing", [](Json& j) { j.erase("depths"); }, { "'depths'", "missing" } },
    { "distance zero", [](Json& j) { j["depths"] = { 0.0 }; }, { "'depths'", "positive" } },
    { "vergence negative", [](Json& j) { j["depth_axis"] = "vergence_D"; j["depths"] = { -1.0 }; }, { "'depths'", ">= 0" } },
    { "pitch negative", [](Json& j) { j["psf_pitch_arcmin"] = -1; }, { "'psf_pitch_arcmin'", "positive" } },
    { "pitch text", [](Json& j) { j["psf_pitch_arcmin"] = "half"; }, { "'psf_pitch_arcmin'", "number" } },
    { "no sampling", [](Json& j) { j.erase("psf_pitch_arcmin"); }, { "'psf_pitch_arcmin'", "missing" } },
    { "pitch and extent", [](Json& j) { j["psf_extent_mm"] = 1; j["projection_distance_mm"] = 1000; }, { "not both" } },
    { "extent alone", [](Json& j) { j.erase("psf_pitch_arcmin"); j["psf_extent_mm"] = 1; }, { "'projection_distance_mm'", "missing" } },
    { "psfs missing", [](Json& j) { j.erase("psfs"); }, { "'psfs'", "missing" } },
    { "psfs object", [](Json& j) { j["psfs"] = Json::object(); }, { "'psfs'", "array" } },
    { "node not object", [](Json& j) { j["psfs"][0] = 3; }, { "'psfs[0]'", "object" } },
    { "node index missing", [](Json& j) { j["psfs"][1].erase("v"); }, { "'psfs[1].v'", "missing" } },
    { "node index out of range", [](Json& j) { j["psfs"][1]["h"] = 2; }, { "'psfs[1].h'", "0 to 1", "found 2" } },
    { "node index negative", [](Json& j) { j["psfs"][1]["d"] = -1; }, { "'psfs[1].d'" } },
    { "node index fractional", [](Json& j) { j["psfs"][1]["h"] = 0.5; }, { "'psfs[1].h'", "integer" } },
    { "duplicate node", [](Json& j) { j["psfs"][1]["h"] = 0; }, { "'psfs[1]'", "duplicate node h=0 v=0 d=0", "a.exr" } },
    { "missing node", [](Json& j) { j["psfs"].erase(1); }, { "'psfs'", "no PSF for node h=1 v=0 d=0" } },
    { "file missing", [](Json& j) { j["psfs"][0].erase("file"); }, { "'psfs[0].file'" } },
    { "file empty", [](Json& j) { j["psfs"][0]["file"] = ""; }, { "'psfs[0].file'", "empty" } },
    { "huge grid", [](Json& j) { std::vector<double> a(2000); for (size_t i = 0; i < a.size(); ++i) a[i] = -80 + 0.08 * i; j["horizontal_angles_deg"] = a; j["vertical_angles_deg"] = a; }, { "'psfs'", "4000000 nodes", "limit" } },
    { "wavelengths bad", [](Json& j) { j["wavelengths_nm"] = { 550, -1 }; }, { "'wavelengths_nm'", "positive" } },
    { "wavelengths not array", [](Json& j) { j["wavelengths_nm"] = 550; }, { "'wavelengths_nm'", "array" } },
    { "pupil zero", [](Json& j) { j["pupil_mm"] = 0; }, { "'pupil_mm'", "positive" } },
    { "provenance not object", [](Json& j) { j["provenance"] = "me"; }, { "'provenance'", "object" } },
    { "node extent without distance", [](Json& j) { j["psfs"][0]["psf_extent_mm"] = 1; }, { "'psfs[0].psf_extent_mm'", "projection_distance_mm" } },
  };
  for (const auto& c : cases)
  {
    Json j = validManifest();
    c.mutate(j);
    const std::string msg = errorOf(j);
    EXPECT_NE(msg.find("m/lens.json"), std::string::npos) << c.what << ": " << msg;
    for (const auto& word : c.expect)
    {
      EXPECT_NE(msg.find(word), std::string::npos) << c.what << ": expected '" << word << "' in: " << msg;
    }
  }
}

TEST(LensManifest, SyntaxErrorsGiveLineAndColumn)
{
  try
  {
    parseLensManifest("{\n  \"format\": \"lenssim-psf-grid\",\n  \"version\": 1,,\n}", "x/lens.json");
    FAIL();
  }
  catch (const LensError& e)
  {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("x/lens.json: not valid JSON at line 3"), std::string::npos) << msg;
  }
  EXPECT_THROW(parseLensManifest("[1, 2]", "x"), LensError);
  EXPECT_THROW(parseLensManifest("", "x"), LensError);
}

TEST(LensManifest, UnknownKeysWarnAndAreKept)
{
  Json j = validManifest();
  j["designer_notes"] = { { "a", 1 } };
  j["zz"] = 3;
  std::vector<std::string> warnings;
  LensModel m = parseLensManifest(j.dump(), "lens.json", &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("'designer_notes', 'zz'"), std::string::npos) << warnings[0];
  EXPECT_EQ(m.unknownKeys["zz"], 3);
  const Json out = lensManifestJson(m);
  EXPECT_EQ(out["designer_notes"]["a"], 1);
  EXPECT_EQ(out["zz"], 3);
}

TEST(LensManifest, SaveLoadRoundTripIsExact)
{
  test::TempDir dir;
  LensModel m = test::gaussianLens(3, 2, 2, 11, 3, DepthAxis::VergenceD);
  m.psfs[4] = test::gaussianPSF(8, 6, 1.3, 0.9, 0.2, 0.1, 1); // even, not square, 1 channel
  checkAndNormalisePSF(m.psfs[4], "x");
  m.wavelengthsNm = std::vector<double>{ 610, 550, 465 };
  m.pupilMm = 4.0;
  m.provenance = Json::parse(R"({"generator": "test", "seed": 7})");
  m.unknownKeys = Json::parse(R"({"future_key": [1, 2, 3]})");
  m.hAnglesDeg[1] = 0.1234567890123456789; // full double precision survives
  saveLensModel(m, dir.str("lens"));
  std::vector<std::string> warnings;
  LensModel back = loadLensModel(dir.str("lens"), &warnings);
  EXPECT_EQ(warnings.size(), 1u); // the unknown key, named
  EXPECT_EQ(back.name, m.name);
  EXPECT_EQ(back.description, m.description);
  EXPECT_EQ(back.hAnglesDeg, m.hAnglesDeg);
  EXPECT_EQ(back.vAnglesDeg, m.vAnglesDeg);
  EXPECT_EQ(back.depths, m.depths);
  EXPECT_EQ(back.depthAxis, m.depthAxis);
  EXPECT_EQ(*back.psfPitchArcmin, *m.psfPitchArcmin);
  EXPECT_EQ(*back.wavelengthsNm, *m.wavelengthsNm);
  EXPECT_EQ(*back.pupilMm, *m.pupilMm);
  EXPECT_EQ(back.provenance, m.provenance);
  EXPECT_EQ(back.unknownKeys, m.unknownKeys);
  ASSERT_EQ(back.psfs.size(), m.psfs.size());
  for (size_t n = 0; n < m.psfs.size(); ++n)
  {
    ASSERT_EQ(back.psfs[n].width, m.psfs[n].width);
    ASSERT_EQ(back.psfs[n].height, m.psfs[n].height);
    ASSERT_EQ(back.psfs[n].channels, m.psfs[n].channels);
    for (size_t i = 0; i < m.psfs[n].data.size(); ++i)
    {
      const double a = m.psfs[n].data[i], b = back.psfs[n].data[i];
      EXPECT_LE(std::abs(a - b), 1e-7 * std::abs(a)) << "node " << n << " sample " << i;
    }
  }
  // Saving over an existing model replaces it whole; nothing else is left.
  saveLensModel(back, dir.str("lens"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(LensManifest, DeviationMapMakesVersion2AndRoundTrips)
{
  test::TempDir dir;
  LensModel m = test::gaussianLens(2, 2, 1, 9, 1, DepthAxis::VergenceD);
  saveLensModel(m, dir.str("v1"));
  EXPECT_EQ(Json::parse(std::ifstream(dir.str("v1/lens.json")))["version"], 1); // no map: still version 1
  EXPECT_FALSE(fs::exists(dir.str("v1/deviation.exr")));
  EXPECT_FALSE(loadLensModel(dir.str("v1")).deviation);
  DeviationMap d;
  d.leverMm = 26;
  d.fittingCrossYMm = 4;
  d.hAnglesDeg = { -20, -10, 0, 10, 20 };
  d.vAnglesDeg = { -15, 0, 15 };
  d.wavelengthsNm = { 610, 465 };
  d.data = PlanarImage(5, 3, 4);
  for (size_t i = 0; i < d.data.data.size(); ++i)
    d.data.data[i] = 1e-3f * static_cast<float>(i) - 0.02f;
  m.deviation = d;
  saveLensModel(m, dir.str("v2"));
  const Json j = Json::parse(std::ifstream(dir.str("v2/lens.json")));
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["deviation"]["unit"], "tangent");
  const LensModel back = loadLensModel(dir.str("v2"));
  ASSERT_TRUE(back.deviation);
  EXPECT_EQ(back.deviation->leverMm, 26);
  EXPECT_EQ(back.deviation->fittingCrossYMm, 4);
  EXPECT_EQ(back.deviation->hAnglesDeg, d.hAnglesDeg);
  EXPECT_EQ(back.deviation->vAnglesDeg, d.vAnglesDeg);
  EXPECT_EQ(back.deviation->wavelengthsNm, d.wavelengthsNm);
  EXPECT_EQ(back.deviation->data.data, d.data.data); // float32 EXR, lossless
  // Node (h, v) = (0, 2) is the top-left sample of the picture.
  EXPECT_EQ(back.deviation->at(0, 0, 0, 2), d.data.at(0, 0, 0));
  // A map whose picture disagrees with its axes, or holds a NaN, is refused
  // naming the file and the field.
  m.deviation->data = PlanarImage(4, 3, 4);
  saveLensModel(m, dir.str("bad"));
  try
  {
    loadLensModel(dir.str("bad"));
    ADD_FAILURE() << "a 4 x 3 map for 5 x 3 directions was accepted";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("deviation map (deviation.exr)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("horizontal_angles_deg"), std::string::npos) << e.what();
  }
  m.deviation->data = PlanarImage(5, 3, 4);
  m.deviation->data.data[7] = NAN;
  saveLensModel(m, dir.str("nan"));
  try
  {
    loadLensModel(dir.str("nan"));
    ADD_FAILURE() << "a NaN deviation was accepted";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("row 1, column 2, channel 0"), std::string::npos) << e.what();
  }
}

TEST(LensManifest, LoadNormalisesAndReadsIntegerImagesAsLinear)
{
  test::TempDir dir;
  Json j = validManifest();
  j["psfs"][0]["file"] = "a.png";
  writeManifest(dir.path(), j);
  PlanarImage a(3, 3, 1);
  a.at(0, 1, 1) = 1.0f;       // 255
  a.at(0, 1, 2) = 0.5019608f; // 128: linear, not sRGB-decoded
  writePSF(dir.path() / "a.png", a);
  PlanarImage b(5, 5, 3);
  for (auto& x : b.data)
    x = 2.0f;
  writePSF(dir.path() / "b.exr", b);
  LensModel m = loadLensModel(dir.str());
  EXPECT_NEAR(m.psfs[0].at(0, 1, 2) / m.psfs[0].at(0, 1, 1), 128.0 / 255.0, 1e-6);
  EXPECT_NEAR(m.psfs[0].at(0, 1, 1), 255.0 / (255.0 + 128.0), 1e-6);
  EXPECT_EQ(m.psfs[1].channels, 3);
  EXPECT_NEAR(m.psfs[1].at(2, 0, 0), 1.0 / 25.0, 1e-7);
  EXPECT_EQ(m.channels(), 3);
}

TEST(LensManifest, FileErrorsNameTheNodeAndFile)
{
  test::TempDir dir;
  Json j = validManifest();
  writeManifest(dir.path(), j);
  PlanarImage ok(3, 3, 1);
  ok.at(0, 1, 1) = 1.0f;
  writePSF(dir.path() / "a.exr", ok);
  auto expectError = [&](const std::vector<std::string>& words) {
    try
    {
      loadLensModel(dir.str());
      ADD_FAILURE() << "no error";
    }
    catch (const LensError& e)
    {
      for (const auto& w : words)
        EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << "'" << w << "' in: " << e.what();
    }
  };
  expectError({ "lens.json", "node h=1 v=0 d=0 (b.exr)", "not found" });

  PlanarImage nan = ok;
  nan.at(0, 0, 0) = std::nanf("");
  writePSF(dir.path() / "b.exr", nan);
  expectError({ "node h=1 v=0 d=0 (b.exr)", "field 'file'", "not finite" });

  PlanarImage four(3, 3, 4);
  four.data.assign(four.data.size(), 1.0f);
  writePSF(dir.path() / "b.exr", four);
  expectError({ "node h=1 v=0 d=0 (b.exr)", "4 channels" });

  PlanarImage neg = ok;
  neg.at(0, 0, 0) = -0.5f;
  writePSF(dir.path() / "b.exr", neg);
  expectError({ "node h=1 v=0 d=0 (b.exr)", "negative" });

  std::ofstream(dir.path() / "b.exr") << "garbage";
  expectError({ "node h=1 v=0 d=0 (b.exr)" });

  j["psfs"][1]["file"] = "../outside.exr";
  writeManifest(dir.path(), j);
  expectError({ "node h=1 v=0 d=0", "leaves the model's folder" });

  j["psfs"][1]["file"] = "/etc/passwd";
  writeManifest(dir.path(), j);
  expectError({ "absolute" });

  test::TempDir other;
  writePSF(other.path() / "x.exr", ok);
  fs::create_symlink(other.path() / "x.exr", dir.path() / "link.exr");
  j["psfs"][1]["file"] = "link.exr";
  writeManifest(dir.path(), j);
  expectError({ "symbolic link" });

  EXPECT_THROW(loadLensModel(dir.str("no-such-folder")), LensError);
}

// A symbolic link below the model's folder is followed: one that stays
// inside (a file, or a folder of files) loads, one to a folder outside does
// not, whatever the file beyond it.
TEST(LensManifest, LinksBelowTheFolderAreFollowedAndMayNotLeaveIt)
{
  test::TempDir dir, other;
  PlanarImage ok(3, 3, 1);
  ok.at(0, 1, 1) = 1.0f;
  fs::create_directories(dir.path() / "psfs");
  writePSF(dir.path() / "psfs" / "a.exr", ok);
  writePSF(dir.path() / "b.exr", ok);
  fs::create_symlink(dir.path() / "psfs", dir.path() / "inner");
  fs::create_symlink(dir.path() / "b.exr", dir.path() / "inner-b.exr");
  Json j = validManifest();
  j["psfs"][0]["file"] = "inner/a.exr";
  j["psfs"][1]["file"] = "./inner-b.exr";
  writeManifest(dir.path(), j);
  EXPECT_EQ(loadLensModel(dir.str()).psfs.size(), 2u);

  writePSF(other.path() / "b.exr", ok);
  fs::create_symlink(other.path(), dir.path() / "outer");
  j["psfs"][1]["file"] = "outer/b.exr";
  writeManifest(dir.path(), j);
  try
  {
    loadLensModel(dir.str());
    ADD_FAILURE() << "a file through a link to a folder outside loaded";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find("symbolic link"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outer/b.exr"), std::string::npos) << e.what();
  }
}

// The nodes' files are read on several threads; of several bad nodes the
// first in the manifest's order is the one reported, every time.
TEST(LensManifest, TheFirstBadNodeIsReportedWhateverTheThreads)
{
  test::TempDir dir;
  Json j = validManifest();
  j["horizontal_angles_deg"] = Json::array();
  j["psfs"] = Json::array();
  PlanarImage ok(3, 3, 1);
  ok.at(0, 1, 1) = 1.0f;
  for (int h = 0; h < 64; ++h)
  {
    j["horizontal_angles_deg"].push_back(-32 + h);
    const std::string file = "n" + std::to_string(h) + ".exr";
    j["psfs"].push_back({ { "h", h }, { "v", 0 }, { "d", 0 }, { "file", file } });
    if (h != 20 && h != 41)
      writePSF(dir.path() / file, ok);
  }
  writeManifest(dir.path(), j);
  for (int run = 0; run < 20; ++run)
  {
    try
    {
      loadLensModel(dir.str());
      ADD_FAILURE() << "missing nodes loaded";
    }
    catch (const LensError& e)
    {
      ASSERT_NE(std::string(e.what()).find("(n20.exr)"), std::string::npos) << e.what();
    }
  }
  writePSF(dir.path() / "n20.exr", ok);
  writePSF(dir.path() / "n41.exr", ok);
  const LensModel m = loadLensModel(dir.str());
  ASSERT_EQ(m.psfs.size(), 64u);
  for (const auto& psf : m.psfs)
    EXPECT_EQ(psf.width, 3);
}

TEST(LensManifest, ExtentAndProjectionDistanceGivePerNodePitch)
{
  test::TempDir dir;
  Json j = validManifest();
  j.erase("psf_pitch_arcmin");
  j["psf_extent_mm"] = 1.0;
  j["projection_distance_mm"] = 500.0;
  writeManifest(dir.path(), j);
  PlanarImage a(5, 5, 1), b(10, 10, 1);
  a.at(0, 2, 2) = 1.0f;
  b.data.assign(b.data.size(), 1.0f);
  writePSF(dir.path() / "a.exr", a);
  writePSF(dir.path() / "b.exr", b);
  LensModel m = loadLensModel(dir.str("lens.json"));
  EXPECT_NEAR(m.samplePitchRad(0), 1.0 / 500.0 / 5.0, 1e-15);
  EXPECT_NEAR(m.samplePitchRad(1), 1.0 / 500.0 / 10.0, 1e-15);
}

TEST(LensManifest, ZemaxListingNodeKeepsItsSpacingThroughSave)
{
  test::TempDir dir;
  Json j = validManifest();
  j.erase("psf_pitch_arcmin");
  j["projection_distance_mm"] = 20.0;
  j["psfs"][1]["file"] = "b.txt";
  j["psfs"][0]["psf_extent_mm"] = 0.003;
  writeManifest(dir.path(), j);
  PlanarImage a(3, 3, 1);
  a.at(0, 1, 1) = 1.0f;
  writePSF(dir.path() / "a.exr", a);
  std::ofstream(dir.path() / "b.txt") << "Listing of FFT PSF Data\nData spacing is 2.000 um.\n"
                                         "Image grid size: 3 by 3\nCenter point is: row 2, column 2\n\n"
                                         " 0 0 0\n 0 1 0\n 0 0.5 0\n";
  LensModel m = loadLensModel(dir.str());
  EXPECT_NEAR(m.samplePitchRad(1), 2e-3 / 20.0, 1e-15);
  EXPECT_NEAR(m.samplePitchRad(0), 0.001 / 20.0, 1e-15);
  saveLensModel(m, dir.str("copy"));
  LensModel back = loadLensModel(dir.str("copy"));
  EXPECT_NEAR(back.samplePitchRad(1), m.samplePitchRad(1), 1e-15);
  EXPECT_NEAR(back.samplePitchRad(0), m.samplePitchRad(0), 1e-15);
  EXPECT_EQ(back.psfs[1].data, m.psfs[1].data);
}
