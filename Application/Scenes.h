#pragma once
// Scenes for the simulator, in metres, in lenssim's frame (origin at the
// eye's centre of rotation, x right, y up, looking along -z): the built-in
// scene files of Data/Scenes (compiled in: builtin:NAME), a scene file
// (`format: "lenssim-scene"`, Documentation/SceneFormat.md), or one model
// file that assimp reads (vtkAssimpImporter), or a VTK .vtp file.
#include <string>
#include <vector>

class vtkRenderer;
class vtkRenderWindow;

namespace lenssim
{
struct SceneOptions
{
  std::string scene = "builtin:optometry"; // builtin:NAME, FILE.json or a model file
  // A single model file: units (m, cm, mm, in; "" = as the file states,
  // else metres) or an explicit scale, its up axis ("" = as the file
  // states, else y), and the distance of its nearest point from the eye.
  std::string units;
  double scale = 0; // 0: from units
  std::string up;
  double distanceM = 1.0;
  // A camera of the model file (name or index) to render from instead of
  // lenssim's own placement; "" for none.
  std::string camera;
  double importTimeoutS = 120;
};

// A camera a model file holds, in lenssim's frame (metres).
struct SceneCamera
{
  std::string name;
  double eye[3] = { 0, 0, 0 };
  double look[3] = { 0, 0, -1 };
  double viewUp[3] = { 0, 1, 0 };
  double fovHDeg = 0;
  double aspect = 0;
  bool orthographic = false;
  std::string convention;
};

// What one imported model brought, for the summary.
struct SceneImport
{
  std::string file;
  std::string reader;     // "assimp 5.2.5 (glTF2)", "VTK vtkXMLPolyDataReader"
  double importSeconds = 0;
  double metresPerUnit = 1;
  std::string unitsSource;
  std::string up;
  long long triangles = 0;
  std::vector<std::string> texturesFound, texturesMissing, warnings;
  std::vector<SceneCamera> cameras;
};

struct SceneInfo
{
  std::string name;
  std::string description;
  std::string source;  // "builtin", the scene file or the model file
  double eye[3] = { 0, 0, 0 };  // default viewpoint
  double look[3] = { 0, 0, -1 }; // default point looked at
  double viewUp[3] = { 0, 1, 0 };
  double fovHDeg = 0; // the scene's field of view (0: the command's default)
  std::string cameraName; // the file camera rendered from, if any
  double nearestM = 0, farthestM = 0; // distance range of the geometry from the default eye
  std::vector<SceneImport> imports;
};

// Names after "builtin:", comma separated.
std::string builtinSceneList();
// The text of a built-in scene file (Data/Scenes/NAME.json), or nullptr.
const char* builtinSceneText(const std::string& name);

// Fills the renderer. Throws LensError for an unreadable file, a bad scene
// file, an unknown camera or a scene with nothing in it.
SceneInfo buildScene(const SceneOptions& options, vtkRenderer* renderer, vtkRenderWindow* window);
} // namespace lenssim
