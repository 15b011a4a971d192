#include "StudyFile.h"

#include "JsonFields.h"
#include "LensError.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace lenssim
{
namespace fs = std::filesystem;
namespace
{
constexpr size_t kMaxJobs = 1000000;

std::string joinNames(const std::vector<std::string>& v)
{
  std::string s;
  for (size_t i = 0; i < v.size(); ++i)
    s += (i ? ", " : "") + v[i];
  return s;
}

// Names become parts of folder names: letters, digits, '.', '-', '_'.
bool goodName(const std::string& n)
{
  if (n.empty() || n.size() > 64 || n[0] == '.' || n[0] == '-')
    return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_'))
      return false;
  return true;
}

std::string valueText(const Json& v)
{
  if (v.is_string())
    return v.get<std::string>();
  if (v.is_boolean())
    return v.get<bool>() ? "true" : "false";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v.get<double>());
  return buf;
}

// A path in the study, relative to the study file's folder; it must exist.
std::string resolvePath(const std::string& studyPath, const std::string& p, const std::string& field,
  const std::string& source)
{
  if (p.empty())
    throw LensError(source + ": " + field + ": an empty path");
  fs::path full = fs::path(p).is_absolute() ? fs::path(p) : fs::absolute(fs::path(studyPath).parent_path() / p);
  full = full.lexically_normal();
  std::error_code ec;
  if (!fs::exists(full, ec))
    throw LensError(source + ": " + field + ": '" + p + "' does not exist (looked for " + full.string() + ")");
  return full.string();
}

// One value, a list of values, or for numbers {"from", "to", "step"} (to
// included): the values a lens parameter takes.
std::vector<Json> parameterValues(const Json& v, const StudyLensParameter& p, const std::string& where,
  const std::string& source)
{
  auto fail = [&](const std::string& what) { throw LensError(source + ": " + where + ": " + what); };
  auto check = [&](const Json& e) {
    const std::string kind = p.kind;
    if (kind == "number")
    {
      if (!e.is_number())
        fail("expected a number (" + std::string(p.help) + "), a list of them or {\"from\", \"to\", \"step\"}");
      const double d = e.get<double>();
      if (!std::isfinite(d) || d < p.lo || d > p.hi)
      {
        std::ostringstream s;
        s << "expected " << p.lo << " to " << p.hi << " (" << p.help << "), got " << d;
        fail(s.str());
      }
    }
    else if (kind == "boolean")
    {
      if (!e.is_boolean())
        fail("expected true or false (" + std::string(p.help) + ") or a list of them");
    }
    else if (!e.is_string() || e.get<std::string>().empty())
      fail("expected a string (" + std::string(p.help) + ") or a list of them");
    else if (*p.choices)
    {
      const std::string all = std::string("|") + p.choices + "|";
      if (all.find("|" + e.get<std::string>() + "|") == std::string::npos)
        fail("'" + e.get<std::string>() + "': expected " + p.help);
    }
    return e;
  };
  std::vector<Json> out;
  if (v.is_array())
  {
    if (v.empty())
      fail("an empty list (give at least one value)");
    for (const Json& e : v)
      out.push_back(check(e));
  }
  else if (v.is_object())
  {
    if (std::string(p.kind) != "number")
      fail("a range {\"from\", \"to\", \"step\"} is for numbers only");
    JsonFields r(v, where, source);
    const double from = r.number("from", NAN, -1e9, 1e9, p.help);
    const double to = r.number("to", NAN, -1e9, 1e9, p.help);
    const double step = r.number("step", NAN, 1e-9, 1e9, "a positive step");
    r.finish("from, to, step");
    if (!std::isfinite(from) || !std::isfinite(to) || !std::isfinite(step))
      fail("a range needs from, to and step");
    if (to < from)
      fail("a range's to is below its from");
    const double n = std::floor((to - from) / step + 1e-9) + 1;
    if (n > 10000)
      fail("a range of more than 10000 values");
    for (int i = 0; i < static_cast<int>(n); ++i)
    {
      // Rounded to 12 significant digits so that 0.1 steps read as typed.
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.12g", from + i * step);
      out.push_back(check(Json(std::strtod(buf, nullptr))));
    }
  }
  else
    out.push_back(check(v));
  // Each value once: a repeated one would make two jobs of one.
  for (size_t i = 0; i < out.size(); ++i)
    for (size_t k = 0; k < i; ++k)
      if (out[i] == out[k])
        fail("the value " + valueText(out[i]) + " is given twice");
  return out;
}

const std::set<std::string> kPresets = { "progressive", "single-vision", "paper", "eye" };

void readLensEntry(const Json& j, size_t index, const Study& study, std::vector<StudyLens>& out,
  std::set<std::string>& names)
{
  const std::string where = "lenses[" + std::to_string(index) + "]";
  JsonFields f(j, where, study.source);
  const std::string name = f.string("name", "", true);
  if (!goodName(name))
    f.fail("name", "'" + name + "': use letters, digits, '.', '-' and '_' (up to 64, not starting with '.' or '-')");
  if (!names.insert(name).second)
    f.fail("name", "'" + name + "' names two lenses");
  const Json* path = f.get("path");
  const Json* preset = f.get("preset");
  if (path && preset)
    f.fail("path", "give a path (a lens folder) or a preset with parameters, not both");
  if (path)
  {
    if (!path->is_string())
      f.fail("path", "expected a string (a lens folder or lens.json, relative to the study file)");
    StudyLens l;
    l.entry = l.key = name;
    l.where = where;
    l.path = resolvePath(study.source, path->get<std::string>(), where + ".path", study.source);
    l.params = { { "path", l.path } };
    f.finish("name, path");
    out.push_back(l);
    return;
  }
  if (!preset)
    f.fail("preset", "missing (expected progressive, single-vision, paper or eye; or give a path)");
  if (!preset->is_string() || !kPresets.count(preset->get<std::string>()))
    f.fail("preset", "expected progressive, single-vision, paper or eye");
  // The parameters' value lists, in table order.
  std::vector<std::pair<const StudyLensParameter*, std::vector<Json>>> lists;
  std::vector<std::string> expected = { "name", "preset" };
  for (const auto& p : studyLensParameters())
  {
    expected.push_back(p.name);
    if (const Json* v = f.get(p.name))
      lists.push_back({ &p, parameterValues(*v, p, where + "." + p.name, study.source) });
  }
  f.finish(joinNames(expected));
  size_t count = 1;
  for (const auto& l : lists)
  {
    count *= l.second.size();
    if (count > kMaxJobs)
      f.fail(l.first->name, "the lists make more than " + std::to_string(kMaxJobs) + " lenses");
  }
  for (size_t k = 0; k < count; ++k)
  {
    StudyLens l;
    l.entry = name;
    l.key = name;
    l.where = where;
    l.params = { { "preset", preset->get<std::string>() } };
    size_t rest = k;
    // The first parameter varies slowest, as nested loops in table order.
    std::vector<size_t> pick(lists.size());
    for (size_t i = lists.size(); i-- > 0;)
    {
      pick[i] = rest % lists[i].second.size();
      rest /= lists[i].second.size();
    }
    for (size_t i = 0; i < lists.size(); ++i)
    {
      const Json& v = lists[i].second[pick[i]];
      l.params[lists[i].first->name] = v;
      if (lists[i].second.size() > 1)
      {
        l.swept[lists[i].first->name] = v;
        l.key += "_" + std::string(lists[i].first->name) + "-" + valueText(v);
      }
    }
    out.push_back(l);
  }
}

const std::set<std::string> kMethods = { "auto", "direct", "fft", "lowrank", "adaptive" };
const std::set<std::string> kModes = { "gather", "scatter", "layered" };

// "WxH", 16 to 4096 pixels a side; false for anything else.
bool parseSizeText(const std::string& text, std::pair<int, int>& wh)
{
  int w = 0, h = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 16 || h < 16 || w > 4096 || h > 4096)
    return false;
  wh = { w, h };
  return true;
}

