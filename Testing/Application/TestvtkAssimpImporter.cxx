// vtkAssimpImporter and the model scenes of Scenes.cxx, rendered: textures
// show (against the same model rendered without them, and a baseline),
// file cameras keep the field of view their format states, units put a
// model at the size and distance the file says, and a missing texture is
// a warning, not a failure.
#include "BaselineCompare.h"
#include "LensError.h"
#include "TestFiles.h"
#include "LensSimVersion.h"
#include "Scenes.h"
#include "Simulator.h"
#include "WindowCapture.h"
#include "vtkAssimpImporter.h"

#include <vtkActor.h>
#include <vtkActorCollection.h>
#include <vtkCamera.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkWindowToImageFilter.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

using namespace lenssim;
namespace fs = std::filesystem;

namespace
{
const std::string kModels = "/usr/share/assimp/models/";
const std::string kData = std::string(LENSSIM_SOURCE_DIR) + "/Testing/Data/Models/";

struct Shot
{
  PlanarImage rgb;          // sRGB / 255, top-down
  std::vector<char> model;  // pixels the model covers (depth below the far plane)
};

// Renders the scene `o` at n x n from its default view.
Shot shoot(vtkRenderWindow* window, vtkRenderer* renderer, const SceneInfo& info, int n)
{
  vtkCamera* cam = renderer->GetActiveCamera();
  cam->SetPosition(info.eye);
  cam->SetFocalPoint(info.look);
  cam->SetViewUp(info.viewUp);
  cam->SetUseHorizontalViewAngle(1);
  cam->SetViewAngle(info.fovHDeg > 0 ? info.fovHDeg : 40);
  renderer->ResetCameraClippingRange();
  window->SetSize(n, n);
  window->Render();
  Shot s;
  s.rgb = captureWindow(window);
  vtkNew<vtkWindowToImageFilter> z;
  z->SetInput(window);
  z->SetInputBufferTypeToZBuffer();
  z->ReadFrontBufferOff();
  z->Update();
  const PlanarImage depth = vtkImageToPicture(z->GetOutput());
  s.model.resize(depth.planeSize());
  for (size_t i = 0; i < depth.planeSize(); ++i)
    s.model[i] = depth.data[i] < 1.0f;
  return s;
}

void stripTextures(vtkRenderer* renderer)
{
  vtkActorCollection* actors = renderer->GetActors();
  actors->InitTraversal();
  for (vtkActor* a = actors->GetNextActor(); a; a = actors->GetNextActor())
  {
    a->SetTexture(nullptr);
    a->GetProperty()->RemoveAllTextures();
  }
}



struct TexturedCase
{
  std::string name, file, units;
  double distanceM;
};
} // namespace

TEST(vtkAssimpImporter, TexturedModelsShowTheirTexture)
{
  // One per format the issue names. The FBX spider names its textures with
  // the author's D:\ paths: copied beside the file, they are found by name.
  const fs::path fbxDir = test::freshDir("fbx-spider");
  fs::copy_file(kModels + "FBX/spider.fbx", fbxDir / "spider.fbx");
  for (const char* t : { "drkwood2.jpg", "wal67ar_small.jpg", "wal69ar_small.jpg", "SpiderTex.jpg", "engineflare1.jpg" })
    fs::copy_file(kModels + "OBJ/" + t, fbxDir / t);
  const std::vector<TexturedCase> cases = {
    { "obj-windows-paths", kModels + "OBJ/spider.obj", "cm", 1.5 },
    { "3ds", kModels + "3DS/cube_with_diffuse_texture.3DS", "cm", 1.0 },
    { "gltf1", kModels + "glTF/CesiumMilkTruck/CesiumMilkTruck.gltf", "", 6.0 },
    { "gltf2-pbr", kModels + "glTF2/BoxTextured-glTF/BoxTextured.gltf", "", 2.0 },
    // This FBX states centimetres for a spider 150 m wide (its node scales).
    { "fbx", (fbxDir / "spider.fbx").string(), "", 150 },
    { "collada", kModels + "Collada/duck.dae", "", 3.0 },
  };
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetMultiSamples(0);
  for (const auto& c : cases)
  {
    SCOPED_TRACE(c.name);
    vtkNew<vtkRenderer> renderer;
    window->AddRenderer(renderer);
    SceneOptions o;
    o.scene = c.file;
    o.units = c.units;
    o.distanceM = c.distanceM;
    const SceneInfo info = buildScene(o, renderer, window);
    ASSERT_EQ(info.imports.size(), 1u);
    EXPECT_FALSE(info.imports[0].texturesFound.empty());
    EXPECT_TRUE(info.imports[0].texturesMissing.empty())
      << (info.imports[0].texturesMissing.empty() ? "" : info.imports[0].texturesMissing[0]);
    const Shot textured = shoot(window, renderer, info, 128);
    EXPECT_EQ(test::compareWithBaseline(textured.rgb, "import-textured-" + c.name), "");
    stripTextures(renderer);
    const Shot plain = shoot(window, renderer, info, 128);
    // The model's pixels: colour differs from the untextured render, and
    // the texture adds detail (spread of luminance).
    double diff = 0;
    size_t n = 0;
    for (size_t i = 0; i < textured.rgb.planeSize(); ++i)
      if (textured.model[i])
      {
        for (int ch = 0; ch < 3; ++ch)
          diff += std::abs(textured.rgb.channel(ch)[i] - plain.rgb.channel(ch)[i]);
        ++n;
      }
    ASSERT_GT(n, 200u) << "the model covers too little of the picture to judge";
    EXPECT_GT(diff / (3 * n), 0.03) << "mean colour change from the texture";
    window->RemoveRenderer(renderer);
  }
}

