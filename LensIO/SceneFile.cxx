#include "SceneFile.h"

#include "AtomicFile.h"
#include "JsonFields.h"
#include "LensError.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace lenssim
{
namespace
{
using Json = nlohmann::ordered_json;

constexpr double kBig = 1e6; // metres: anything beyond is a typo, not a scene

std::string join(const std::vector<std::string>& v)
{
  std::string s;
  for (size_t i = 0; i < v.size(); ++i)
    s += (i ? ", " : "") + v[i];
  return s;
}

// The fields each object type reads, besides type, name, position, rotation.
const std::vector<std::string>& fieldsOf(const std::string& type)
{
  static const std::vector<std::string> none;
  static const std::vector<std::pair<std::string, std::vector<std::string>>> table = {
    { "model", { "file", "units", "metres_per_unit", "up" } },
    { "checkered-plane", { "size", "cells", "colors", "repeat" } },
    { "line-grid", { "size", "tile_m", "line_width_m" } },
    { "box", { "size", "color", "checker" } },
    { "text-card", { "size", "color", "ink", "lines", "first_baseline_m", "line_spacing", "margin_m" } },
    { "letter-chart", { "size", "color", "ink", "lines", "first_baseline_m", "line_spacing" } },
    { "screen", { "size", "color", "frame_size", "frame_color", "image", "ink", "lines", "first_baseline_m",
                  "line_spacing", "margin_m" } },
    { "text", { "ink", "lines", "line_spacing" } },
    { "landolt-ring", { "color", "ink", "gap_arcmin", "opening" } },
    { "ruler", { "size", "color", "ink" } },
  };
  for (const auto& e : table)
    if (e.first == type)
      return e.second;
  return none;
}

// Defaults that differ by type (the struct's are the text card's).
SceneObject defaultsFor(const std::string& type)
{
  SceneObject o;
  o.type = type;
  if (type == "letter-chart")
  {
    o.centred = true;
    o.lineSpacing = 1.6;
    o.firstBaselineM = 0.05;
  }
  else if (type == "screen")
  {
    o.size[0] = 0.34;
    o.size[1] = 0.20;
    o.color[0] = 0.93;
    o.color[1] = 0.95;
    o.color[2] = 0.97;
    o.ink[0] = 0.1;
    o.ink[1] = 0.2;
    o.ink[2] = 0.5;
    o.firstBaselineM = 0.03;
    o.lineSpacing = 2.125;
    o.marginM = 0.02;
  }
  else if (type == "text")
    o.firstBaselineM = 0;
  else if (type == "ruler")
  {
    o.size[0] = 0.3;
    o.size[1] = 0.04;
  }
  else if (type == "checkered-plane" || type == "line-grid")
  {
    o.size[0] = o.size[1] = 2;
  }
  else if (type == "box")
  {
    o.size[0] = o.size[1] = o.size[2] = 0.25;
    o.cells = 6;
  }
  return o;
}

void parseLines(JsonFields& f, SceneObject& o)
{
  const Json* v = f.get("lines");
  if (!v)
    return;
  if (!v->is_array())
    f.fail("lines", "expected an array of {\"text\", \"height_m\"}");
  for (size_t i = 0; i < v->size(); ++i)
  {
    const Json& e = (*v)[i];
    if (!e.is_object() || !e.contains("text") || !e["text"].is_string())
      f.fail("lines[" + std::to_string(i) + "]", "expected {\"text\": \"...\", \"height_m\": letter height}");
    SceneTextLine line;
    line.text = e["text"].get<std::string>();
    if (e.contains("height_m"))
    {
      const double h = e["height_m"].is_number() ? e["height_m"].get<double>() : NAN;
      if (!(h > 0 && h < 100))
        f.fail("lines[" + std::to_string(i) + "].height_m", "expected a letter height above 0 and below 100 m");
      line.heightM = h;
    }
    for (auto it = e.begin(); it != e.end(); ++it)
      if (it.key() != "text" && it.key() != "height_m")
        f.fail("lines[" + std::to_string(i) + "]." + it.key(), "unknown field (expected text, height_m)");
    o.lines.push_back(line);
  }
}

SceneObject parseObject(const Json& j, const std::string& where, const std::string& source)
{
  if (!j.is_object())
    throw LensError(source + ": " + where + ": expected a JSON object with a \"type\"");
  const auto tIt = j.find("type");
  if (tIt == j.end() || !tIt->is_string())
    throw LensError(source + ": " + where + ".type: missing (expected one of " + join(sceneObjectTypes()) + ")");
  const std::string type = tIt->get<std::string>();
  if (fieldsOf(type).empty())
    throw LensError(source + ": " + where + ".type: '" + type + "' is not an object type (expected one of " +
      join(sceneObjectTypes()) + ")");
  JsonFields f(j, where, source);
  f.get("type");
  SceneObject o = defaultsFor(type);
  o.name = f.string("name", "");
  f.numbers("position", o.position, 3, -kBig, kBig, "x, y, z in metres");
  f.numbers("rotation", o.rotationDeg, 3, -3600, 3600, "yaw, pitch, roll in degrees");
  const auto& allowed = fieldsOf(type);
  auto allows = [&](const char* k) { return std::find(allowed.begin(), allowed.end(), k) != allowed.end(); };
  if (allows("size"))
  {
    const int n = type == "box" ? 3 : 2;
    f.numbers("size", o.size, n, 1e-6, kBig, n == 3 ? "x, y, z extents in metres" : "width, height in metres");
  }
  if (allows("color"))
    f.color("color", o.color);
  if (type == "checkered-plane")
  {
    o.cells = static_cast<int>(f.number("cells", o.cells, 1, 4096, "checks per texture side"));
    f.colorPair("colors", o.colors);
    o.repeat = f.number("repeat", o.repeat, 1e-3, 1e6, "texture repeats across the plane");
  }
  if (type == "box")
  {
    if (const Json* c = f.get("checker"))
    {
      JsonFields cf(*c, where + ".checker", source);
      o.checker = true;
      o.cells = static_cast<int>(cf.number("cells", o.cells, 1, 4096, "checks per face side"));
      cf.colorPair("colors", o.colors);
      cf.finish("cells, colors");
    }
  }
  if (type == "line-grid")
  {
    o.tileM = f.number("tile_m", o.tileM, 1e-4, kBig, "metres");
    o.lineWidthM = f.number("line_width_m", o.lineWidthM, 1e-6, kBig, "metres");
    if (o.lineWidthM >= o.tileM)
      f.fail("line_width_m", "must be narrower than tile_m");
  }
  if (allows("ink"))
    f.color("ink", o.ink);
  if (allows("lines"))
    parseLines(f, o);
  if (allows("first_baseline_m"))
    o.firstBaselineM = f.number("first_baseline_m", o.firstBaselineM, -kBig, kBig, "metres below the top edge");
  if (allows("line_spacing"))
    o.lineSpacing = f.number("line_spacing", o.lineSpacing, 0, 100, "baseline to baseline, in letter heights");
  if (allows("margin_m"))
    o.marginM = f.number("margin_m", o.marginM, -kBig, kBig, "metres from the left edge");
  if (type == "screen")
  {
    f.numbers("frame_size", o.frameSize, 3, 1e-6, kBig, "housing x, y, z in metres");
    f.color("frame_color", o.frameColor);
    o.image = f.string("image", "");
  }
  if (type == "landolt-ring")
  {
    o.gapArcmin = f.number("gap_arcmin", o.gapArcmin, 0.1, 600, "the gap's angle from the eye, arcmin");
    o.opening = f.string("opening", o.opening);
    if (o.opening != "right" && o.opening != "up" && o.opening != "left" && o.opening != "down")
      f.fail("opening", "'" + o.opening + "': expected right, up, left or down");
    if (std::hypot(o.position[0], o.position[1], o.position[2]) < 0.05)
      f.fail("position", "a Landolt ring's size comes from its distance: put it at least 5 cm from the eye");
  }
  if (type == "text" && o.lines.empty())
    f.fail("lines", "a text object needs at least one line");
  if (type == "model")
  {
    o.file = f.string("file", "", true);
    if (o.file.empty())
      f.fail("file", "expected the path of a model file");
    o.units = f.string("units", "");
    if (!o.units.empty() && o.units != "m" && o.units != "cm" && o.units != "mm" && o.units != "in")
      f.fail("units", "'" + o.units + "': expected m, cm, mm or in");
    o.metresPerUnit = f.number("metres_per_unit", 0, 1e-9, 1e9, "metres per model unit");
    if (o.metresPerUnit > 0 && !o.units.empty())
      f.fail("metres_per_unit", "give units or metres_per_unit, not both");
    o.up = f.string("up", "");
    static const std::set<std::string> ups = { "", "x", "y", "z", "-x", "-y", "-z" };
    if (!ups.count(o.up))
      f.fail("up", "'" + o.up + "': expected x, y, z, -x, -y or -z");
  }
  f.finish("type, name, position, rotation" + (allowed.empty() ? std::string() : ", " + join(allowed)));
  return o;
}

SceneLight parseLight(const Json& j, const std::string& where, const std::string& source)
{
  JsonFields f(j, where, source);
  SceneLight l;
  l.type = f.string("type", "headlight");
  if (l.type != "headlight" && l.type != "directional" && l.type != "point")
    f.fail("type", "'" + l.type + "': expected headlight, directional or point");
  if (l.type != "headlight")
    f.numbers("position", l.position, 3, -kBig, kBig, "x, y, z in metres");
  if (l.type == "directional")
  {
    f.numbers("look", l.look, 3, -kBig, kBig, "x, y, z in metres: the light shines from position toward look");
    if (std::hypot(l.look[0] - l.position[0], l.look[1] - l.position[1], l.look[2] - l.position[2]) < 1e-9)
      f.fail("look", "the same point as position: no direction");
  }
  f.color("color", l.color);
  l.intensity = f.number("intensity", l.intensity, 0, 1000, "relative to a headlight's 1");
  f.finish(l.type == "headlight" ? "type, color, intensity"
                                 : l.type == "point" ? "type, position, color, intensity"
                                                     : "type, position, look, color, intensity");
  return l;
}

Json triple(const double* v)
{
  return Json::array({ v[0], v[1], v[2] });
}

Json pair(const double* v)
{
  return Json::array({ v[0], v[1] });
}
} // namespace

const std::vector<std::string>& sceneObjectTypes()
{
  static const std::vector<std::string> t = { "model", "checkered-plane", "line-grid", "box", "text-card",
    "letter-chart", "screen", "text", "landolt-ring", "ruler" };
  return t;
}

SceneDescription parseSceneText(const std::string& text, const std::string& source)
{
  Json j;
  try
  {
    j = Json::parse(text);
  }
  catch (const Json::parse_error& e)
  {
    throw LensError(source + ": not valid JSON (" + e.what() + ")");
  }
  JsonFields f(j, "", source);
  if (!f.has("format"))
    f.fail("format", "missing (expected \"lenssim-scene\")");
  const std::string format = f.string("format", "");
  if (format != "lenssim-scene")
    f.fail("format", "'" + format + "': expected \"lenssim-scene\"");
  const Json* ver = f.get("version");
  if (!ver)
    f.fail("version", "missing (expected " + std::to_string(kSceneFormatVersion) + ")");
  if (!ver->is_number_integer() || ver->get<long long>() < 1)
    f.fail("version", "expected a positive integer");
  if (ver->get<long long>() > kSceneFormatVersion)
    f.fail("version", std::to_string(ver->get<long long>()) + " is newer than this lenssim reads (" +
      std::to_string(kSceneFormatVersion) + "): update lenssim");
  SceneDescription s;
  s.name = f.string("name", "");
  s.description = f.string("description", "");
  f.color("background", s.background);
  if (const Json* cam = f.get("camera"))
  {
    JsonFields cf(*cam, "camera", source);
    cf.numbers("eye", s.eye, 3, -kBig, kBig, "x, y, z in metres");
    cf.numbers("look", s.look, 3, -kBig, kBig, "x, y, z in metres");
    s.fovHDeg = cf.number("fov_h_deg", 0, 1, 170, "horizontal field of view in degrees");
    if (cf.has("fov_h_deg") && s.fovHDeg < 1)
      cf.fail("fov_h_deg", "expected 1 to 170 degrees");
    if (std::hypot(s.look[0] - s.eye[0], s.look[1] - s.eye[1], s.look[2] - s.eye[2]) < 1e-9)
      cf.fail("look", "the same point as eye");
    cf.finish("eye, look, fov_h_deg");
  }
  if (const Json* lights = f.get("lights"))
  {
    if (!lights->is_array())
      f.fail("lights", "expected an array of lights");
    for (size_t i = 0; i < lights->size(); ++i)
      s.lights.push_back(parseLight((*lights)[i], "lights[" + std::to_string(i) + "]", source));
  }
  const Json* objects = f.get("objects");
  if (!objects)
    f.fail("objects", "missing (expected an array of objects)");
  if (!objects->is_array() || objects->empty())
    f.fail("objects", "expected a non-empty array of objects");
  for (size_t i = 0; i < objects->size(); ++i)
    s.objects.push_back(parseObject((*objects)[i], "objects[" + std::to_string(i) + "]", source));
  f.finish("format, version, name, description, background, camera, lights, objects");
  return s;
}

SceneDescription readSceneFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw LensError(path + ": cannot be opened for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseSceneText(ss.str(), path);
}

std::string writeSceneText(const SceneDescription& s)
{
  Json j;
  j["format"] = "lenssim-scene";
  j["version"] = kSceneFormatVersion;
  if (!s.name.empty())
    j["name"] = s.name;
  if (!s.description.empty())
    j["description"] = s.description;
  j["background"] = triple(s.background);
  Json cam = { { "eye", triple(s.eye) }, { "look", triple(s.look) } };
  if (s.fovHDeg > 0)
    cam["fov_h_deg"] = s.fovHDeg;
  j["camera"] = cam;
  if (!s.lights.empty())
  {
    Json ls = Json::array();
    for (const SceneLight& l : s.lights)
    {
      Json e = { { "type", l.type } };
      if (l.type != "headlight")
        e["position"] = triple(l.position);
      if (l.type == "directional")
        e["look"] = triple(l.look);
      e["color"] = triple(l.color);
      e["intensity"] = l.intensity;
      ls.push_back(e);
    }
    j["lights"] = ls;
  }
  Json objs = Json::array();
  for (const SceneObject& o : s.objects)
  {
    Json e = { { "type", o.type } };
    if (!o.name.empty())
      e["name"] = o.name;
    e["position"] = triple(o.position);
    e["rotation"] = triple(o.rotationDeg);
    const auto& allowed = fieldsOf(o.type);
    auto allows = [&](const char* k) { return std::find(allowed.begin(), allowed.end(), k) != allowed.end(); };
    if (allows("size"))
      e["size"] = o.type == "box" ? triple(o.size) : pair(o.size);
    if (allows("color"))
      e["color"] = triple(o.color);
    if (o.type == "checkered-plane")
    {
      e["cells"] = o.cells;
      e["colors"] = Json::array({ triple(o.colors[0]), triple(o.colors[1]) });
      e["repeat"] = o.repeat;
    }
    if (o.type == "box" && o.checker)
      e["checker"] = { { "cells", o.cells }, { "colors", Json::array({ triple(o.colors[0]), triple(o.colors[1]) }) } };
    if (o.type == "line-grid")
    {
      e["tile_m"] = o.tileM;
      e["line_width_m"] = o.lineWidthM;
    }
    if (allows("ink"))
      e["ink"] = triple(o.ink);
    if (allows("lines"))
    {
      Json ls = Json::array();
      for (const auto& l : o.lines)
        ls.push_back({ { "text", l.text }, { "height_m", l.heightM } });
      e["lines"] = ls;
    }
    if (allows("first_baseline_m"))
      e["first_baseline_m"] = o.firstBaselineM;
    if (allows("line_spacing"))
      e["line_spacing"] = o.lineSpacing;
    if (allows("margin_m"))
      e["margin_m"] = o.marginM;
    if (o.type == "screen")
    {
      e["frame_size"] = triple(o.frameSize);
      e["frame_color"] = triple(o.frameColor);
      if (!o.image.empty())
        e["image"] = o.image;
    }
    if (o.type == "landolt-ring")
    {
      e["gap_arcmin"] = o.gapArcmin;
      e["opening"] = o.opening;
    }
    if (o.type == "model")
    {
      e["file"] = o.file;
      if (!o.units.empty())
        e["units"] = o.units;
      if (o.metresPerUnit > 0)
        e["metres_per_unit"] = o.metresPerUnit;
      if (!o.up.empty())
        e["up"] = o.up;
    }
    objs.push_back(e);
  }
  j["objects"] = objs;
  return j.dump(2) + "\n";
}

void writeSceneFile(const std::string& path, const SceneDescription& scene)
{
  writeTextFile(path, writeSceneText(scene));
}
} // namespace lenssim