std::array<double, 3> triple(JsonFields& f, const std::string& key)
{
  std::array<double, 3> v{};
  f.numbers(key, v.data(), 3, -1e6, 1e6, "x, y, z in metres");
  return v;
}
} // namespace

const std::vector<StudyLensParameter>& studyLensParameters()
{
  static const std::vector<StudyLensParameter> table = {
    { "add_D", "number", 0.25, 4.0, "progressive: addition, D (make-lens --add)" },
    { "corridor_mm", "number", 6, 30, "progressive: corridor length, mm (--corridor-mm)" },
    { "inset_mm", "number", -8, 8, "progressive: near-zone inset, mm (--inset-mm)" },
    { "design", "string", 0, 0, "progressive: soft or hard (--design)", "soft|hard" },
    { "thinning_prism_D", "number", 0, 10, "progressive: base-down thinning prism, prism D (--thinning-prism)" },
    { "sphere_D", "number", -30, 30, "single-vision: sphere beyond the distance correction, D (--sphere)" },
    { "cylinder_D", "number", -10, 10, "single-vision: cylinder, D (--cylinder)" },
    { "axis_deg", "number", 0, 180, "single-vision: cylinder axis, TABO degrees (--axis)" },
    { "eye_rx", "string", 0, 0, "the wearer's refraction S,C,AXIS (--eye-rx)" },
    { "eye", "string", 0, 0, "right or left (--eye)", "right|left" },
    { "age_years", "number", 0, 120, "the wearer's age, years (--age)" },
    { "pupil_mm", "number", 1, 9, "pupil diameter, mm (--pupil-mm)" },
    { "material", "string", 0, 0, "cr39, polycarbonate, 1.67 or 1.74 (--material)", "cr39|polycarbonate|1.67|1.74" },
    { "index", "number", 1.3, 2.0, "refractive index n_d (--index)" },
    { "abbe", "number", 15, 100, "Abbe number V_d (--abbe)" },
    { "rgb", "boolean", 0, 0, "three wavelengths, 610/550/465 nm (--rgb)" },
    { "pitch_arcmin", "number", 0.1, 20, "angular size of one PSF sample, arcmin (--pitch-arcmin)" },
    { "h_angles_deg", "string", 0, 0, "horizontal grid angles: V, a comma list or start:stop:step (--h-angles)" },
    { "v_angles_deg", "string", 0, 0, "vertical grid angles, as h_angles_deg (--v-angles)" },
    { "depths", "string", 0, 0, "depth planes in the preset's depth unit, as h_angles_deg (--depths)" },
  };
  return table;
}

