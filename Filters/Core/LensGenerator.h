#pragma once
// Lens models from optics: a lens design, a wearer and an eye give, at every
// grid node, a wavefront and then a PSF (brief sections 4 to 6). This is what
// `lenssim make-lens` and the built-in lenses run. Plain C++.
#include "Distortion.h"
#include "LensDesign.h"
#include "LensModel.h"
#include "WavefrontPSF.h"

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace lenssim
{
enum class LensPreset
{
  Paper,
  SingleVision,
  Progressive,
  Eye,
  PowerMap
};
const char* lensPresetName(LensPreset p);
LensPreset parseLensPreset(const std::string& name); // throws LensError

struct LensGeneratorOptions
{
  LensPreset preset = LensPreset::Progressive;
  // Wearer and eye.
  bool rightEye = true;
  SphereCylinder eyeRx;                 // TABO axis as entered
  std::optional<SphereCylinder> lensRx; // TABO; empty = equal to eyeRx
  double pupilMm = 4.0;
  std::vector<double> wavelengthsNm{ 550.0 };
  double accommodationD = accommodationAmplitude(60.0);
  std::optional<double> fixationM; // empty = the eye focuses on each object
  ZernikeCoefficients zernikeExaminerUm; // as entered (examiner's view)
  double vertexMm = 12.0;
  double rotationCentreMm = 13.5;
  // Grid and sampling (empty = the preset's default).
  std::vector<double> hAnglesDeg, vAnglesDeg, depths;
  std::optional<DepthAxis> depthAxis;
  double pitchArcmin = 1.5;
  int psfSize = 0; // 0 = the preset's default (smallest that holds the blur)
  PSFModel model = PSFModel::Diffraction;
  // Presets.
  double paperErrorD = 5.0;
  double paperNearM = 1.0;
  double paperFarM = 5.0;
  SphereCylinder singleVision; // TABO axis
  double index = 1.5;
  double baseCurveD = NAN;
  double addD = 2.0;
  double corridorMm = 14.0;
  double insetMm = 2.5;
  ProgressiveStyle design = ProgressiveStyle::Soft;
  // Distortion (brief section 8): the lens material's Abbe number (with
  // `index`), prescribed prism (wearer's frame of this eye) and the thinning
  // prism (base down, prism diopters). Presets with a spectacle lens get a
  // deviation map (format version 2); `deviationMap = false` leaves it out.
  double abbe = 58;
  double prismD = 0, prismBaseDeg = 0;
  double thinningPrismD = 0;
  bool deviationMap = true;
  std::string powerMapPath;
  // Parallel threads for the PSFs (0 = all cores).
  int threads = 0;
};

// Everything the generator decided at one node, for reports and tests.
struct NodeOptics
{
  double accommodationD = 0;
  glm::dmat2 zonePower{ 0.0 }; // lens zone beyond prescription (wearer's frame)
  glm::dmat2 focusError{ 0.0 }; // at 550 nm
  bool covered = true;          // false outside a measured power map
};

// The design behind the options (presets paper and eye have no lens: zero).
std::unique_ptr<LensDesign> makeDesign(const LensGeneratorOptions& o);
// How the lens the options describe deviates lines of sight at a wavelength.
LensDeviation::Options deviationOptions(const LensGeneratorOptions& o, const LensDesign& design, double wavelengthNm);
// Whether the preset has a spectacle lens (and so distortion).
bool hasSpectacleLens(LensPreset p);
// The thinning prism `auto` stands for: two thirds of the add, base down.
inline double autoThinningPrism(double addD) { return 2.0 * addD / 3.0; }
// The wearer's focus at one gaze and object vergence (from the centre of
// rotation, D), as in brief section 5.
NodeOptics nodeOptics(const LensGeneratorOptions& o, const LensDesign& design, double hDeg, double vDeg,
  double objectVergenceD);

// Builds the whole model. `progress` (may be empty) gets (done, total).
// Sampling is checked at every node: when the PSF window cannot hold the
// blur, LensError says which node and what size or pitch would. `design`:
// the one makeDesign(o) gives, when the caller has it already (a progressive
// design is a surface solve); null makes it here.
LensModel generateLens(const LensGeneratorOptions& o, std::vector<std::string>* warnings = nullptr,
  const std::function<void(size_t, size_t)>& progress = {}, const LensDesign* design = nullptr);

// "1", "-20,0,20" or "start:stop:step" (stop included).
std::vector<double> parseAxisList(const std::string& text, const std::string& option);
// "j=um,j=um" in OSA indices.
ZernikeCoefficients parseZernikeList(const std::string& text);
} // namespace lenssim
