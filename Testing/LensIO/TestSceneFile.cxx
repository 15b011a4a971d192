// The scene file (LensIO/SceneFile.h): the built-in scenes parse, every
// field survives a write and a read, and mistakes are refused by field.
#include "LensError.h"
#include "TestFiles.h"
#include "LensSimVersion.h"
#include "SceneFile.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

using namespace lenssim;
namespace fs = std::filesystem;

namespace
{

std::string refusal(const std::string& text)
{
  try
  {
    parseSceneText(text, "bad.json");
  }
  catch (const LensError& e)
  {
    return e.what();
  }
  return "";
}

const std::string kHead = R"({"format": "lenssim-scene", "version": 1, "objects": [)";
} // namespace

TEST(SceneFile, BuiltinScenesParseAndRoundTrip)
{
  const fs::path dir = fs::path(LENSSIM_SOURCE_DIR) / "Data" / "Scenes";
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir))
  {
    if (e.path().extension() != ".json")
      continue;
    ++n;
    const SceneDescription a = readSceneFile(e.path().string());
    EXPECT_EQ(a.name, e.path().stem().string());
    const std::string once = writeSceneText(a);
    const SceneDescription b = parseSceneText(once, "written");
    EXPECT_EQ(writeSceneText(b), once) << e.path();
    EXPECT_EQ(b.objects.size(), a.objects.size());
  }
  EXPECT_GE(n, 3);
  // The reading card sits 40 cm from the eye, 28 degrees down, as the paper's
  // near test does.
  const SceneDescription opt = readSceneFile((dir / "optometry.json").string());
  const SceneObject* card = nullptr;
  for (const auto& o : opt.objects)
    if (o.type == "text-card")
      card = &o;
  ASSERT_TRUE(card);
  EXPECT_NEAR(std::hypot(card->position[1], card->position[2]), 0.40, 1e-12);
  EXPECT_NEAR(std::atan2(-card->position[1], -card->position[2]) * 180 / M_PI, 28.0, 1e-9);
  EXPECT_EQ(card->lines.size(), 5u);
}

TEST(SceneFile, EveryFieldSurvivesWriteAndRead)
{
  SceneDescription s;
  s.name = "all";
  s.description = "one of each";
  s.background[1] = 0.5;
  s.eye[1] = 0.1;
  s.look[2] = -3;
  s.fovHDeg = 45;
  SceneLight l;
  l.type = "directional";
  l.position[1] = 2;
  l.look[2] = -1;
  l.intensity = 0.7;
  s.lights = { SceneLight{}, l };
  for (const std::string& type : sceneObjectTypes())
  {
    SceneObject o;
    o.type = type;
    o.name = type + " one";
    o.position[0] = 0.25;
    o.rotationDeg[0] = 10;
    o.rotationDeg[1] = -20;
    o.rotationDeg[2] = 30;
    o.size[0] = 0.3;
    o.size[1] = 0.2;
    if (type == "box")
    {
      o.size[2] = 0.1;
      o.checker = true;
    }
    o.lines = { { "first", 0.01 }, { "second", 0.005 } };
    if (type == "model")
    {
      o.file = "models/chair.glb";
      o.units = "cm";
      o.up = "z";
    }
    if (type == "screen")
      o.image = "screen.png";
    s.objects.push_back(o);
  }
  const std::string text = writeSceneText(s);
  const SceneDescription r = parseSceneText(text, "written");
  EXPECT_EQ(writeSceneText(r), text);
  EXPECT_EQ(r.objects.size(), sceneObjectTypes().size());
  EXPECT_EQ(r.lights.size(), 2u);
  EXPECT_EQ(r.lights[1].type, "directional");
  EXPECT_DOUBLE_EQ(r.lights[1].intensity, 0.7);
  EXPECT_DOUBLE_EQ(r.fovHDeg, 45);
  for (const SceneObject& o : r.objects)
  {
    EXPECT_DOUBLE_EQ(o.rotationDeg[2], 30) << o.type;
    EXPECT_DOUBLE_EQ(o.position[0], 0.25) << o.type;
  }
  EXPECT_EQ(r.objects[0].file, "models/chair.glb");
  EXPECT_EQ(r.objects[0].units, "cm");
  // And through a file, written atomically.
  const fs::path p = fs::temp_directory_path() / ("lenssim-scene-" + std::to_string(getpid()) + ".json");
  writeSceneFile(p.string(), s);
  EXPECT_EQ(test::readText(p), text);
  fs::remove(p);
}

TEST(SceneFile, MistakesAreRefusedByField)
{
  EXPECT_NE(refusal("{").find("bad.json: not valid JSON"), std::string::npos);
  EXPECT_NE(refusal(R"({"version": 1, "objects": []})").find("format: missing"), std::string::npos);
  EXPECT_NE(refusal(R"({"format": "lenssim-scene", "version": 2, "objects": []})").find("version: 2 is newer"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + "]}").find("objects: expected a non-empty array"), std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "sofa"}]})").find("objects[0].type: 'sofa' is not an object type"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "box", "colour": [1, 0, 0]}]})").find("objects[0].colour: unknown field"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "box", "size": [1, 2]}]})").find("objects[0].size: expected 3 numbers"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "box", "color": [1, 2, 0]}]})").find("objects[0].color: expected 3 numbers"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "model"}]})").find("objects[0].file: missing"), std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "model", "file": "a.obj", "units": "ft"}]})").find("objects[0].units: 'ft'"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "box"}], "camera": {"eye": [0, 0, 0], "look": [0, 0, 0]}})")
              .find("camera.look: the same point as eye"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "box"}], "lights": [{"type": "laser"}]})").find("lights[0].type: 'laser'"),
    std::string::npos);
  EXPECT_NE(refusal(kHead + R"({"type": "box", "position": [0, "up", 0]}]})").find("objects[0].position"),
    std::string::npos);
}
