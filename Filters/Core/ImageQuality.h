#pragma once
// Figures of a blurred image for studies (`lenssim sweep`): the structural
// similarity index against a reference view, and the RMS radius of the PSF
// the engine uses at each pixel. Plain C++, no VTK.
#include "DisplayGeometry.h"
#include "ImageFile.h"
#include "LensModel.h"

#include <vector>

namespace lenssim
{
// Luma of an sRGB picture (values 0 to 1): Rec. 709 weights on the encoded
// values, 0.2125 R + 0.7154 G + 0.0721 B as scikit-image's rgb2gray. A
// one-channel picture is returned as it is.
PlanarImage luma(const PlanarImage& srgb);

// The structural similarity index (Wang, Bovik, Sheikh, Simoncelli 2004) of
// two one-channel pictures of values 0 to 1: Gaussian window of sigma 1.5
// truncated at 3.5 sigma (11 x 11), K1 = 0.01, K2 = 0.03, dynamic range 1,
// population (co)variances, the borders mirrored (d c b a | a b c d). The
// mean is over pixels at least `pad` = 5 from the border, as scikit-image's
// structural_similarity(gaussian_weights=True, sigma=1.5,
// use_sample_covariance=False, data_range=1) computes it.
struct SSIMResult
{
  double mean = 0;
  PlanarImage map; // one channel, the index at each pixel
  int pad = 5;     // border left out of every mean
};
SSIMResult structuralSimilarity(const PlanarImage& a, const PlanarImage& b);

// Means of `map` over the pixels of each band (band[i] < 0: in none), the
// border `pad` left out; NaN for a band without pixels. `counts` (if given)
// gets the pixels of each band.
std::vector<double> bandMeans(const PlanarImage& map, int pad, const std::vector<int>& band, int bands,
  std::vector<size_t>* counts = nullptr);

// The band of each pixel by its distance (m): band k between edges[k-1] and
// edges[k] (0 under the first edge, edges.size() over the last); -1 for the
// background (infinite or missing depth).
std::vector<int> distanceBands(const PlanarImage& depth, const std::vector<double>& edgesM);

// The RMS radius, in arcmin, of the PSF the engine blurs each pixel with:
// the trilinear mixture of the lens's node PSFs (brief section 1), its
// second moment taken about the mixture's own centroid, which is exact for
// the mixture (not an interpolation of the nodes' radii). `depth` is the
// distance along each pixel's ray (m) over the display's pixels; `channel`
// the PSF channel (a one-channel node serves every channel).
PlanarImage psfRmsRadiusMap(const LensModel& lens, const PlanarImage& depth, const DisplayGeometry& display,
  int channel);
} // namespace lenssim
