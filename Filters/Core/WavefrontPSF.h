#pragma once
// From wavefront to PSF (brief section 4): Fourier optics with FFTW, or ray
// optics for --geometric. Plain C++.
//
// Orientation: a ray through pupil point x leaves at angle grad W(x) (the
// stationary point of the forward transform), drawn in the PSF picture with
// +x to the right and +y up (row numbers grow downwards).
#include "ImageFile.h"
#include "Zernike.h"

#include <glm/glm.hpp>

namespace lenssim
{
struct Wavefront
{
  double pupilDiameterMm = 4.0;
  glm::dmat2 focusError{ 0.0 }; // D, W = x^T E x / 2 (wearer's frame)
  ZernikeCoefficients zernikeUm; // further terms in micrometres, wearer's frame, over the pupil radius
};

struct PSFSampling
{
  double pitchRad = 0;
  int width = 0;
  int height = 0;
};

enum class PSFModel
{
  Diffraction, // |FFT(pupil)|^2
  Geometric    // ray spot diagram, no diffraction
};

// The largest angular diameter (rad) of the geometric blur: twice the largest
// wavefront slope over the pupil.
double geometricBlurDiameterRad(const Wavefront& w);

// Details of one computation, for tests and reports.
struct PSFComputation
{
  int oversampling = 1; // fine samples per output sample (odd)
  int fftSize = 0;      // 0 for the geometric model
  double pupilSamples = 0; // across the pupil diameter
};

// A one-channel PSF picture, normalised to sum 1, sampled by area: each
// output sample integrates the intensity over its cell. The diffraction model
// computes at a fine pitch that resolves the pupil's band limit and bins it.
PlanarImage computePSF(const Wavefront& w, double wavelengthNm, const PSFSampling& sampling, PSFModel model,
  PSFComputation* details = nullptr);
} // namespace lenssim
