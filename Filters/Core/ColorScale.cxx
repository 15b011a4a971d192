#include "ColorScale.h"

#include <algorithm>
#include <cmath>

namespace lenssim
{
namespace
{
double toLinear(double c)
{
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

double toSrgb(double c)
{
  c = std::clamp(c, 0.0, 1.0);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055;
}

// Linear sRGB <-> OKLab (Ottosson's matrices).
void linearToOklab(const double rgb[3], double lab[3])
{
  const double l = 0.4122214708 * rgb[0] + 0.5363325363 * rgb[1] + 0.0514459929 * rgb[2];
  const double m = 0.2119034982 * rgb[0] + 0.6806995451 * rgb[1] + 0.1073969566 * rgb[2];
  const double s = 0.0883024619 * rgb[0] + 0.2817188376 * rgb[1] + 0.6299787005 * rgb[2];
  const double l_ = std::cbrt(l), m_ = std::cbrt(m), s_ = std::cbrt(s);
  lab[0] = 0.2104542553 * l_ + 0.7936177850 * m_ - 0.0040720468 * s_;
  lab[1] = 1.9779984951 * l_ - 2.4285922050 * m_ + 0.4505937099 * s_;
  lab[2] = 0.0259040371 * l_ + 0.7827717662 * m_ - 0.8086757660 * s_;
}

void oklabToLinear(const double lab[3], double rgb[3])
{
  const double l_ = lab[0] + 0.3963377774 * lab[1] + 0.2158037573 * lab[2];
  const double m_ = lab[0] - 0.1055613458 * lab[1] - 0.0638541728 * lab[2];
  const double s_ = lab[0] - 0.0894841775 * lab[1] - 1.2914855480 * lab[2];
  const double l = l_ * l_ * l_, m = m_ * m_ * m_, s = s_ * s_ * s_;
  rgb[0] = 4.0767416621 * l - 3.3077115913 * m + 0.2309699292 * s;
  rgb[1] = -1.2684380046 * l + 2.6097574011 * m - 0.3413193965 * s;
  rgb[2] = -0.0041960863 * l - 0.7034186147 * m + 1.7076147010 * s;
}

// viridis at 0, 1/4, 1/2, 3/4, 1 (#440154, #3b528b, #21918c, #5ec962, #fde725).
constexpr double kAnchors[5][3] = { { 0x44 / 255.0, 0x01 / 255.0, 0x54 / 255.0 },
  { 0x3b / 255.0, 0x52 / 255.0, 0x8b / 255.0 }, { 0x21 / 255.0, 0x91 / 255.0, 0x8c / 255.0 },
  { 0x5e / 255.0, 0xc9 / 255.0, 0x62 / 255.0 }, { 0xfd / 255.0, 0xe7 / 255.0, 0x25 / 255.0 } };
} // namespace

void perceptualColor(double t, double rgb[3])
{
  t = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) : 0.0;
  const double x = t * 4;
  const int i = std::min(3, static_cast<int>(x));
  const double f = x - i;
  double a[3], b[3], la[3], lb[3], lab[3], lin[3];
  for (int k = 0; k < 3; ++k)
  {
    a[k] = toLinear(kAnchors[i][k]);
    b[k] = toLinear(kAnchors[i + 1][k]);
  }
  linearToOklab(a, la);
  linearToOklab(b, lb);
  for (int k = 0; k < 3; ++k)
    lab[k] = la[k] + f * (lb[k] - la[k]);
  oklabToLinear(lab, lin);
  for (int k = 0; k < 3; ++k)
    rgb[k] = toSrgb(lin[k]);
}

double cieLightness(const double srgb[3])
{
  const double y = 0.2126 * toLinear(srgb[0]) + 0.7152 * toLinear(srgb[1]) + 0.0722 * toLinear(srgb[2]);
  return y > 216.0 / 24389 ? 116 * std::cbrt(y) - 16 : y * 24389.0 / 27;
}
} // namespace lenssim
