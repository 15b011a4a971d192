#pragma once
// Warps a rendered frame (colour and depth over object directions, seen from
// the eye's centre of rotation) into eye directions through a lens
// (Distortion.h): what the eye sees through the lens, sharp. The
// depth-dependent blur then runs on the result as on any frame. Plain C++.
//
// Per output pixel (an eye direction t): the object direction is found along
// the deviated ray from the depth it meets (fixed-point iteration from the
// direction at infinity: depth looked up at the current object direction, the
// object direction recomputed for that depth; the parallax term is a few
// parts in a thousand, so it settles in two or three steps and stops at a
// change below 1e-3 pixel). Colour is averaged over the output pixel's
// footprint in the input (the map's Jacobian: a minified region averages
// several input pixels instead of aliasing). Depth is never interpolated: the
// nearest input pixel's value, so no depth appears that exists nowhere in the
// scene and an occlusion edge stays two-valued.
#include "DisplayGeometry.h"
#include "Distortion.h"
#include "ImageFile.h"

#include <array>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace lenssim
{
struct WarpStats
{
  double outsideShare = 0; // output pixels whose object direction falls outside the input
  int maxIterations = 0;   // of the depth fixed point (8 at most)
  double unsettledShare = 0; // pixels whose fixed point had not settled after 8 steps (they take the last depth)
  double maxFootprintPx = 0; // the largest input footprint (in input pixels) of one output pixel
};

// An allocator whose resize leaves new elements default-initialised (unset
// for glm's vectors and matrices): the plan's arrays are written whole, in
// parallel, right after. Zeroing them first took a third of making the plan
// at 768 x 768, on one thread (with every page fault of the 30 MB).
template <typename T>
struct WrittenAfter : std::allocator<T>
{
  template <typename U>
  struct rebind
  {
    using other = WrittenAfter<U>;
  };
  WrittenAfter() = default;
  template <typename U>
  WrittenAfter(const WrittenAfter<U>&) noexcept
  {
  }
  template <typename U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible<U>::value)
  {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args)
  {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

// What does not change from frame to frame while the lens and both
// geometries stay (the lens moves with the head): per output pixel and
// channel the exit tangents, and the footprint of the reference channel.
// Computing it is most of a warp's cost; a frame with a plan only finds each
// pixel's depth and samples.
struct WarpPlan
{
  DisplayGeometry input, output;
  double leverMm = 0;
  int channels = 0;                 // deviations: 1 (all colour channels) or one per channel
  std::vector<glm::dvec2, WrittenAfter<glm::dvec2>> exit;     // [channel][pixel] exit tangents
  std::vector<glm::dmat2, WrittenAfter<glm::dmat2>> footprint; // [pixel] input pixels per output pixel (columns: d/dcol, d/drow)
  // [pixel] how many colour samples its footprint takes across and down
  // (nu, nv: the ceiling of its width and height in input pixels, 1 to 16),
  // found with the plan (per frame they were a fifth of the warp). The
  // samples sit at footprint * ((a + 0.5) / nu - 0.5, (b + 0.5) / nv - 0.5)
  // from the pixel's place in the input.
  std::vector<std::array<uint8_t, 2>, WrittenAfter<std::array<uint8_t, 2>>> samples;
  double maxFootprintPx = 0; // the largest footprint side, in input pixels (WarpStats), to 1/1000 below
};
WarpPlan makeWarpPlan(const std::vector<const DeviationModel*>& perChannel, const DisplayGeometry& input,
  const DisplayGeometry& output);
void warpToEyeDirections(const WarpPlan& plan, const PlanarImage& colour, const PlanarImage& depth,
  PlanarImage& colourOut, PlanarImage& depthOut, WarpStats* stats = nullptr);
// For tests: how the warp starts output row `row`'s depth fixed point on
// the SIMD path in use: RayToObject's 11 doubles field by field, then the
// input columns and rows of the places at infinity, each W long
// ([field][column]; the reference channel's rays).
std::vector<double> warpRowRays(const WarpPlan& plan, int row);
// For tests: where a channel's rays through output row `row` meet the
// depths given per column, as input columns then rows (each W long), on the
// SIMD path in use (the dispersed channels' places; the depth step's too).
std::vector<double> warpRowPlaces(const WarpPlan& plan, int row, int channel, const std::vector<double>& depths);

// `colour` (any number of channels, linear) and `depth` (1 channel, metres
// from the centre of rotation, +inf allowed) share `input`'s geometry; the
// output has `output`'s. `perChannel` holds one LensDeviation per colour
// channel (dispersion) or one for all. Outside the input, colour and depth
// clamp to the nearest edge pixel (the convention for borders) and are
// counted in `outsideShare`.
void warpToEyeDirections(const PlanarImage& colour, const PlanarImage& depth, const DisplayGeometry& input,
  const std::vector<const DeviationModel*>& perChannel, const DisplayGeometry& output, PlanarImage& colourOut,
  PlanarImage& depthOut, WarpStats* stats = nullptr);

// The field of view (degrees) the input must be rendered with so that every
// eye direction of `output` finds its object direction inside it (the margin
// the deviation needs: a minus lens shows more of the world), for objects at
// infinity, plus `marginPx` output pixels.
double requiredInputFov(const DeviationModel& d, const DisplayGeometry& output, double marginPx = 2);
// The same as a pixel margin at the output's pitch: an input of
// (W + 2 margin) x (H + 2 margin) pixels at the output's pitch holds every
// object direction for objects at infinity, plus 1% of the field for the
// parallax of near objects, plus 2 pixels. Its pixel centres coincide with
// the output's, so without a lens the warp is an exact crop.
int requiredMarginPx(const std::vector<const DeviationModel*>& perChannel, const DisplayGeometry& output);
// The input geometry that margin gives.
DisplayGeometry marginGeometry(const DisplayGeometry& output, int marginPx);

// A lens model's stored deviation map as one DeviationModel per colour
// channel: one per channel when the map has that many wavelengths, else its
// middle wavelength for all. Empty without a map.
struct StoredDeviation
{
  std::vector<SampledDeviation> models;
  std::vector<const DeviationModel*> perChannel;
};
StoredDeviation storedDeviation(const LensModel& lens, int channels);
} // namespace lenssim
