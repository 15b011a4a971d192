// The study file: its expansion into jobs (product, lists, ranges, an
// explicit job list), readable keys, stable hashes, and errors that name the
// field. The corpus Testing/Data/BadStudies checks the command's messages.
#include "StudyFile.h"

#include "LensError.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <fstream>

using namespace lenssim;

namespace
{
std::string write(const test::TempDir& dir, const std::string& name, const std::string& text)
{
  const std::string path = dir.str(name);
  std::ofstream(path) << text;
  return path;
}

std::string errorOf(const std::string& path)
{
  try
  {
    readStudy(path, "test");
  }
  catch (const LensError& e)
  {
    return e.what();
  }
  return "";
}
} // namespace

TEST(StudyFile, TheProductOfListsAndRanges)
{
  test::TempDir dir;
  std::ofstream(dir.str("scene.json")) << "{}";
  const std::string path = write(dir, "s.json", R"({
    "format": "lenssim-study", "version": 1, "name": "adds",
    "lenses": [
      { "name": "prog", "preset": "progressive", "add_D": { "from": 1, "to": 2, "step": 0.5 }, "design": ["soft", "hard"] },
      { "name": "sv", "preset": "single-vision", "sphere_D": -1 }
    ],
    "scenes": ["builtin:optometry", { "name": "room", "scene": "scene.json" }],
    "sizes": ["64x48"]
  })");
  const Study s = readStudy(path, "test");
  EXPECT_EQ(s.name, "adds");
  ASSERT_EQ(s.lenses.size(), 7u); // 3 adds x 2 designs, and sv
  EXPECT_EQ(s.lenses[0].key, "prog_add_D-1_design-soft");
  EXPECT_EQ(s.lenses[1].key, "prog_add_D-1_design-hard");
  EXPECT_EQ(s.lenses[2].key, "prog_add_D-1.5_design-soft");
  EXPECT_EQ(s.lenses[6].key, "sv"); // nothing swept: the name alone
  EXPECT_EQ(s.lenses[2].params.at("add_D").get<double>(), 1.5);
  EXPECT_EQ(s.sweptParameters, (std::vector<std::string>{ "add_D", "design" }));
  EXPECT_EQ(s.scenes[1].spec, (dir.path() / "scene.json").string()); // relative to the study file
  ASSERT_EQ(s.jobs.size(), 14u);
  // Lens by lens, then scene: a lens's jobs are together (a contact sheet row).
  EXPECT_EQ(s.jobs[0].key, "prog_add_D-1_design-soft__optometry");
  EXPECT_EQ(s.jobs[1].key, "prog_add_D-1_design-soft__room");
  EXPECT_EQ(s.jobs[0].width, 64);
  EXPECT_EQ(s.jobs[0].height, 48);
  EXPECT_EQ(s.jobs[0].hash.size(), 12u);
  // Hashes differ between jobs and do not change from one reading to the next.
  std::set<std::string> hashes;
  for (const auto& j : s.jobs)
    hashes.insert(j.hash);
  EXPECT_EQ(hashes.size(), s.jobs.size());
  const Study again = readStudy(path, "test");
  EXPECT_EQ(again.jobs[5].hash, s.jobs[5].hash);
  // Another version of lenssim: other hashes (its outputs may differ).
  EXPECT_NE(readStudy(path, "other").jobs[5].hash, s.jobs[5].hash);
}

TEST(StudyFile, AnExplicitJobList)
{
  test::TempDir dir;
  const std::string path = write(dir, "s.json", R"({
    "format": "lenssim-study", "version": 1,
    "lenses": [ { "name": "a", "preset": "progressive", "add_D": [1, 3] }, { "name": "e", "preset": "eye" } ],
    "scenes": ["builtin:grid", "builtin:cubes"],
    "views": [ { "name": "ahead" }, { "name": "down", "look_m": [0, -0.3, -0.4] } ],
    "jobs": [ { "lens": "a", "scene": "grid", "view": "down", "size": "32x32" },
              { "lens": "e", "scene": "cubes", "view": "ahead", "method": "direct" } ]
  })");
  const Study s = readStudy(path, "test");
  ASSERT_EQ(s.jobs.size(), 3u); // lens a has two adds
  EXPECT_EQ(s.jobs[0].key, "a_add_D-1__grid__down__32x32__auto");
  EXPECT_EQ(s.jobs[2].key, "e__cubes__ahead__512x512__direct");
  EXPECT_EQ(s.jobs[2].method, "direct");
  ASSERT_TRUE(s.views[1].lookM.has_value());
  EXPECT_DOUBLE_EQ((*s.views[1].lookM)[1], -0.3);
}

