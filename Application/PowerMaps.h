#pragma once
// What lens designers look at: maps of mean add power (spherical equivalent
// beyond the distance prescription) and of cylinder across the lens, with
// iso-lines every 0.5 D and a legend, made with VTK (contour filter, colour
// map) and saved as PNG: `lenssim make-lens ... --maps DIR`.
#include "Distortion.h"
#include "ImageFile.h"
#include "LensGenerator.h"

#include <vtkSmartPointer.h>

#include <map>
#include <optional>

#include <string>

class vtkImageData;
class vtkRenderWindow;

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

// One map as a picture: `field` (a 2D image over lens millimetres, wearer's
// view) on the perceptual colour scale from minValue to maxValue, iso-lines
// every isoStep, axes, the marks, `title` and a colour bar in `unit`.
// Rendered in `window`, a lensMapWindow() that a call's maps share (a new
// window is a new GL context, which compiles its shaders again: most of what
// a map cost), or in a window of its own if null.
PlanarImage renderLensMap(vtkRenderWindow* window, vtkImageData* field, double maxValue, const std::string& title,
  const MapMarks& marks, double minValue = 0, double isoStep = 0.5, const char* unit = "D");
vtkSmartPointer<vtkRenderWindow> lensMapWindow();

// The distortion maps of a lens over 40 x 40 mm about the prism reference
// point into `folder`: prism.png, magnification.png, anisotropy.png,
// motion-gain.png, swim.png (brief section 8); returns the figures as a line.
// `design` (may be null) says what is clear zone and what periphery; the
// maps render in `window` (a lensMapWindow()), or in one of their own.
std::string writeDistortionMaps(const DeviationModel& d, const LensDesign* design, const std::string& folder,
  const std::map<std::string, std::string>& metadata, const MapMarks& marks = {}, vtkRenderWindow* window = nullptr);
} // namespace lenssim
