#pragma once
// Ground truth for defocus with occlusion: the scene rendered from many
// points of the pupil with sheared view frusta that keep the focus plane
// fixed, averaged in linear light (accumulation rendering: geometric optics,
// occlusion exact). It holds for a lens whose blur does not vary across the
// field: the eye alone, focused at `focusM`, compared with a lens model made
// with geometric PSFs and the same fixed focus (`eyeLensForGroundTruth`).
#include "LensGenerator.h"
#include "Simulator.h"

namespace lenssim
{
struct GroundTruthOptions
{
  double pupilMm = 4.0;
  double focusM = 1.0;
  int samples = 128; // points of the pupil, area-uniform (Fermat spiral)
};

// The accumulation image (linear RGB) of the simulator's scene and camera.
PlanarImage renderGroundTruth(Simulator& sim, const GroundTruthOptions& o);

// The eye alone as a lens model that models the same optics: geometric
// PSFs, accommodation fixed for `focusM`, the projection centre as the
// pupil's centre (vertex and rotation-centre distances 0), depth planes
// every 1/8 D from 0 to `maxVergenceD`.
LensGeneratorOptions eyeLensForGroundTruth(const GroundTruthOptions& o, double maxVergenceD, double pitchArcmin);
} // namespace lenssim
