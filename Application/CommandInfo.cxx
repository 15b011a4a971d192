#include "CommandInfo.h"
#include "CommandLine.h"
#include "Distortion.h"

#include "LensManifest.h"
#include "LensSource.h"
#include "PSFMoments.h"
#include "PixelPSF.h"

#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

namespace lenssim
{
namespace
{
struct InfoOptions
{
  std::string lens;
  bool json = false;
  int display = 0;
  double fovH = 0;
  double eps = 1e-4;
  std::string scale = "local";
};

std::string joinNumbers(const std::vector<double>& v)
{
  std::ostringstream s;
  for (size_t i = 0; i < v.size(); ++i)
  {
    s << (i ? ", " : "") << v[i];
  }
  return s.str();
}

constexpr double kRadToArcmin = 180.0 * 60.0 / M_PI;

int runInfo(const InfoOptions& o)
{
  std::vector<std::string> warnings;
  const LensModel lens = loadLens(o.lens, &warnings);
  for (const auto& w : warnings)
  {
    std::cerr << "warning: " << w << "\n";
  }
  const char* chanNames[] = { "R", "G", "B" };

  Json j = Json::object();
  j["lens"] = o.lens;
  j["name"] = lens.name;
  j["description"] = lens.description;
  j["format"] = kLensFormatName;
  j["version"] = lens.deviation ? 2 : 1;
  j["horizontal_angles_deg"] = lens.hAnglesDeg;
  j["vertical_angles_deg"] = lens.vAnglesDeg;
  j["depth_axis"] = depthAxisName(lens.depthAxis);
  j["depths"] = lens.depths;
  j["channels"] = lens.channels();
  if (lens.psfPitchArcmin)
    j["psf_pitch_arcmin"] = *lens.psfPitchArcmin;
  if (lens.psfExtentMm)
    j["psf_extent_mm"] = *lens.psfExtentMm;
  if (lens.projectionDistanceMm)
    j["projection_distance_mm"] = *lens.projectionDistanceMm;
  if (lens.wavelengthsNm)
    j["wavelengths_nm"] = *lens.wavelengthsNm;
  if (lens.pupilMm)
    j["pupil_mm"] = *lens.pupilMm;
  if (!lens.provenance.is_null())
    j["provenance"] = lens.provenance;
  if (!lens.unknownKeys.empty())
    j["unknown_keys"] = lens.unknownKeys;
  if (lens.deviation)
  {
    // Over lens points within 20 mm of the prism reference point, through
    // the middle channel of the stored map.
    const DeviationMap& d = *lens.deviation;
    const SampledDeviation dev(d, d.channels() / 2);
    const DistortionFigures f = distortionFigures(dev, nullptr);
    Json dj = Json::object();
    dj["directions"] = Json::array({ d.hAnglesDeg.size(), d.vAnglesDeg.size() });
    dj["reach_deg"] = Json::array({ d.hAnglesDeg.front(), d.hAnglesDeg.back(), d.vAnglesDeg.front(), d.vAnglesDeg.back() });
    dj["wavelengths_nm"] = d.wavelengthsNm;
    dj["lever_mm"] = d.leverMm;
    dj["fitting_cross_y_mm"] = d.fittingCrossYMm;
    dj["largest_prism_D"] = f.maxPrismD;
    dj["magnification"] = Json::array({ f.minMagnification, f.maxMagnification });
    dj["largest_anisotropy"] = f.maxAnisotropy;
    dj["largest_motion_gain"] = f.maxMotionGainClear;
    dj["largest_swim"] = f.maxSwimClear;
    j["deviation"] = dj;
  }

  Json nodes = Json::array();
  for (size_t node = 0; node < lens.nodeCount(); ++node)
  {
    size_t h, v, d;
    lens.nodeCoords(node, h, v, d);
    const PSFImage& psf = lens.psfs[node];
    const double pitchArcmin = lens.samplePitchRad(node) * kRadToArcmin;
    Json e = Json::object();
    e["h"] = h;
    e["v"] = v;
    e["d"] = d;
    e["horizontal_angle_deg"] = lens.hAnglesDeg[h];
    e["vertical_angle_deg"] = lens.vAnglesDeg[v];
    e["depth"] = lens.depths[d];
    e["file"] = lens.files[node];
    e["width"] = psf.width;
    e["height"] = psf.height;
    e["channels"] = psf.channels;
    e["pitch_arcmin"] = pitchArcmin;
    Json radii = Json::array();
    for (int c = 0; c < psf.channels; ++c)
    {
      radii.push_back(psfMoments(psf, c).rmsRadius * pitchArcmin);
    }
    e["rms_radius_arcmin"] = radii;
    nodes.push_back(e);
  }
  j["nodes"] = nodes;

  std::unique_ptr<PixelPSFGrid> grid;
  if (o.display > 0)
  {
    DisplayGeometry display;
    display.width = o.display;
    display.fovHDeg = o.fovH;
    PixelPSFOptions po;
    po.eps = o.eps;
    po.scale = o.scale == "uniform" ? PSFScale::Uniform : PSFScale::Local;
    grid = std::make_unique<PixelPSFGrid>(makePixelPSFs(lens, display, po));
    double minKept = 1, maxScale = 0;
    for (size_t n = 0; n < grid->nodeCount(); ++n)
    {
      minKept = std::min(minKept, grid->energyKept[n]);
      maxScale = std::max({ maxScale, grid->scaleX[n], grid->scaleY[n] });
    }
    Json p = Json::object();
    p["display_width_px"] = o.display;
    p["fov_h_deg"] = o.fovH;
    p["psf_eps"] = o.eps;
    p["psf_scale"] = psfScaleName(po.scale);
    p["support_width_px"] = grid->width;
    p["support_height_px"] = grid->height;
    p["max_pixels_per_sample"] = maxScale;
    p["min_energy_kept"] = minKept;
    j["pixel_psfs"] = p;
  }

  if (o.json)
  {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::cout << "lens:        " << lens.name << "  (" << o.lens << ")\n";
  if (!lens.description.empty())
    std::cout << "description: " << lens.description << "\n";
  std::cout << "format:      " << kLensFormatName << " version " << j["version"].get<int>() << "\n";
  if (lens.deviation)
  {
    const Json& dj = j["deviation"];
    std::cout << "deviation:   " << dj["directions"][0] << " x " << dj["directions"][1] << " directions over "
              << dj["reach_deg"][0] << " to " << dj["reach_deg"][1] << " deg, " << lens.deviation->channels()
              << " wavelength(s); lens " << dj["lever_mm"] << " mm before the centre of rotation, fitting cross "
              << dj["fitting_cross_y_mm"] << " mm above the prism reference point\n"
              << "  within 20 mm of the prism reference point: largest prism " << dj["largest_prism_D"].get<double>()
              << " prism D, magnification " << dj["magnification"][0].get<double>() << " to "
              << dj["magnification"][1].get<double>() << ", largest anisotropy "
              << dj["largest_anisotropy"].get<double>() << ", largest swim " << dj["largest_swim"].get<double>() << "\n";
  }
  else
    std::cout << "deviation:   none (no distortion)\n";
  std::cout << "horizontal angles (deg): " << joinNumbers(lens.hAnglesDeg) << "  [" << lens.nh() << "]\n";
  std::cout << "vertical angles (deg):   " << joinNumbers(lens.vAnglesDeg) << "  [" << lens.nv() << "]\n";
  std::cout << "depths (" << depthAxisName(lens.depthAxis) << "):      " << joinNumbers(lens.depths) << "  ["
            << lens.nd() << "]\n";
  if (lens.psfPitchArcmin)
    std::cout << "sampling:    " << *lens.psfPitchArcmin << " arcmin per PSF sample\n";
  else if (lens.psfExtentMm)
    std::cout << "sampling:    PSF images " << *lens.psfExtentMm << " mm wide at "
              << *lens.projectionDistanceMm << " mm\n";
  else
    std::cout << "sampling:    from each file's header, at " << *lens.projectionDistanceMm << " mm\n";
  std::cout << "channels:    " << lens.channels() << (lens.channels() == 3 ? " (R, G, B)" : " (every colour)")
            << "\n";
  if (lens.wavelengthsNm)
    std::cout << "wavelengths (nm): " << joinNumbers(*lens.wavelengthsNm) << "\n";
  if (lens.pupilMm)
    std::cout << "pupil:       " << *lens.pupilMm << " mm\n";
  if (!lens.provenance.is_null())
    std::cout << "provenance:  " << lens.provenance.dump() << "\n";
  if (!lens.unknownKeys.empty())
    std::cout << "unknown keys (kept): " << lens.unknownKeys.dump() << "\n";
  std::cout << "nodes: " << lens.nodeCount() << "\n";
  std::cout << "   h   v   d   h(deg)   v(deg)    depth      size  ch  pitch(')  RMS radius (arcmin)\n";
  for (const auto& e : nodes)
  {
    std::ostringstream radius;
    for (size_t c = 0; c < e["rms_radius_arcmin"].size(); ++c)
    {
      radius << (c ? "  " : "") << (e["rms_radius_arcmin"].size() == 3 ? chanNames[c] : "")
             << (e["rms_radius_arcmin"].size() == 3 ? " " : "") << std::fixed << std::setprecision(3)
             << e["rms_radius_arcmin"][c].get<double>();
    }
    std::ostringstream size;
    size << e["width"].get<int>() << "x" << e["height"].get<int>();
    std::cout << std::setw(4) << e["h"].get<int>() << std::setw(4) << e["v"].get<int>() << std::setw(4)
              << e["d"].get<int>() << std::setw(9) << e["horizontal_angle_deg"].get<double>()
              << std::setw(9) << e["vertical_angle_deg"].get<double>() << std::setw(9)
              << e["depth"].get<double>() << std::setw(10) << size.str() << std::setw(4)
              << e["channels"].get<int>() << std::setw(10) << std::setprecision(4)
              << e["pitch_arcmin"].get<double>() << "  " << radius.str() << "\n";
  }
  if (grid)
  {
    const Json& p = j["pixel_psfs"];
    std::cout << "pixel PSFs for a display " << o.display << " px wide, " << o.fovH << " deg field ("
              << p["psf_scale"].get<std::string>() << " scale, eps " << o.eps
              << "): support " << grid->width << " x " << grid->height << " px; up to "
              << p["max_pixels_per_sample"].get<double>() << " px per PSF sample; least energy kept "
              << p["min_energy_kept"].get<double>() << "\n";
  }
  return 0;
}
} // namespace

void addInfoCommand(CLI::App& app, int& exitCode)
{
  auto opts = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info",
    "Validate a lens model and print its axes, PSF sizes and channels, and per node the "
    "energy-weighted RMS radius about the centroid (arcmin).");
  cmd->add_option("LENS", opts->lens,
       "builtin:NAME, or the path of a lens.json or of the folder that holds it")
    ->required();
  cmd->add_flag("--json", opts->json, "print the same as JSON");
  auto* display = cmd->add_option("--display", opts->display,
    "also report the pixel PSF support for a display this many pixels wide");
  display->check(wholeNumberIn(1, 65536));
  auto* fov = cmd->add_option("--fov-h", opts->fovH,
    "horizontal field of view of that display in degrees (0 < F < 180); needs --display");
  fov->check(numberIn(1e-9, 179.999999999));
  display->needs(fov);
  fov->needs(display);
  cmd->add_option("--psf-eps", opts->eps,
       "fraction of each PSF's energy the common pixel support may drop (default 1e-4)")
    ->check(numberIn(0.0, 0.999999));
  cmd->add_option("--psf-scale", opts->scale,
       "local: exact scale at each node (default); uniform: the paper's single central scale")
    ->check(CLI::IsMember({ "local", "uniform" }));
  cmd->callback([opts, &exitCode]() { exitCode = runInfo(*opts); });
}
} // namespace lenssim
