#pragma once
// Scenes for the simulator, in metres, the viewer at the origin looking down
// -z with +y up (unless --eye/--look say otherwise): the built-in `optometry`
// and `cubes`, or any model VTK can read or import.
#include <string>

class vtkRenderer;
class vtkRenderWindow;

namespace lenssim
{
struct SceneOptions
{
  std::string scene = "builtin:optometry"; // builtin:NAME or a file
  // Imported models: units (m, cm, mm, in) or an explicit scale, the model's
  // up axis, and the distance of its nearest point from the eye.
  std::string units = "m";
  double scale = 0;      // 0: from units
  std::string up = "y";  // x, y, z, -x, -y, -z
  double distanceM = 1.0;
};

struct SceneInfo
{
  std::string name;
  std::string description;
  double eye[3] = { 0, 0, 0 };  // default viewpoint
  double look[3] = { 0, 0, -1 }; // default point looked at
  double nearestM = 0, farthestM = 0; // distance range of the geometry from the default eye
};

// Names after "builtin:".
const char* builtinSceneList();

// Fills the renderer (and, for importers, uses its window). Throws LensError
// for an unreadable file or a scene with nothing in it.
SceneInfo buildScene(const SceneOptions& options, vtkRenderer* renderer, vtkRenderWindow* window);
} // namespace lenssim
