#pragma once
// The lens model: a grid of point spread functions over horizontal angle,
// vertical angle and object depth (paper section 4.1). Plain C++, no VTK types.
//
// PSF images are pictures (row 0 = top of the visual field) stored planar:
// data[(c * height + row) * width + col]. Their centre is the geometric centre
// ((width-1)/2, (height-1)/2), see Documentation/Conventions.md.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ImageFile.h"

namespace lenssim
{
using Json = nlohmann::ordered_json;

enum class DepthAxis
{
  DistanceM, // depth planes are distances in metres, interpolated linearly in metres
  VergenceD  // depth planes are vergences in diopters (0 = infinity)
};
const char* depthAxisName(DepthAxis axis);

// A PSF picture: a planar float image plus, when the file itself says so, its
// sample spacing.
struct PSFImage : PlanarImage
{
  // Sample spacing in mm given by the file itself (a Zemax listing's header);
  // empty for ordinary images, whose pitch comes from the manifest.
  std::optional<double> spacingMm;

  PSFImage() = default;
  PSFImage(int w, int h, int c) : PlanarImage(w, h, c) {}
  explicit PSFImage(PlanarImage img) : PlanarImage(std::move(img)) {}
};

// Checks one PSF as the format requires and normalises each channel to sum 1:
// every sample finite; samples below zero by at most 1e-6 of the peak are set
// to zero, more negative ones are an error; each channel's sum non-zero.
// `where` names the file and node in the message.
void checkAndNormalisePSF(PSFImage& psf, const std::string& where);

// Format version 2's deviation map (Documentation/LensFormat.md): for each
// eye direction of its own regular grid (finer than the PSF nodes, so that its
// Jacobian is smooth), how the lens deviates the line of sight: the exit
// tangents minus the eye's tangents (dimensionless tangent units), one
// (dx, dy) pair per wavelength. The lever s and the fitting cross's height
// y_fc say where the line of sight crosses the lens, for the parallax.
struct DeviationMap
{
  double leverMm = 25.5;
  double fittingCrossYMm = 0;
  std::vector<double> hAnglesDeg; // strictly increasing, evenly spaced
  std::vector<double> vAnglesDeg;
  std::vector<double> wavelengthsNm; // one per (dx, dy) pair
  std::string file = "deviation.exr";
  // width nh, height nv, 2 nw channels (dx, dy per wavelength); a picture:
  // row 0 is the largest vertical angle.
  PlanarImage data;

  size_t channels() const { return wavelengthsNm.size(); }
  // dx or dy (component 0 or 1) of channel c at node (h, v).
  float at(size_t c, int component, size_t h, size_t v) const
  {
    return data.at(static_cast<int>(2 * c + component), static_cast<int>(vAnglesDeg.size() - 1 - v), static_cast<int>(h));
  }
};

struct LensModel
{
  std::string name;
  std::string description;
  std::vector<double> hAnglesDeg;
  std::vector<double> vAnglesDeg;
  DepthAxis depthAxis = DepthAxis::DistanceM;
  std::vector<double> depths; // in the unit of depthAxis

  // Sampling: either an angular pitch, or the paper's physical description
  // (width of each PSF image at a projection distance).
  std::optional<double> psfPitchArcmin;
  std::optional<double> psfExtentMm;
  std::optional<double> projectionDistanceMm;

  // Optional metadata, kept and written back.
  std::optional<std::vector<double>> wavelengthsNm;
  std::optional<double> pupilMm;
  Json provenance;   // null when absent
  Json unknownKeys;  // object of keys this version does not know, kept verbatim

  std::vector<PSFImage> psfs;     // one per node, index nodeIndex(h, v, d)
  std::vector<std::string> files; // manifest file names, same index
  // Per-node "psf_extent_mm" from the manifest's psfs entry (0 = none); it
  // sets that node's spacingMm on load. The writer emits it for nodes whose
  // spacing came from their file (Zemax listings), so nothing is lost.
  std::vector<double> nodeExtentMm;
  // Version 2: how the lens deviates each line of sight (distortion,
  // magnification, swim). Absent: no distortion (version 1).
  std::optional<DeviationMap> deviation;

  size_t nh() const { return hAnglesDeg.size(); }
  size_t nv() const { return vAnglesDeg.size(); }
  size_t nd() const { return depths.size(); }
  size_t nodeCount() const { return nh() * nv() * nd(); }
  size_t nodeIndex(size_t h, size_t v, size_t d) const { return (d * nv() + v) * nh() + h; }
  void nodeCoords(size_t node, size_t& h, size_t& v, size_t& d) const
  {
    h = node % nh();
    v = (node / nh()) % nv();
    d = node / (nh() * nv());
  }
  // The largest channel count over the nodes (1 or 3); a one-channel node
  // serves every colour.
  int channels() const;
  // Angular size of one PSF sample at this node, in radians (square samples).
  double samplePitchRad(size_t node) const;
  // "h=1 v=0 d=2 (psf_h1_v0_d2.exr)": how messages name a node.
  std::string describeNode(size_t node) const;
};

} // namespace lenssim