TEST(vtkAssimpImporter, FileCamerasKeepTheirFormatsFieldOfView)
{
  // Independent references: the numbers in the files themselves, and for
  // the binary FBX, Blender's default camera (35 mm lens on a 32 mm sensor).
  const auto gltf = nlohmann::json::parse(test::readText(kModels + "glTF2/cameras/Cameras.gltf"));
  const double yfov = gltf["cameras"][0]["perspective"]["yfov"];
  const double aspect = gltf["cameras"][0]["perspective"]["aspectRatio"];
  std::smatch m;
  const std::string dae = test::readText(kModels + "Collada/cameras.dae");
  ASSERT_TRUE(std::regex_search(dae, m, std::regex("<xfov sid=\"xfov\">([0-9.]+)</xfov>")));
  const double xfov = std::stod(m[1]);
  struct Case
  {
    std::string file;
    double fovHDeg;
  };
  for (const Case& c : { Case{ kModels + "glTF2/cameras/Cameras.gltf", 2 * std::atan(std::tan(yfov / 2) * aspect) * 180 / M_PI },
         Case{ kModels + "Collada/cameras.dae", xfov },
         Case{ kModels + "FBX/global_settings.fbx", 2 * std::atan(16.0 / 35.0) * 180 / M_PI },
         Case{ kData + "quad-camera-metres.gltf", 2 * std::atan(std::tan(0.25) * 1.5) * 180 / M_PI },
         Case{ kData + "quad-camera-cm.dae", 40.0 } })
  {
    SCOPED_TRACE(c.file);
    vtkNew<vtkRenderWindow> window;
    vtkNew<vtkRenderer> renderer;
    window->AddRenderer(renderer);
    SceneOptions o;
    o.scene = c.file;
    const SceneInfo info = buildScene(o, renderer, window);
    ASSERT_FALSE(info.imports[0].cameras.empty());
    EXPECT_NEAR(info.imports[0].cameras[0].fovHDeg, c.fovHDeg, 1e-3);
  }
}

TEST(vtkAssimpImporter, RenderedFromAFileCameraTheQuadIsWhereTheFileSays)
{
  // A 2 m quad 3 m in front of the file's camera: in metres (glTF) and in
  // centimetres (COLLADA <unit meter="0.01">). The depth at the centre is
  // 3 m, and the quad spans the pixels its angle and the camera's field of
  // view give.
  struct Case
  {
    std::string file;
    double fovHDeg;
  };
  for (const Case& c : { Case{ kData + "quad-camera-metres.gltf", 2 * std::atan(std::tan(0.25) * 1.5) * 180 / M_PI },
         Case{ kData + "quad-camera-cm.dae", 40.0 } })
  {
    SCOPED_TRACE(c.file);
    SimulatorOptions o;
    o.scene.scene = c.file;
    o.scene.camera = "0";
    o.lens = "builtin:eye";
    o.distortion = false;
    o.width = 150;
    o.height = 100;
    Simulator sim(o, nullptr);
    EXPECT_NEAR(sim.options().fovH, c.fovHDeg, 1e-4); // the files' floats
    EXPECT_EQ(sim.sceneInfo().cameraName.empty(), false);
    const SimulatorFrame& f = sim.renderFrame();
    EXPECT_NEAR(f.depth.at(0, 50, 75), 3.0, 0.01);
    int covered = 0;
    for (int i = 0; i < 150; ++i)
      covered += std::isfinite(f.depth.at(0, 50, i)) ? 1 : 0;
    const double expected = 150 * (1.0 / 3.0) / std::tan(c.fovHDeg * M_PI / 360);
    EXPECT_NEAR(covered, expected, 2.0);
  }
}

