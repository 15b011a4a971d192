#pragma once
// What lens designers look at: maps of mean add power (spherical equivalent
// beyond the distance prescription) and of cylinder across the lens, with
// iso-lines every 0.5 D and a legend, made with VTK (contour filter, colour
// map) and saved as PNG: `lenssim make-lens ... --maps DIR`.
#include "Distortion.h"
#include "LensGenerator.h"

#include <map>
#include <optional>

#include <string>

namespace lenssim
{
// Writes DIR/mean-add.png and DIR/cylinder.png (and DIR/power-maps.csv with the
// sampled values). Needs an X display (started privately if none).
// `design` is makeDesign(options).
std::string writePowerMaps(const LensGeneratorOptions& options, const LensDesign& design, const std::string& dir,
  const std::string& commandLine);
// What the maps mark: the prism reference point (always, the origin), the
// fitting cross and near reference point where the design has them, and
// the lens points of the grid's directions.
struct MapMarks
{
  std::optional<glm::dvec2> fittingCross, nearPoint;
  std::vector<glm::dvec2> nodes;
};

// The distortion maps of a lens over 40 x 40 mm about the prism reference
// point into `folder`: prism.png, magnification.png, anisotropy.png,
// motion-gain.png, swim.png (brief section 8); returns the figures as a line.
// `design` (may be null) says what is clear zone and what periphery.
std::string writeDistortionMaps(const DeviationModel& d, const LensDesign* design, const std::string& folder,
  const std::map<std::string, std::string>& metadata, const MapMarks& marks = {});
} // namespace lenssim
