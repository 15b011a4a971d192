#include "CommandMakeLens.h"
#include "CommandLine.h"

#include "Distortion.h"
#include "LensError.h"
#include "LensGenerator.h"
#include "LensManifest.h"
#include "PowerMaps.h"
#include "Progress.h"

#include <chrono>
#include <iostream>
#include <memory>

namespace lenssim
{
namespace
{
struct MakeLensCli
{
  std::string preset;
  std::string out;
  std::string eye = "right";
  std::string eyeRx = "0,0,180";
  std::string lensRx;
  double pupil = 4.0;
  double wavelength = 550.0;
  bool rgb = false;
  double age = -1;
  double accommodation = -1;
  std::string focus = "best";
  std::string zernike;
  double vertex = 12.0;
  double rotationCentre = 13.5;
  std::string hAngles, vAngles, depths, depthAxis;
  double pitch = 1.5;
  int psfSize = 0;
  bool geometric = false;
  double sphere = 0, cylinder = 0, axis = 180;
  double index = 1.5;
  double baseCurve = NAN;
  double add = 2.0, corridor = 14.0, inset = 2.5;
  std::string design = "soft";
  double abbe = 58;
  std::string material, prism, thinningPrism;
  double nearM = 1.0;
  std::string powerMap;
  std::string maps;
  int threads = 0;
};

LensGeneratorOptions toOptions(const MakeLensCli& c, CLI::App& cmd)
{
  LensGeneratorOptions o;
  o.preset = c.powerMap.empty() ? parseLensPreset(c.preset) : LensPreset::PowerMap;
  if (!c.powerMap.empty() && c.preset != "progressive" && !c.preset.empty() && c.preset != "power-map")
    throw LensError("--power-map builds the lens from a measured map; it cannot be combined with preset '" +
      c.preset + "'");
  o.powerMapPath = c.powerMap;
  o.rightEye = c.eye == "right";
  o.eyeRx = parseSphereCylinder(c.eyeRx, "--eye-rx");
  if (!c.lensRx.empty())
    o.lensRx = parseSphereCylinder(c.lensRx, "--lens-rx");
  o.pupilMm = c.pupil;
  if (c.rgb && cmd.count("--wavelength-nm"))
    throw LensError("--rgb and --wavelength-nm contradict each other: --rgb means 610, 550 and 465 nm");
  o.wavelengthsNm = c.rgb ? std::vector<double>{ 610, 550, 465 } : std::vector<double>{ c.wavelength };
  if (c.age >= 0 && c.accommodation >= 0)
    throw LensError("give --age or --accommodation-D, not both");
  o.accommodationD = c.accommodation >= 0 ? c.accommodation
                                          : accommodationAmplitude(c.age >= 0 ? c.age : 60.0);
  if (c.focus != "best")
  {
    const std::string prefix = "fixed:";
    if (c.focus.compare(0, prefix.size(), prefix) != 0)
      throw LensError("--focus '" + c.focus + "': expected best or fixed:METRES");
    char* end = nullptr;
    const std::string v = c.focus.substr(prefix.size());
    const double m = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !(m > 0))
      throw LensError("--focus '" + c.focus + "': METRES must be a positive distance");
    o.fixationM = m;
  }
  if (!c.zernike.empty())
    o.zernikeExaminerUm = parseZernikeList(c.zernike);
  o.vertexMm = c.vertex;
  o.rotationCentreMm = c.rotationCentre;
  if (!c.hAngles.empty())
    o.hAnglesDeg = parseAxisList(c.hAngles, "--h-angles");
  if (!c.vAngles.empty())
    o.vAnglesDeg = parseAxisList(c.vAngles, "--v-angles");
  if (!c.depths.empty())
    o.depths = parseAxisList(c.depths, "--depths");
  if (!c.depthAxis.empty())
    o.depthAxis = c.depthAxis == "distance_m" ? DepthAxis::DistanceM : DepthAxis::VergenceD;
  o.pitchArcmin = c.pitch;
  o.psfSize = c.psfSize;
  o.model = c.geometric ? PSFModel::Geometric : PSFModel::Diffraction;
  o.singleVision = { c.sphere, c.cylinder, c.axis };
  o.index = c.index;
  o.baseCurveD = c.baseCurve;
  o.addD = c.add;
  o.corridorMm = c.corridor;
  o.insetMm = c.inset;
  o.paperNearM = c.nearM;
  o.design = parseProgressiveStyle(c.design);
  // --material sets index and Abbe number; explicit --index / --abbe win.
  if (!c.material.empty())
  {
    const LensMaterial mat = parseLensMaterial(c.material);
    o.index = mat.index;
    o.abbe = mat.abbe;
  }
  if (cmd.count("--index"))
    o.index = c.index;
  if (cmd.count("--abbe"))
    o.abbe = c.abbe;
  if (!c.prism.empty())
  {
    const Prism p = parsePrism(c.prism, "--prism");
    o.prismD = p.amountD;
    o.prismBaseDeg = p.baseDeg;
  }
  if (!c.thinningPrism.empty())
  {
    if (c.thinningPrism == "auto")
      o.thinningPrismD = autoThinningPrism(o.addD);
    else
    {
      char* end = nullptr;
      o.thinningPrismD = std::strtod(c.thinningPrism.c_str(), &end);
      if (*end != '\0' || !(o.thinningPrismD >= 0 && o.thinningPrismD <= 10))
        throw LensError("--thinning-prism '" + c.thinningPrism + "': expected auto or 0 to 10 prism diopters");
    }
  }
  o.threads = c.threads;
  return o;
}
} // namespace