TEST(vtkAssimpImporter, UnitsComeFromTheFileUnlessGiven)
{
  auto width = [](const std::string& file, const std::string& units) {
    vtkNew<vtkRenderWindow> window;
    vtkNew<vtkRenderer> renderer;
    window->AddRenderer(renderer);
    SceneOptions o;
    o.scene = file;
    o.units = units;
    o.distanceM = 5;
    const SceneInfo info = buildScene(o, renderer, window);
    double b[6];
    renderer->ComputeVisiblePropBounds(b);
    EXPECT_NEAR(-b[5], 5.0, 1e-6); // the flat quad's face is its nearest point
    return b[1] - b[0];
  };
  EXPECT_NEAR(width(kData + "quad-cm.fbx", ""), 2.0, 1e-6);      // FBX UnitScaleFactor 1: cm
  EXPECT_NEAR(width(kData + "quad-camera-cm.dae", ""), 2.0, 1e-6); // COLLADA <unit meter="0.01">
  EXPECT_NEAR(width(kData + "quad-camera-metres.gltf", ""), 2.0, 1e-6);
  EXPECT_NEAR(width(kData + "quad-cm.fbx", "m"), 200.0, 1e-4);   // --units overrides the file
}

TEST(vtkAssimpImporter, AMissingTextureIsAWarningAndTheMaterialColourStays)
{
  const fs::path d = test::freshDir("no-textures");
  fs::copy_file(kModels + "OBJ/spider.obj", d / "spider.obj");
  fs::copy_file(kModels + "OBJ/spider.mtl", d / "spider.mtl");
  SimulatorOptions o;
  o.scene.scene = (d / "spider.obj").string();
  o.scene.units = "cm";
  o.lens = "builtin:eye";
  o.distortion = false;
  o.width = o.height = 64;
  std::vector<std::string> warnings;
  Simulator sim(o, &warnings);
  sim.renderFrame();
  const SceneImport& imp = sim.sceneInfo().imports.at(0);
  EXPECT_TRUE(imp.texturesFound.empty());
  ASSERT_EQ(imp.texturesMissing.size(), 5u);
  EXPECT_NE(imp.texturesMissing[0].find("material '"), std::string::npos) << imp.texturesMissing[0];
  EXPECT_NE(imp.texturesMissing[0].find("tried " + d.string() + "/"), std::string::npos) << imp.texturesMissing[0];
  ASSERT_GE(warnings.size(), 5u);
  EXPECT_NE(warnings[0].find("the material's colour is used"), std::string::npos);
}

TEST(vtkAssimpImporter, AModelOnTheTableOfTheOptometryScene)
{
  // What a user does: copy optometry.json, put a model on the table at
  // 85 cm, render. The duck (COLLADA: assimp applies its <unit meter>, so
  // its units are metres, 1.6 m of duck) is scaled to 8 cm on the table.
  nlohmann::ordered_json scene = nlohmann::ordered_json::parse(builtinSceneText("optometry"));
  scene["objects"].push_back({ { "type", "model" }, { "name", "duck" }, { "file", kModels + "Collada/duck.dae" },
    { "metres_per_unit", 0.05 }, { "position", { 0.15, -0.45, -0.85 } }, { "rotation", { 30, 0, 0 } } });
  const fs::path d = test::freshDir("scene-model");
  const fs::path file = d / "my-room.json";
  std::ofstream(file) << scene.dump(2);
  SimulatorOptions o;
  o.scene.scene = file.string();
  o.lens = "builtin:eye";
  o.distortion = false;
  o.width = o.height = 128;
  Simulator sim(o, nullptr);
  const SimulatorFrame& f = sim.renderFrame();
  ASSERT_EQ(sim.sceneInfo().imports.size(), 1u);
  EXPECT_EQ(sim.sceneInfo().name, "optometry");
  // Where the duck stands the depth is the duck's, nearer than the table's
  // in the same direction without it.
  const double at[3] = { 0.15, -0.45 + 0.03, -0.85 };
  double px[3];
  vtkRenderer* ren = sim.sceneRenderer();
  ren->SetWorldPoint(at[0], at[1], at[2], 1);
  ren->WorldToDisplay();
  ren->GetDisplayPoint(px);
  const int col = static_cast<int>(px[0]), row = 127 - static_cast<int>(px[1]);
  ASSERT_TRUE(col >= 0 && col < 128 && row >= 0 && row < 128) << col << " " << row;
  const double withDuck = f.depth.at(0, row, col);
  SimulatorOptions plain = o;
  plain.scene.scene = "builtin:optometry";
  Simulator without(plain, nullptr);
  const double table = without.renderFrame().depth.at(0, row, col);
  EXPECT_LT(withDuck, table - 0.02);
  EXPECT_NEAR(withDuck, std::sqrt(at[0] * at[0] + at[1] * at[1] + at[2] * at[2]), 0.12);
}
