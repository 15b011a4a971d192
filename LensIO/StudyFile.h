#pragma once
// The study file (`format: "lenssim-study"`, Documentation/Studies.md): the
// lenses, scenes, views, sizes, methods and modes of a sweep, and what each
// job writes. The jobs are their product, or an explicit list. Plain C++:
// this reads and checks the file and expands it into jobs with readable keys
// and hashes of their full parameters; `lenssim sweep` runs them.
#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace lenssim
{
constexpr int kStudyFormatVersion = 1;

// One lens of the study after its parameter lists and ranges are expanded.
struct StudyLens
{
  std::string entry;  // the lens entry's name
  std::string key;    // readable: entry plus the swept values, "prog_add_D-2_design-hard"
  std::string path;   // a lens folder or lens.json (absolute); empty when generated
  // Generated lenses: "preset" and the parameters as given (one value each),
  // in the order of the parameter table (studyLensParameters()).
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  // The swept parameters' values (name -> value), for the results' columns.
  nlohmann::ordered_json swept = nlohmann::ordered_json::object();
  std::string where; // "lenses[1]": how messages name its entry
};

struct StudyScene
{
  std::string name;
  std::string spec; // builtin:NAME, or an absolute path (model or scene file)
};

// A viewpoint: the scene's own camera, a file camera, an eye and look
// point, or a head path (a video of the path).
struct StudyView
{
  std::string name = "default";
  std::optional<std::array<double, 3>> eyeM, lookM;
  std::optional<double> fovHDeg;
  std::string camera; // a model file's camera, name or index
  std::string path;   // a head path file (absolute)
  int fps = 25;
};

struct StudyJob
{
  size_t lens = 0, scene = 0, view = 0;
  int width = 512, height = 512;
  std::string method = "auto", mode = "gather";
  double tolerance = 0; // the study's, where it applies (adaptive and auto jobs); else 0
  std::string key;  // readable: the parts that vary across the study, joined by "__"
  std::string hash; // 16 hex digits of FNV-1a over params
  nlohmann::ordered_json params; // everything that decides the job's outputs
  std::string folder() const { return key + "-" + hash; }
};

struct Study
{
  std::string source; // the file, as given
  std::string name;
  std::vector<StudyLens> lenses;
  std::vector<StudyScene> scenes;
  std::vector<StudyView> views;
  std::vector<StudyJob> jobs;
  std::vector<std::string> outputs; // file names each job writes
  bool distortion = true;
  // adaptive (and auto) jobs: the largest error allowed relative to the
  // brightest colour (render --tolerance); 0 = none.
  double tolerance = 0;
  std::vector<double> depthBandEdgesM{ 0.6, 2.0 }; // bands of the per-band figures
  std::vector<std::string> sweptParameters;        // lens parameters with more than one value, table order
};

// The lens parameters a study may set or sweep, with their make-lens option.
struct StudyLensParameter
{
  const char* name;
  const char* kind; // "number", "string", "boolean"
  double lo, hi;    // numbers
  const char* help; // unit and meaning, for messages and documentation
  const char* choices = ""; // strings: the values allowed, "a|b|c" ("" = any, checked later)
};
const std::vector<StudyLensParameter>& studyLensParameters();
// What a job may write (outputs), with a line each.
const std::vector<std::pair<std::string, std::string>>& studyOutputs();

// Reads, checks and expands a study file. Throws LensError naming the file
// and the field. `version` goes into every job's hash.
Study readStudy(const std::string& path, const std::string& version);

// FNV-1a 64 as 16 hex digits: stable across machines and compilers.
std::string stableHash(const std::string& text);
// The names of the depth bands the edges make: "under_0.6m", "0.6_to_2m", "over_2m".
std::vector<std::string> depthBandNames(const std::vector<double>& edgesM);
} // namespace lenssim