const std::vector<std::pair<std::string, std::string>>& studyOutputs()
{
  static const std::vector<std::pair<std::string, std::string>> list = {
    { "blurred.png", "the view through the lens (sRGB)" },
    { "blurred.exr", "the same in linear light (float)" },
    { "original.png", "the view as rendered, sharp" },
    { "distorted.png", "through the lens, sharp (lenses with a deviation map)" },
    { "depth.exr", "metres along each ray" },
    { "depth-bands.png", "the depth-band picture with its legend" },
    { "psf-slices.png", "the PSF slices" },
    { "summary.json", "the job's parameters and figures" },
    { "video.mp4", "views with a head path: the path's video (H.264)" },
  };
  return list;
}

std::string stableHash(const std::string& text)
{
  uint64_t h = 14695981039346656037ull; // the FNV offset basis
  for (unsigned char c : text)
  {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::vector<std::string> depthBandNames(const std::vector<double>& edges)
{
  auto m = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%gm", v);
    return std::string(buf);
  };
  std::vector<std::string> names;
  if (edges.empty())
    return { "all" };
  names.push_back("under_" + m(edges.front()));
  for (size_t i = 1; i < edges.size(); ++i)
  {
    std::string lo = m(edges[i - 1]);
    lo.pop_back(); // "0.6_to_2m"
    names.push_back(lo + "_to_" + m(edges[i]));
  }
  names.push_back("over_" + m(edges.back()));
  return names;
}

Study readStudy(const std::string& path, const std::string& version)
{
  Study s;
  s.source = path;
  const Json j = readJsonFile(path);
  JsonFields f(j, "", path);
  const std::string format = f.string("format", "", true);
  if (format != "lenssim-study")
    f.fail("format", "'" + format + "' is not \"lenssim-study\"");
  const double v = f.number("version", NAN, 1, 1e6, "the study format version");
  if (!std::isfinite(v))
    f.fail("version", "missing (expected " + std::to_string(kStudyFormatVersion) + ")");
  if (v != std::floor(v))
    f.fail("version", "expected a whole number");
  if (v > kStudyFormatVersion)
    f.fail("version", std::to_string(static_cast<int>(v)) + " is newer than this lenssim reads (" +
      std::to_string(kStudyFormatVersion) + "); update lenssim");
  s.name = f.string("name", fs::path(path).stem().string());
  if (!goodName(s.name))
    f.fail("name", "'" + s.name + "': use letters, digits, '.', '-' and '_'");
  s.distortion = f.boolean("distortion", true);

  // Lenses.
  const Json* lenses = f.get("lenses");
  if (!lenses || !lenses->is_array() || lenses->empty())
    f.fail("lenses", "missing or empty (expected a list of lenses: {\"name\", \"preset\", parameters} or {\"name\", \"path\"})");
  std::set<std::string> lensNames;
  for (size_t i = 0; i < lenses->size(); ++i)
    readLensEntry((*lenses)[i], i, s, s.lenses, lensNames);
  for (const auto& p : studyLensParameters())
    for (const auto& l : s.lenses)
      if (l.swept.contains(p.name))
      {
        s.sweptParameters.push_back(p.name);
        break;
      }

  // Scenes.
  if (const Json* scenes = f.get("scenes"))
  {
    if (!scenes->is_array() || scenes->empty())
      f.fail("scenes", "expected a non-empty list of scenes (\"builtin:NAME\", a path, or {\"name\", \"scene\"})");
    std::set<std::string> names;
    for (size_t i = 0; i < scenes->size(); ++i)
    {
      const std::string where = "scenes[" + std::to_string(i) + "]";
      const Json& e = (*scenes)[i];
      StudyScene sc;
      std::string spec;
      if (e.is_string())
        spec = e.get<std::string>();
      else
      {
        JsonFields sf(e, where, path);
        spec = sf.string("scene", "", true);
        sc.name = sf.string("name", "");
        sf.finish("name, scene");
      }
      const std::string builtin = "builtin:";
      if (spec.compare(0, builtin.size(), builtin) == 0)
      {
        sc.spec = spec;
        if (sc.name.empty())
          sc.name = spec.substr(builtin.size());
      }
      else
      {
        sc.spec = resolvePath(path, spec, where + (e.is_string() ? "" : ".scene"), path);
        if (sc.name.empty())
          sc.name = fs::path(spec).stem().string();
      }
      if (!goodName(sc.name))
        throw LensError(path + ": " + where + ".name: '" + sc.name + "': use letters, digits, '.', '-' and '_'");
      if (!names.insert(sc.name).second)
        throw LensError(path + ": " + where + ": the name '" + sc.name + "' names two scenes (give each a \"name\")");
      s.scenes.push_back(sc);
    }
  }
  else
    s.scenes.push_back({ "optometry", "builtin:optometry" });

  // Views.
  if (const Json* views = f.get("views"))
  {
    if (!views->is_array() || views->empty())
      f.fail("views", "expected a non-empty list of views ({\"name\", \"eye_m\", \"look_m\", \"fov_h_deg\", \"camera\", \"path\", \"fps\"})");
    std::set<std::string> names;
    for (size_t i = 0; i < views->size(); ++i)
    {
      const std::string where = "views[" + std::to_string(i) + "]";
      JsonFields vf((*views)[i], where, path);
      StudyView view;
      view.name = vf.string("name", "", true);
      if (!goodName(view.name))
        vf.fail("name", "'" + view.name + "': use letters, digits, '.', '-' and '_'");
      if (!names.insert(view.name).second)
        vf.fail("name", "'" + view.name + "' names two views");
      if (vf.has("eye_m"))
        view.eyeM = triple(vf, "eye_m");
      if (vf.has("look_m"))
        view.lookM = triple(vf, "look_m");
      if (view.eyeM && view.lookM && *view.eyeM == *view.lookM)
        vf.fail("look_m", "the look point is the eye point");
      if (vf.has("fov_h_deg"))
        view.fovHDeg = vf.number("fov_h_deg", 60, 1, 170, "horizontal field of view, degrees");
      view.camera = vf.string("camera", "");
      const std::string p = vf.string("path", "");
      if (!p.empty())
        view.path = resolvePath(path, p, where + ".path", path);
      view.fps = static_cast<int>(vf.number("fps", 25, 1, 240, "frames per second of a head path's video"));
      vf.finish("name, eye_m, look_m, fov_h_deg, camera, path, fps");
      s.views.push_back(view);
    }
  }
  else
    s.views.push_back(StudyView{});

  // Sizes, methods, modes.
  auto strings = [&](const char* key, std::vector<std::string> fallback, const std::set<std::string>& allowed,
                   const std::string& expected) {
    const Json* v = f.get(key);
    if (!v)
      return fallback;
    if (!v->is_array() || v->empty())
      f.fail(key, "expected a non-empty list (" + expected + ")");
    std::vector<std::string> out;
    for (size_t i = 0; i < v->size(); ++i)
    {
      const Json& e = (*v)[i];
      const std::string at = std::string(key) + "[" + std::to_string(i) + "]";
      if (!e.is_string() || (!allowed.empty() && !allowed.count(e.get<std::string>())))
        throw LensError(path + ": " + at + ": expected " + expected);
      for (const auto& o : out)
        if (o == e.get<std::string>())
          throw LensError(path + ": " + at + ": '" + o + "' is given twice");
      out.push_back(e.get<std::string>());
    }
    return out;
  };
  const auto sizes = strings("sizes", { "512x512" }, {}, "sizes \"WxH\", 16 to 4096 pixels a side");
  std::vector<std::pair<int, int>> wh;
  for (size_t i = 0; i < sizes.size(); ++i)
  {
    wh.emplace_back();
    if (!parseSizeText(sizes[i], wh.back()))
      throw LensError(path + ": sizes[" + std::to_string(i) + "]: '" + sizes[i] + "': expected \"WxH\", 16 to 4096 pixels a side");
  }
  const auto methods = strings("methods", { "auto" }, kMethods, "auto, direct, fft, lowrank or adaptive");
  s.tolerance = f.number("tolerance", 0.0, 1e-9, 1.0, "relative to the brightest colour");
  const auto modes = strings("modes", { "gather" }, kModes, "gather, scatter or layered");
  std::set<std::string> outputNames;
  std::string outputList;
  for (const auto& o : studyOutputs())
  {
    outputNames.insert(o.first);
    outputList += (outputList.empty() ? "" : ", ") + o.first;
  }
  s.outputs = strings("outputs", { "blurred.png", "summary.json" }, outputNames, "outputs among " + outputList);
  if (const Json* b = f.get("depth_bands_m"))
  {
    bool ok = b->is_array() && !b->empty() && b->size() <= 8;
    for (size_t i = 0; ok && i < b->size(); ++i)
      ok = (*b)[i].is_number() && (*b)[i].get<double>() > 0 && (*b)[i].get<double>() < 1e6 &&
        (i == 0 || (*b)[i].get<double>() > (*b)[i - 1].get<double>());
    if (!ok)
      f.fail("depth_bands_m", "expected 1 to 8 increasing distances in metres (the edges between depth bands)");
    s.depthBandEdgesM = b->get<std::vector<double>>();
  }

  // The jobs: the product, or an explicit list over the named entries.
  struct Pick
  {
    std::vector<size_t> lenses;
    size_t scene, view;
    std::pair<int, int> size;
    std::string method, mode;
  };
  std::vector<Pick> picks;
  if (const Json* jobs = f.get("jobs"))
  {
    if (!jobs->is_array() || jobs->empty())
      f.fail("jobs", "expected a non-empty list of jobs ({\"lens\", \"scene\", \"view\", \"size\", \"method\", \"mode\"})");
    for (size_t i = 0; i < jobs->size(); ++i)
    {
      const std::string where = "jobs[" + std::to_string(i) + "]";
      JsonFields jf((*jobs)[i], where, path);
      Pick p;
      const std::string lens = jf.string("lens", "", true);
      for (size_t k = 0; k < s.lenses.size(); ++k)
        if (s.lenses[k].entry == lens || s.lenses[k].key == lens)
          p.lenses.push_back(k);
      if (p.lenses.empty())
        jf.fail("lens", "'" + lens + "' is not the name of a lens of the study");
      auto named = [&](const char* key, const auto& list) {
        const std::string n = jf.string(key, list.size() == 1 ? list[0].name : "", list.size() != 1);
        for (size_t k = 0; k < list.size(); ++k)
          if (list[k].name == n)
            return k;
        jf.fail(key, "'" + n + "' is not the name of one of the study's " + key + "s");
      };
      p.scene = named("scene", s.scenes);
      p.view = named("view", s.views);
      const std::string size = jf.string("size", sizes[0]);
      if (!parseSizeText(size, p.size))
        jf.fail("size", "'" + size + "': expected \"WxH\", 16 to 4096 pixels a side");
      p.method = jf.string("method", methods[0]);
      if (!kMethods.count(p.method))
        jf.fail("method", "expected auto, direct, fft, lowrank or adaptive");
      p.mode = jf.string("mode", modes[0]);
      if (!kModes.count(p.mode))
        jf.fail("mode", "expected gather, scatter or layered");
      jf.finish("lens, scene, view, size, method, mode");
      picks.push_back(p);
    }
  }
  else
  {
    const double total = static_cast<double>(s.lenses.size()) * s.scenes.size() * s.views.size() * wh.size() *
      methods.size() * modes.size();
    if (total > kMaxJobs)
      throw LensError(path + ": the study makes " + std::to_string(static_cast<long long>(total)) +
        " jobs; the limit is " + std::to_string(kMaxJobs));
    std::vector<size_t> all(s.lenses.size());
    for (size_t k = 0; k < all.size(); ++k)
      all[k] = k;
    for (size_t sc = 0; sc < s.scenes.size(); ++sc)
      for (size_t vw = 0; vw < s.views.size(); ++vw)
        for (const auto& size : wh)
          for (const auto& m : methods)
            for (const auto& mo : modes)
              picks.push_back({ all, sc, vw, size, m, mo });
  }
  f.finish("format, version, name, lenses, scenes, views, sizes, methods, modes, tolerance, outputs, distortion, "
           "depth_bands_m, jobs");
  for (const auto& p : picks)
    if (p.method == "adaptive" && !(s.tolerance > 0))
      f.fail("tolerance", "method adaptive needs the study's \"tolerance\" (the largest error allowed, relative to "
                          "the brightest colour; e.g. 1e-3)");

  // Lens first, then scene, view, size, method, mode: one row per lens of
  // the contact sheet, in the study's order.
  for (size_t li = 0; li < s.lenses.size(); ++li)
    for (const auto& p : picks)
    {
      if (std::find(p.lenses.begin(), p.lenses.end(), li) == p.lenses.end())
        continue;
      StudyJob job;
      job.lens = li;
      job.scene = p.scene;
      job.view = p.view;
      job.width = p.size.first;
      job.height = p.size.second;
      job.method = p.method;
      if (p.method == "adaptive" || p.method == "auto")
        job.tolerance = s.tolerance;
      job.mode = p.mode;
      s.jobs.push_back(job);
      if (s.jobs.size() > kMaxJobs)
        throw LensError(path + ": the study makes more than " + std::to_string(kMaxJobs) + " jobs");
    }

  // Keys name what varies; hashes cover everything.
  std::set<size_t> scenesUsed, viewsUsed;
  std::set<std::pair<int, int>> sizesUsed;
  std::set<std::string> methodsUsed, modesUsed;
  for (const auto& job : s.jobs)
  {
    scenesUsed.insert(job.scene);
    viewsUsed.insert(job.view);
    sizesUsed.insert({ job.width, job.height });
    methodsUsed.insert(job.method);
    modesUsed.insert(job.mode);
  }
  std::set<std::string> hashes;
  for (auto& job : s.jobs)
  {
    const StudyView& view = s.views[job.view];
    Json vj = { { "name", view.name } };
    if (view.eyeM)
      vj["eye_m"] = *view.eyeM;
    if (view.lookM)
      vj["look_m"] = *view.lookM;
    if (view.fovHDeg)
      vj["fov_h_deg"] = *view.fovHDeg;
    if (!view.camera.empty())
      vj["camera"] = view.camera;
    if (!view.path.empty())
    {
      vj["path"] = view.path;
      vj["fps"] = view.fps;
    }
    job.params = { { "lenssim", version }, { "lens", s.lenses[job.lens].params },
      { "scene", s.scenes[job.scene].spec }, { "view", vj }, { "size_px", { job.width, job.height } },
      { "method", job.method }, { "mode", job.mode }, { "distortion", s.distortion },
      { "depth_bands_m", s.depthBandEdgesM }, { "outputs", s.outputs } };
    // Only where it applies, so studies without one keep their hashes.
    if (job.tolerance > 0)
      job.params["tolerance"] = job.tolerance;
    job.hash = stableHash(job.params.dump());
    if (!hashes.insert(job.hash).second)
      throw LensError(path + ": two jobs have the same parameters (lens " + s.lenses[job.lens].key + ", scene " +
        s.scenes[job.scene].name + ", view " + view.name + "); list each job once");
    job.key = s.lenses[job.lens].key;
    if (scenesUsed.size() > 1)
      job.key += "__" + s.scenes[job.scene].name;
    if (viewsUsed.size() > 1)
      job.key += "__" + view.name;
    if (sizesUsed.size() > 1)
      job.key += "__" + std::to_string(job.width) + "x" + std::to_string(job.height);
    if (methodsUsed.size() > 1)
      job.key += "__" + job.method;
    if (modesUsed.size() > 1)
      job.key += "__" + job.mode;
    job.hash = job.hash.substr(0, 12);
  }
  return s;
}
} // namespace lenssim
