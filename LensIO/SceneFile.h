#pragma once
// The scene file (`format: "lenssim-scene"`, Documentation/SceneFormat.md):
// objects placed in metres in lenssim's frame, plus lights, a background and
// the default camera. Plain C++: this reads, checks and writes the file; the
// application turns a SceneDescription into VTK actors.
//
// Frame: origin at the eye's centre of rotation, x right, y up, looking
// along -z. Rotations are [yaw, pitch, roll] in degrees, right-handed about
// y, x and z, applied roll first, then pitch, then yaw (R = Ry Rx Rz), as
// a head turns in a head path. Colours are sRGB, 0 to 1.
#include <string>
#include <vector>

namespace lenssim
{
constexpr int kSceneFormatVersion = 1;

struct SceneTextLine
{
  std::string text;
  double heightM = 0.01; // letter height
};

// One object. `type` decides which fields apply (the others keep their
// defaults and are not written).
struct SceneObject
{
  std::string type; // model, checkered-plane, line-grid, box, text-card, letter-chart, screen, text, landolt-ring, ruler
  std::string name;
  double position[3] = { 0, 0, 0 };    // metres: the object's centre (model: its file origin)
  double rotationDeg[3] = { 0, 0, 0 }; // yaw, pitch, roll
  // checkered-plane, line-grid, text-card, letter-chart: [width, height];
  // box: [x, y, z]; screen: its display [width, height].
  double size[3] = { 1, 1, 1 };
  double color[3] = { 0.95, 0.95, 0.92 }; // surface (screen: its display)
  // checkered-plane, and box when `checker` is set.
  bool checker = false;
  int cells = 2;                  // checks per texture side
  double colors[2][3] = { { 0.7, 0.7, 0.7 }, { 0.3, 0.3, 0.3 } };
  double repeat = 1;              // texture repeats across the plane
  // line-grid: square tiles of tile_m with dark lines of line_width_m.
  double tileM = 0.1, lineWidthM = 0.0047;
  // text-card, letter-chart, screen, text: lines of text, ink colour, layout
  // (first baseline below the top edge, baseline to baseline in multiples
  // of the next line's height, left margin; centred lines on a chart).
  std::vector<SceneTextLine> lines;
  double ink[3] = { 0.02, 0.02, 0.02 };
  double firstBaselineM = 0.02, lineSpacing = 2.2, marginM = 0.005;
  bool centred = false;
  // screen: the housing box around the display, its colour, and an image
  // shown on the display (path relative to the scene file; "" for none).
  double frameSize[3] = { 0.36, 0.23, 0.03 };
  double frameColor[3] = { 0.02, 0.02, 0.02 };
  std::string image;
  // landolt-ring: the gap's angle seen from the eye (the origin) at the
  // ring's distance, in arcmin (the ring is 5 gaps across, its stroke one
  // gap), and the side the gap opens to: right, up, left, down.
  double gapArcmin = 10;
  std::string opening = "right";
  // ruler: length and width (size[0], size[1]), a tick every cm, longer
  // every 5 cm, numbered every 10 cm.
  // model: a file assimp reads (relative to the scene file), its units
  // ("" = as the file states, else m, cm, mm, in) or metres per unit (0 =
  // from units), and its up axis ("" = as the file states, else x, y, z, -x,
  // -y, -z).
  std::string file;
  std::string units;
  double metresPerUnit = 0;
  std::string up;
};

struct SceneLight
{
  std::string type = "headlight"; // headlight, directional, point
  double position[3] = { 0, 0, 0 };
  double look[3] = { 0, 0, -1 }; // directional: the light points from position to look
  double color[3] = { 1, 1, 1 };
  double intensity = 1;
};

struct SceneDescription
{
  std::string name;
  std::string description;
  double background[3] = { 0.05, 0.05, 0.08 };
  double eye[3] = { 0, 0, 0 };
  double look[3] = { 0, 0, -1 };
  double fovHDeg = 0; // 0: the command's default
  std::vector<SceneLight> lights; // empty: a headlight
  std::vector<SceneObject> objects;
};

// Parses scene JSON; `source` names the file in every message ("FILE:
// objects[2].size: expected ..."). Throws LensError.
SceneDescription parseSceneText(const std::string& text, const std::string& source);
SceneDescription readSceneFile(const std::string& path);
// The scene as JSON text (every field of each object's type), such that
// parseSceneText(writeSceneText(s)) gives `s` back.
std::string writeSceneText(const SceneDescription& scene);
// Writes under a temporary name and renames.
void writeSceneFile(const std::string& path, const SceneDescription& scene);
// The object types and, for messages, their fields.
const std::vector<std::string>& sceneObjectTypes();
} // namespace lenssim
