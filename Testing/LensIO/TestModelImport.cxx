// The guarded assimp import (LensIO/ModelImport.h): refusals name the file
// and the reason, runaway imports end at their limits, the scene survives
// the trip through the child process, textures are found where Windows
// paths and case disagree with the file system.
#include "ImageFile.h"
#include "LensError.h"
#include "TestFiles.h"
#include "LensSimVersion.h"
#include "ModelImport.h"

#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/scene.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>

using namespace lenssim;
namespace fs = std::filesystem;

namespace
{
const std::string kModels = "/usr/share/assimp/models/";
const std::string kData = std::string(LENSSIM_SOURCE_DIR) + "/Testing/Data/Models/";

std::string refusal(const std::string& path, const ModelImportLimits& limits = {})
{
  try
  {
    importModel(path, limits);
  }
  catch (const LensError& e)
  {
    return e.what();
  }
  return "";
}


void touch(const fs::path& p)
{
  fs::create_directories(p.parent_path());
  std::ofstream(p) << "x";
}
} // namespace

TEST(ModelImport, RefusalsNameTheFileAndTheReason)
{
  EXPECT_NE(refusal("/nonexistent/model.obj").find("/nonexistent/model.obj: no such file"), std::string::npos);
  const fs::path d = test::freshDir("ext");
  touch(d / "notes.xyz");
  const std::string ext = refusal((d / "notes.xyz").string());
  EXPECT_NE(ext.find("no importer for '.xyz' files"), std::string::npos) << ext;
  const std::string malformed = refusal(kModels + "invalid/malformed.obj");
  EXPECT_NE(malformed.find(kModels + "invalid/malformed.obj: assimp"), std::string::npos) << malformed;
  EXPECT_NE(malformed.find("Invalid face index"), std::string::npos) << malformed;
  const std::string empty = refusal(kModels + "invalid/empty.3ds");
  EXPECT_NE(empty.find("empty.3ds: assimp"), std::string::npos) << empty;
}

TEST(ModelImport, ARunawayImportEndsAtItsLimits)
{
  // OutOfMemory.off asks for memory without end; with 256 MB it must stop
  // quickly, with a message, and leave this process as it was.
  ModelImportLimits small;
  small.maxMemoryBytes = size_t(256) << 20;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string oom = refusal(kModels + "invalid/OutOfMemory.off", small);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(oom.find("OutOfMemory.off: "), std::string::npos) << oom;
  EXPECT_LT(s, 20.0);
  // A time limit far below what the import needs stops it.
  ModelImportLimits quick;
  quick.timeLimitS = 0.02;
  const std::string slow = refusal(kModels + "AC/sample_subdiv.ac", quick);
  EXPECT_NE(slow.find("did not finish within"), std::string::npos) << slow;
  // And the same file imports with the default limits afterwards.
  EXPECT_NO_THROW(importModel(kModels + "AC/sample_subdiv.ac"));
}

TEST(ModelImport, TheSceneSurvivesTheChildProcess)
{
  // The OBJ's material names its texture with a Windows path; the camera of
  // a glTF, units of FBX and COLLADA come through with the scene.
  const ImportedModel obj = importModel(kModels + "OBJ/spider.obj");
  EXPECT_EQ(obj.format, "OBJ");
  EXPECT_EQ(obj.metresPerUnit, 0); // OBJ states no unit
  ASSERT_GT(obj.scene->mNumMaterials, 1u);
  bool windowsPath = false;
  for (unsigned i = 0; i < obj.scene->mNumMaterials; ++i)
  {
    aiString p;
    if (obj.scene->mMaterials[i]->GetTexture(aiTextureType_DIFFUSE, 0, &p) == AI_SUCCESS)
      windowsPath |= std::string(p.C_Str()) == ".\\SpiderTex.jpg";
  }
  EXPECT_TRUE(windowsPath);
  EXPECT_EQ(obj.scene->mNumMeshes, 19u);

  const ImportedModel gltf = importModel(kModels + "glTF2/cameras/Cameras.gltf");
  EXPECT_EQ(gltf.format, "glTF2");
  EXPECT_EQ(gltf.metresPerUnit, 1);
  EXPECT_EQ(gltf.scene->mNumCameras, 2u);

  const ImportedModel fbx = importModel(kData + "quad-cm.fbx");
  EXPECT_EQ(fbx.format, "FBX");
  EXPECT_DOUBLE_EQ(fbx.metresPerUnit, 0.01); // UnitScaleFactor 1: centimetres
  const ImportedModel dae = importModel(kData + "quad-camera-cm.dae");
  EXPECT_EQ(dae.format, "Collada");
  // assimp puts <unit meter="0.01"> into the root node.
  EXPECT_FLOAT_EQ(dae.scene->mRootNode->mTransformation.a1, 0.01f);
}

TEST(ModelImport, TexturePathsFromOtherSystems)
{
  const fs::path d = test::freshDir("tex");
  touch(d / "model.obj");
  touch(d / "Textures" / "Wall.JPG");
  touch(d / "stone.png");
  const std::string model = (d / "model.obj").string();
  std::string tried;
  // Windows separators and another case.
  EXPECT_EQ(resolveTexturePath(model, ".\\textures\\wall.jpg", &tried), (d / "Textures" / "Wall.JPG").string());
  EXPECT_EQ(tried, (d / "textures" / "wall.jpg").string());
  // An absolute path from the author's machine: the bare name beside the model.
  EXPECT_EQ(resolveTexturePath(model, "C:\\Users\\artist\\maps\\STONE.PNG", &tried), (d / "stone.png").string());
  EXPECT_EQ(tried, (d / "STONE.PNG").string());
  // URL escapes (glTF).
  touch(d / "my wall.png");
  EXPECT_EQ(resolveTexturePath(model, "my%20wall.png"), (d / "my wall.png").string());
  // Nothing there: empty, and the path looked at first.
  EXPECT_EQ(resolveTexturePath(model, "maps/missing.png", &tried), "");
  EXPECT_EQ(tried, (d / "maps" / "missing.png").string());
}

TEST(ModelImport, TexturesDecodeFromFilesAndMemory)
{
  const fs::path d = test::freshDir("decode");
  PlanarImage img(3, 2, 3);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c)
    {
      img.at(0, r, c) = (r * 3 + c) / 5.0f;
      img.at(1, r, c) = 1.0f;
      img.at(2, r, c) = 0.0f;
    }
  const std::string png = (d / "t.png").string();
  writeImageFile(png, img, { "R", "G", "B" });
  const TextureImage f = readTextureFile(png);
  ASSERT_EQ(f.width, 3);
  ASSERT_EQ(f.height, 2);
  // Row 0 is the top row, as in the file; alpha is added.
  EXPECT_EQ(f.rgba[0], 0);
  EXPECT_EQ(f.rgba[(1 * 3 + 2) * 4], 255);
  EXPECT_EQ(f.rgba[1], 255);
  EXPECT_EQ(f.rgba[3], 255);
  std::ifstream in(png, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Embedded textures often carry no or a wrong hint; the bytes decide.
  const TextureImage m = decodeTexture(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), "jpg");
  EXPECT_EQ(m.width, 3);
  EXPECT_EQ(m.rgba, f.rgba);
  const unsigned char junk[16] = { 1, 2, 3 };
  EXPECT_THROW(decodeTexture(junk, sizeof junk, "png"), LensError);
  EXPECT_THROW(readTextureFile((d / "none.png").string()), LensError);
}