void addMakeLensCommand(CLI::App& app, int& exitCode, const std::string& commandLine)
{
  auto c = std::make_shared<MakeLensCli>();
  CLI::App* cmd = app.add_subcommand("make-lens",
    "Generate a lens model (format v1) from optics: wavefront, then PSF by Fourier optics.\n"
    "Presets: paper (the paper's test lens: 5 D error at 5 m, 3 x 3 directions 20 deg apart, perfect\n"
    "vision at --near-m), single-vision, progressive, eye (no spectacle lens). Distances are from the\n"
    "eye's centre of rotation; angles are the wearer's view (x right, y up).");
  cmd->add_option("PRESET", c->preset, "paper | single-vision | progressive | eye")
    ->check(CLI::IsMember({ "paper", "single-vision", "progressive", "eye", "power-map" }));
  cmd->add_option("--out", c->out, "output folder (written whole, replacing an older one)")->required();
  auto* g = "Wearer";
  cmd->add_option("--eye", c->eye, "right | left (default right; the nose is at -x for the right eye)")
    ->check(CLI::IsMember({ "right", "left" }))
    ->group(g);
  cmd->add_option("--eye-rx", c->eyeRx, "the wearer's refraction S,C,AXIS (D, D, TABO deg; default plano)")->group(g);
  cmd->add_option("--lens-rx", c->lensRx,
       "the lens's distance prescription S,C,AXIS (default: equal to --eye-rx, i.e. corrected)")
    ->group(g);
  cmd->add_option("--pupil-mm", c->pupil, "pupil diameter in mm (default 4)")->group(g);
  cmd->add_option("--wavelength-nm", c->wavelength, "wavelength in nm for one-channel PSFs (default 550)")->group(g);
  cmd->add_flag("--rgb", c->rgb, "three channels at 610/550/465 nm with the eye's longitudinal chromatic aberration")
    ->group(g);
  cmd->add_option("--age", c->age, "age in years, sets the amplitude of accommodation (Hofstetter; default 60)")
    ->check(numberIn(0.0, 120.0))
    ->group(g);
  cmd->add_option("--accommodation-D", c->accommodation, "amplitude of accommodation in D (instead of --age)")
    ->check(numberIn(0.0, 20.0))
    ->group(g);
  cmd->add_option("--focus", c->focus,
       "best: the eye accommodates to each object; fixed:METRES: it keeps the accommodation that makes a\n"
       "fixation point at that distance in the view centre sharp (default best)")
    ->group(g);
  cmd->add_option("--zernike", c->zernike,
       "extra eye aberrations j=um,... (OSA/ANSI indices, examiner's view, micrometres over the --pupil-mm pupil)")
    ->group(g);
  cmd->add_option("--vertex-mm", c->vertex, "lens back vertex to cornea in mm (default 12)")->group(g);
  cmd->add_option("--rotation-centre-mm", c->rotationCentre, "cornea to the eye's centre of rotation in mm (default 13.5)")
    ->group(g);
  g = "Grid and sampling";
  cmd->add_option("--h-angles", c->hAngles, "horizontal angles in deg: V, a comma list, or start:stop:step (stop included)")
    ->group(g);
  cmd->add_option("--v-angles", c->vAngles, "vertical angles in deg, as --h-angles")->group(g);
  cmd->add_option("--depths", c->depths, "depth planes in the unit of --depth-axis, as --h-angles")->group(g);
  cmd->add_option("--depth-axis", c->depthAxis, "distance_m | vergence_D (default: the preset's)")
    ->check(CLI::IsMember({ "distance_m", "vergence_D" }))
    ->group(g);
  cmd->add_option("--pitch-arcmin", c->pitch, "angular size of one PSF sample in arcmin (default 1.5)")->group(g);
  cmd->add_option("--psf-size", c->psfSize,
       "PSF width and height in samples (default: paper 80; others the smallest odd size that holds the blur)")
    ->group(g);
  cmd->add_flag("--geometric", c->geometric, "ray-optics PSFs without diffraction")->group(g);
  cmd->add_option("--threads", c->threads, "threads (default: all cores)")->check(wholeNumberIn(0, 256))->group(g);
  g = "Presets";
  cmd->add_option("--near-m", c->nearM, "paper: distance of the perfect-vision plane in m (default 1)")->group(g);
  cmd->add_option("--sphere", c->sphere, "single-vision: sphere beyond the distance correction, D")->group(g);
  cmd->add_option("--cylinder", c->cylinder, "single-vision: cylinder, D")->group(g);
  cmd->add_option("--axis", c->axis, "single-vision: cylinder axis, TABO degrees")->check(numberIn(0.0, 180.0))->group(g);
  g = "Lens material and prism (distortion)";
  cmd->add_option("--index", c->index,
       "refractive index n_d of the lens material (default 1.5; single-vision also uses it for its\n"
       "oblique astigmatism)")->check(numberIn(1.3, 2.0))->group(g);
  cmd->add_option("--abbe", c->abbe, "Abbe number V_d of the lens material (default 58): colour fringes, and with\n"
       "--rgb the lens's own chromatic power")->check(numberIn(15.0, 100.0))->group(g);
  cmd->add_option("--material", c->material, "cr39 (1.498, 58) | polycarbonate (1.586, 30) | 1.67 (32) | 1.74 (33): sets\n"
       "--index and --abbe; explicit --index or --abbe win")
    ->check(CLI::IsMember({ "cr39", "polycarbonate", "1.67", "1.74" }))->group(g);
  cmd->add_option("--prism", c->prism, "prescribed prism AMOUNT,BASE_DEG: prism diopters and the base direction in this\n"
       "eye's wearer's frame (0 = +x, 90 up, 180 -x, 270 down; the image moves toward the apex)")->group(g);
  cmd->add_option("--thinning-prism", c->thinningPrism,
       "progressive: base-down thinning prism in prism diopters, or auto (2/3 of the add); default none")->group(g);
  g = "Presets";
  cmd->add_option("--base-curve", c->baseCurve, "single-vision: front surface power in D (default best form, Vogel's rule)")
    ->group(g);
  cmd->add_option("--add", c->add, "progressive: addition in D (default 2)")->group(g);
  cmd->add_option("--corridor-mm", c->corridor, "progressive: corridor length in mm (default 14)")->group(g);
  cmd->add_option("--inset-mm", c->inset, "progressive: near-zone inset toward the nose in mm (default 2.5)")->group(g);
  cmd->add_option("--design", c->design,
       "progressive: soft (narrower clear zones, gentler lateral cylinder) | hard (wider zones, steeper\n"
       "cylinder); the surface is solved from these weight maps (Documentation/Optics.md; default soft)")
    ->check(CLI::IsMember({ "soft", "hard" }))
    ->group(g);
  cmd->add_option("--power-map", c->powerMap,
       "FILE.csv with x_mm,y_mm,sphere_D,cylinder_D,axis_deg (plus cylinder, wearer's view, origin at the prism\n"
       "reference point): build the grid of a measured lens instead of a preset")
    ->check(CLI::ExistingFile)
    ->group(g);
  cmd->add_option("--maps", c->maps,
    "also write maps of mean add power and cylinder across the lens (iso-lines every 0.5 D) as PNG into DIR");
  cmd->callback([c, cmd, &exitCode, commandLine]() {
    if (c->preset.empty() && c->powerMap.empty())
      throw LensError("make-lens needs a PRESET (paper, single-vision, progressive, eye) or --power-map FILE");
    LensGeneratorOptions o = toOptions(*c, *cmd);
    std::vector<std::string> warnings;
    const auto t0 = std::chrono::steady_clock::now();
    LensModel lens;
    // Made once: the lens and its maps share it (a progressive's surface solve).
    const auto design = makeDesign(o);
    {
      Progress bar("make-lens " + std::string(lensPresetName(o.preset)));
      lens = generateLens(o, &warnings, [&bar](size_t d, size_t t) { bar.update(d, t); }, design.get());
    }
    for (const auto& w : warnings)
      std::cerr << "warning: " << w << "\n";
    saveLensModel(lens, c->out);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "make-lens: wrote " << c->out << "/lens.json: " << lens.nh() << " x " << lens.nv() << " x "
              << lens.nd() << " nodes, PSFs " << lens.psfs.back().width << " x " << lens.psfs.back().height
              << " at " << *lens.psfPitchArcmin << " arcmin, " << lens.channels() << " channel(s), in " << s
              << " s\n";
    if (!c->maps.empty())
      std::cout << writePowerMaps(o, *design, c->maps, commandLine) << "\n";
    exitCode = 0;
  });
}
} // namespace lenssim
