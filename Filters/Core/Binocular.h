#pragma once
// Two eyes behind a spectacle pair (Documentation/Optics.md, "Both eyes").
// Plain C++.
//
// The head frame: origin at the cyclopean point (between the two centres of
// rotation), x to the head's right, y up, z back (the head looks along -z).
// Each eye's centre of rotation is ipd/2 to either side along x. The lenses
// sit in the frame, fixed to the head: an eye looking at a near point turns
// inward and looks through a nasal point of its lens, which is what a
// progressive lens's inset is for.
#include "Distortion.h"
#include "ImageFile.h"
#include "LensModel.h"

#include <glm/glm.hpp>

namespace lenssim
{
struct HeadFrame
{
  glm::dvec3 origin{ 0.0 };
  glm::dvec3 right{ 1, 0, 0 }, up{ 0, 1, 0 }, back{ 0, 0, 1 };
  glm::dvec3 toWorld(glm::dvec3 h) const { return origin + h.x * right + h.y * up + h.z * back; }
  glm::dvec3 toHead(glm::dvec3 w) const
  {
    const glm::dvec3 d = w - origin;
    return { glm::dot(d, right), glm::dot(d, up), glm::dot(d, back) };
  }
};

// The head at the cyclopean point `eye`, looking at `look`, +y up (as the
// one-eye camera: its view-up is +y).
HeadFrame headFrame(const double eye[3], const double look[3]);
// An eye's centre of rotation in the world.
glm::dvec3 eyeCentre(const HeadFrame& head, double ipdMm, bool rightEye);

// Where one eye looks to see the fixation point, through its lens.
struct Gaze
{
  glm::dvec2 objectTangents{ 0.0 }; // of the fixation from this eye (head axes; x right, y up)
  glm::dvec2 eyeTangents{ 0.0 };    // the line of sight through the lens that sees it
  glm::dvec2 lensPointMm{ 0.0 };    // where that line crosses the lens (lens coordinates)
  glm::dvec2 prismD{ 0.0 };         // 100 (t' - t) there: prism diopters, toward the apex
  double distanceM = 0;             // fixation to centre of rotation
  bool converged = true;
};
// `lens` may be null (no lens: the eye looks straight at it; `leverMm` then
// places the lens point it would cross).
Gaze gazeAt(const DeviationModel* lens, const HeadFrame& head, glm::dvec3 eyeCentreWorld, glm::dvec3 fixationWorld,
  double leverMm = 25.5);

// The mirror image of a lens model about the vertical midline: the left
// eye's lens from the right eye's. Horizontal angles change sign, each PSF
// flips left to right, the deviation map's horizontal component changes
// sign. Whatever eye aberrations were baked into the PSFs are mirrored too.
LensModel mirroredLens(const LensModel& lens);

// Dubois's least-squares red-cyan anaglyph (E. Dubois, "A projection method
// to generate anaglyph stereo images", ICASSP 2001): linear-light RGB of
// both eyes in, linear-light RGB out (clamped to 0..1). Red comes from the
// left eye, green and blue from the right.
PlanarImage duboisAnaglyph(const PlanarImage& leftLinear, const PlanarImage& rightLinear);
// Left eye's picture on the left, the right's on the right, `gapPx` apart
// (for parallel free viewing), in `background`.
PlanarImage sideBySide(const PlanarImage& left, const PlanarImage& right, int gapPx, float background = 0);
} // namespace lenssim
