#pragma once
// The colour scale of every map lenssim draws (lens maps, PSF intensity):
// viridis's five anchor colours (dark violet, blue, teal, green, yellow),
// joined by straight lines in OKLab (Ottosson 2020), a perceptually uniform
// space. Lightness rises steadily from one end to the other, so the scale
// reads the same in grey, for readers with colour-vision deficiencies, and
// never suggests a boundary where the value does not change (which the
// rainbow scale it replaces did). Plain C++.
namespace lenssim
{
// sRGB (0 to 1) of the scale at t in [0, 1] (clamped).
void perceptualColor(double t, double rgb[3]);
// CIE 1976 L* (0 to 100) of an sRGB colour (D65): how light it looks.
double cieLightness(const double srgb[3]);
} // namespace lenssim
