// Every file of Debian's assimp-testmodels whose extension assimp claims,
// including invalid/ and the deliberately broken ones: each imports and
// renders, or is refused with a message naming the file, under a time and
// memory limit; none may crash this process. Writes model-corpus.csv
// (file, format, outcome, seconds, message) into the working folder and
// prints the counts by format.
#include "LensError.h"
#include "MemoryLimit.h"
#include "ModelImport.h"
#include "Scenes.h"

#include <vtkCamera.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkWindowToImageFilter.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

using namespace lenssim;
namespace fs = std::filesystem;

namespace
{
const fs::path kCorpus = "/usr/share/assimp/models";

std::string csvField(std::string s)
{
  std::replace(s.begin(), s.end(), '"', '\'');
  std::replace(s.begin(), s.end(), '\n', ' ');
  return "\"" + s + "\"";
}

#if defined(__SANITIZE_ADDRESS__)
constexpr int kRenderEvery = 8; // the sanitizer build imports all, renders a subset
#else
constexpr int kRenderEvery = 1;
#endif
} // namespace

TEST(ModelCorpus, EveryFileRendersOrIsRefusedByName)
{
  ASSERT_TRUE(fs::is_directory(kCorpus)) << "Debian's assimp-testmodels is not installed (./bootstrap.sh test installs it)";
  setMemoryLimitBytes(size_t(2) << 30);
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(kCorpus))
    if (e.is_regular_file() && modelExtensionSupported(e.path().string()))
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 350u);

  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetSize(64, 64);
  window->SetMultiSamples(0);
  std::map<std::string, std::array<int, 3>> byFormat; // rendered, refused, blank
  std::set<std::string> rendered, refused;
  std::ofstream csv("model-corpus.csv");
  csv << "file,extension,outcome,seconds,message\n";
  int index = 0;
  for (const fs::path& f : files)
  {
    std::string ext = f.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    const std::string rel = fs::relative(f, kCorpus).string();
    std::fprintf(stderr, "%s\n", rel.c_str()); // the last line names a file that crashed
    const auto t0 = std::chrono::steady_clock::now();
    vtkNew<vtkRenderer> renderer;
    window->AddRenderer(renderer);
    std::string outcome, message;
    try
    {
      SceneOptions o;
      o.scene = f.string();
      o.importTimeoutS = 30;
      const SceneInfo info = buildScene(o, renderer, window);
      outcome = "imported";
      if (index % kRenderEvery == 0)
      {
        vtkCamera* cam = renderer->GetActiveCamera();
        cam->SetPosition(info.eye);
        cam->SetFocalPoint(info.look);
        cam->SetViewUp(0, 1, 0);
        cam->SetViewAngle(60);
        renderer->ResetCameraClippingRange();
        window->Render();
        vtkNew<vtkWindowToImageFilter> grab;
        grab->SetInput(window);
        grab->SetInputBufferTypeToZBuffer();
        grab->ReadFrontBufferOff();
        grab->Update();
        vtkImageData* z = grab->GetOutput();
        const auto* zp = static_cast<const float*>(z->GetScalarPointer());
        const vtkIdType n = z->GetNumberOfPoints();
        const bool drawn = std::any_of(zp, zp + n, [](float v) { return v < 1.0f; });
        outcome = drawn ? "rendered" : "rendered-blank";
      }
      if (!info.imports.empty())
        for (const auto& w : info.imports[0].texturesMissing)
          message += (message.empty() ? "" : "; ") + w;
    }
    catch (const LensError& e)
    {
      outcome = "refused";
      message = e.what();
      // The message names the file, and is the user's, not an internal one.
      EXPECT_NE(message.find(f.string()), std::string::npos) << message;
      EXPECT_EQ(message.find("basic_string"), std::string::npos) << message;
    }
    window->RemoveRenderer(renderer);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto& counts = byFormat[ext];
    if (outcome == "refused")
    {
      ++counts[1];
      refused.insert(rel);
    }
    else
    {
      ++counts[0];
      rendered.insert(rel);
      if (outcome == "rendered-blank")
        ++counts[2];
    }
    csv << csvField(rel) << "," << ext << "," << outcome << "," << s << "," << csvField(message) << "\n";
    ++index;
  }
  int nRendered = 0, nRefused = 0, nBlank = 0;
  std::printf("%-10s %9s %8s %s\n", "format", "imported", "refused", "(blank renders)");
  for (const auto& [ext, c] : byFormat)
  {
    std::printf("%-10s %9d %8d %d\n", ext.c_str(), c[0], c[1], c[2]);
    nRendered += c[0];
    nRefused += c[1];
    nBlank += c[2];
  }
  std::printf("all        %9d %8d %d  (of %zu files; model-corpus.csv)\n", nRendered, nRefused, nBlank, files.size());
  // Everyday files of the issue render; the broken ones are refused.
  for (const char* good : { "glTF/CesiumMilkTruck/CesiumMilkTruck.gltf", "OBJ/spider.obj", "3DS/fels.3ds",
         "Collada/duck.dae", "glTF2/BoxTextured-glTF/BoxTextured.gltf", "FBX/spider.fbx", "PLY/Wuson.ply",
         "STL/Spider_binary.stl", "X/test.x", "glTF2/cameras/Cameras.gltf" })
    EXPECT_TRUE(rendered.count(good)) << good;
  for (const char* bad : { "invalid/malformed.obj", "invalid/OutOfMemory.off", "invalid/empty.obj", "invalid/empty.3ds" })
    EXPECT_TRUE(refused.count(bad)) << bad;
  // Measured with Debian 12's assimp 5.2.5 (Documentation/Application.md):
  // a regression in the importer or the converter shows here.
  EXPECT_GE(nRendered, 320);
}