TEST(StudyFile, HashesAreStableAcrossMachines)
{
  // FNV-1a 64 of "a" and of "": the published test vectors.
  EXPECT_EQ(stableHash("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(stableHash(""), "cbf29ce484222325");
}

TEST(StudyFile, ErrorsNameTheField)
{
  test::TempDir dir;
  auto study = [&](const std::string& lenses, const std::string& rest = "") {
    return write(dir, "bad.json", R"({ "format": "lenssim-study", "version": 1, "lenses": [)" + lenses + "]" + rest + "}");
  };
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "progressive", "add_D": 9 })")).find("lenses[0].add_D: expected 0.25 to 4"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "progressive", "ad_D": 2 })")).find("lenses[0].ad_D: unknown field"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "progressive", "add_D": [2, 2] })")).find("the value 2 is given twice"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "bifocal" })")).find("lenses[0].preset: expected progressive"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "eye" })", R"(, "sizes": ["64"])")).find("sizes[0]: '64'"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "eye" })", R"(, "scenes": ["missing.glb"])")).find("scenes[0]: 'missing.glb' does not exist"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "eye" }, { "name": "p", "preset": "eye" })")).find("names two lenses"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "eye" })", R"(, "outputs": ["blurred.jpg"])")).find("outputs[0]: expected outputs among"), std::string::npos);
  EXPECT_NE(errorOf(study(R"({ "name": "p", "preset": "eye" })", R"(, "jobs": [{ "lens": "q" }])")).find("jobs[0].lens: 'q' is not the name"), std::string::npos);
  EXPECT_NE(errorOf(write(dir, "v.json", R"({ "format": "lenssim-study", "version": 2, "lenses": [] })")).find("version: 2 is newer"), std::string::npos);
  EXPECT_NE(errorOf(dir.str("nowhere.json")).find("cannot be opened"), std::string::npos);
}

// A tolerance belongs to the jobs it applies to (adaptive and auto): it is
// in their parameters and hashes, not in the exact methods' (whose outputs
// it does not change), and adaptive without one is refused.
TEST(StudyFile, AToleranceGoesWithTheAdaptiveJobs)
{
  test::TempDir dir;
  const std::string base = R"("format": "lenssim-study", "version": 1, "lenses": [ { "name": "e", "preset": "eye" } ])";
  const Study without = readStudy(write(dir, "a.json", "{" + base + R"(, "methods": ["fft", "auto"] })"), "test");
  const Study with =
    readStudy(write(dir, "b.json", "{" + base + R"(, "methods": ["fft", "auto", "adaptive"], "tolerance": 0.001 })"), "test");
  ASSERT_EQ(with.jobs.size(), 3u);
  EXPECT_DOUBLE_EQ(with.tolerance, 1e-3);
  EXPECT_EQ(with.jobs[0].method, "fft");
  EXPECT_FALSE(with.jobs[0].params.contains("tolerance"));
  EXPECT_DOUBLE_EQ(with.jobs[1].params.at("tolerance").get<double>(), 1e-3); // auto
  EXPECT_DOUBLE_EQ(with.jobs[2].params.at("tolerance").get<double>(), 1e-3); // adaptive
  EXPECT_EQ(with.jobs[2].key, "e__adaptive");
  // fft's job is the same with or without the tolerance; auto's is not.
  EXPECT_EQ(with.jobs[0].params.at("method"), without.jobs[0].params.at("method"));
  EXPECT_EQ(with.jobs[0].hash, without.jobs[0].hash);
  EXPECT_NE(with.jobs[1].hash, without.jobs[1].hash);
  EXPECT_NE(errorOf(write(dir, "c.json", "{" + base + R"(, "methods": ["adaptive"] })")).find("method adaptive needs the study's \"tolerance\""),
    std::string::npos);
}
