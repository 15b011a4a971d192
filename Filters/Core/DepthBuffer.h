#pragma once
// From a render window's normalised depth to metric distance (brief
// section 7). Plain C++.
//
// Normalised depth d in [0, 1] with clipping range (n, f): perspective
// z = n f / (f - d (f - n)), parallel z = n + d (f - n); d == 1 is background
// (no geometry) and becomes +inf, optical infinity. Distance along the pixel's
// ray: z sqrt(1 + xt^2 + yt^2) (perspective; parallel rays all run along the
// axis, so distance = z).
#include "DisplayGeometry.h"
#include "ImageFile.h"

namespace lenssim
{
struct ClippingRange
{
  double nearM = 0.1;
  double farM = 100.0;
};

double zBufferToViewZ(double d, const ClippingRange& clip, bool parallel);

// A picture-order (top-down) normalised depth image to distance along each
// ray; throws LensError for a clipping range that is not 0 < near < far.
PlanarImage zBufferToDistance(const PlanarImage& zbuffer, const DisplayGeometry& display,
  const ClippingRange& clip, bool parallel);

// Depth bands of a lens grid (the paper's figure 9, generalised): band 0 is
// nearer than the nearest plane, band nd beyond the farthest, band i between
// planes i-1 and i (in distance order).
int depthBand(double distanceM, const std::vector<double>& depths, bool vergenceAxis);
// A distinct colour per band: blue nearest, red beyond the farthest, greens
// and yellows between. RGB in [0, 1].
void depthBandColor(int band, int bands, double rgb[3]);
// The share of pixels in each band (nd + 1 of them; they sum to one). Pixels
// without geometry (infinite or NaN depth) lie at infinity.
std::vector<double> depthBandShares(const PlanarImage& depth, const std::vector<double>& depths, bool vergenceAxis);
// The depth-band picture over the scene: each pixel its band's colour times
// the scene's own lightness there (so objects stay recognisable), dark
// lines where the band changes. `sceneSRGB` is the original (sRGB, 0 to 1);
// the result is sRGB too.
// With `shares`, also each band's share of the pixels, as depthBandShares
// gives them (the view needs both every frame: the bands are found once).
PlanarImage depthBandOverlay(const PlanarImage& depth, const PlanarImage& sceneSRGB, const std::vector<double>& depths,
  bool vergenceAxis, std::vector<double>* shares = nullptr);
} // namespace lenssim
