#include "LensDesign.h"

#include "CsvLine.h"
#include "LensError.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace lenssim
{
namespace
{
class NoLens : public LensDesign
{
public:
  glm::dmat2 zonePower(double, double) const override { return glm::dmat2(0.0); }
  std::string describe() const override { return "no spectacle lens (the eye alone)"; }
};

// Power matrix with `radial` in the radial meridian and `other` across it.
glm::dmat2 meridianPower(double tx, double ty, double radial, double other)
{
  const double r = std::hypot(tx, ty);
  const glm::dvec2 u = r > 0 ? glm::dvec2(tx / r, ty / r) : glm::dvec2(1, 0);
  return glm::dmat2(other) + (radial - other) * glm::outerProduct(u, u);
}

class SingleVision : public LensDesign
{
public:
  explicit SingleVision(const SingleVisionParams& p)
    : mP(p)
  {
    mTotal = p.prescriptionSphere + p.extra.sphere + p.extra.cylinder / 2;
    mFront = std::isnan(p.baseCurveD) ? vogelBaseCurve(mTotal) : p.baseCurveD;
  }
  glm::dvec2 gradientAtLensPoint(double x, double y) const override
  {
    // The power beyond the prescription as a quadric (oblique astigmatism
    // is an effect of the ray's obliquity, not a surface term).
    return powerMatrix(mP.extra) * glm::dvec2(x, y) * 1e-3;
  }
  glm::dmat2 surfacePowerAtLensPoint(double, double) const override { return powerMatrix(mP.extra); }
  glm::dmat2 zonePower(double tx, double ty) const override
  {
    double es, et;
    obliqueErrors(mTotal, mFront, mP.index, mP.leverMm, std::atan(std::hypot(tx, ty)), es, et);
    return powerMatrix(mP.extra) + meridianPower(tx, ty, et, es);
  }
  std::string describe() const override
  {
    std::ostringstream s;
    s << "single-vision lens, " << mP.extra.sphere << " / " << mP.extra.cylinder << " x " << mP.extra.axisDeg
      << " beyond the prescription, total " << mTotal << " D, front curve " << mFront << " D, index "
      << mP.index;
    return s.str();
  }

private:
  SingleVisionParams mP;
  double mTotal, mFront;
};

// Smooth step from 0 to 1 over t in [0, 1] with zero slope and curvature at
// both ends (quintic), and its derivatives.
void smoothStep(double t, double& s, double& ds, double& dds)
{
  if (t <= 0 || t >= 1)
  {
    s = t <= 0 ? 0 : 1;
    ds = dds = 0;
    return;
  }
  s = t * t * t * (10 + t * (-15 + 6 * t));
  ds = 30 * t * t * (1 - t) * (1 - t);
  dds = 60 * t * (1 - t) * (1 - 2 * t);
}
} // namespace

std::unique_ptr<LensDesign> makeNoLens()
{
  return std::make_unique<NoLens>();
}

std::unique_ptr<LensDesign> makeSingleVision(const SingleVisionParams& p)
{
  return std::make_unique<SingleVision>(p);
}

double vogelBaseCurve(double totalPowerD)
{
  return totalPowerD >= 0 ? totalPowerD + 6.0 : totalPowerD / 2.0 + 6.0;
}

void obliqueErrors(double F, double F1, double n, double leverMm, double theta, double& es, double& et)
{
  es = et = 0;
  if (std::abs(theta) < 1e-9)
    return;
  const double L = leverMm * 1e-3;
  const double F2 = F - F1;
  const double inf = std::numeric_limits<double>::infinity();
  const double r1 = std::abs(F1) > 1e-12 ? (n - 1) / F1 : inf;
  const double r2 = std::abs(F2) > 1e-12 ? (1 - n) / F2 : inf;
  // Light travels along +zeta from the object to the eye; the rotation centre
  // is at zeta = 0, the (thin) lens at zeta = -L. The chief ray runs from the
  // rotation centre at angle theta: P(t) = (t sin theta, -t cos theta).
  const double st = std::sin(theta), ct = std::cos(theta);
  auto hitT = [&](double r) {
    if (!std::isfinite(r))
      return L / ct;
    // |P(t) - C| = |r| with C = (0, -L + r).
    const double cz = -L + r;
    // (t st)^2 + (-t ct - cz)^2 = r^2 -> t^2 + 2 t ct cz + cz^2 - r^2 = 0
    const double b = ct * cz, c = cz * cz - r * r;
    const double disc = b * b - c;
    if (disc < 0)
      return L / ct;
    const double t1 = -b - std::sqrt(disc), t2 = -b + std::sqrt(disc);
    // The root near the vertex.
    return std::abs(t1 - L) < std::abs(t2 - L) ? t1 : t2;
  };
  const double tHit = hitT(r2);
  const glm::dvec2 P(tHit * st, -tHit * ct);
  auto normalAt = [&](double r) {
    if (!std::isfinite(r))
      return glm::dvec2(0, 1);
    const glm::dvec2 C(0, -L + r);
    return (P - C) / r; // points along +zeta at the vertex for any sign of r
  };
  // In air after the lens the ray travels toward the rotation centre.
  const glm::dvec2 dAir = glm::normalize(glm::dvec2(-P.x, -P.y));
  auto angle = [](glm::dvec2 d, glm::dvec2 nrm) { return std::acos(std::clamp(std::abs(glm::dot(d, nrm)), 0.0, 1.0)); };
  const glm::dvec2 n2 = normalAt(r2);
  const double i2p = angle(dAir, n2);                 // in air, at the back surface
  const double i2 = std::asin(std::sin(i2p) / n);      // in glass
  // Direction in glass: refract dAir backwards through the back surface.
  const glm::dvec2 nn = glm::dot(dAir, n2) > 0 ? n2 : -n2;
  const glm::dvec2 tang = glm::normalize(dAir - glm::dot(dAir, nn) * nn + glm::dvec2(1e-300, 0));
  const double sgn = glm::dot(dAir - glm::dot(dAir, nn) * nn, tang) >= 0 ? 1 : -1;
  const glm::dvec2 dGlass = std::cos(i2) * nn + sgn * std::sin(i2) * tang;
  const glm::dvec2 n1 = normalAt(r1);
  const double i1p = angle(dGlass, n1);               // in glass, at the front surface
  const double i1 = std::asin(std::min(1.0, n * std::sin(i1p))); // in air
  const double phi1 = std::isfinite(r1) ? (n * std::cos(i1p) - std::cos(i1)) / r1 : 0.0;
  const double phi2 = std::isfinite(r2) ? (std::cos(i2p) - n * std::cos(i2)) / r2 : 0.0;
  // Object at infinity: incoming reduced vergences are zero.
  const double S = phi1 + phi2;
  const double T1 = phi1;                                        // n cos^2 i1' / t1'
  const double T2 = T1 * (std::cos(i2) * std::cos(i2)) / (std::cos(i1p) * std::cos(i1p)) + phi2;
  const double Vt = T2 / (std::cos(i2p) * std::cos(i2p));
  // The far-point sphere (centred on the rotation centre) along this ray.
  const double Vreq = F / (1 + F * (tHit - L));
  es = S - Vreq;
  et = Vt - Vreq;
}

const char* progressiveStyleName(ProgressiveStyle s)
{
  return s == ProgressiveStyle::Hard ? "hard" : "soft";
}

ProgressiveStyle parseProgressiveStyle(const std::string& name)
{
  if (name == "soft")
    return ProgressiveStyle::Soft;
  if (name == "hard")
    return ProgressiveStyle::Hard;
  throw LensError("--design '" + name + "': expected soft or hard");
}

namespace
{
// The weight maps of one design style (brief section 6). All lengths in mm;
// weights are relative (the functional's scale does not matter).
struct StyleWeights
{
  double meridianH;    // w_H on the meridian (its power follows P(y))
  double meridian;     // w_C on the meridian (keeps it umbilic)
  double meridianMm;   // its half width
  double far;          // w_C, w_H over the far zone
  double farHalfMm;    // the far zone's half width
  double near;         // w_C, w_H over the near zone
  double nearHalfMm;   // the near zone's half width about the meridian
  double peripheryC;   // w_C elsewhere: high spreads cylinder (soft), low concentrates it (hard)
  double peripheryH;   // w_H elsewhere
  double thinPlate;
};
StyleWeights styleWeights(ProgressiveStyle s)
{
  if (s == ProgressiveStyle::Hard)
    return { 1e4, 1000, 1.0, 20, 30, 20, 7.5, 1.5, 0.05, 1e-4 };
  return { 1e4, 1000, 1.0, 10, 22, 10, 6.5, 2.0, 0.05, 1e-4 };
}

// 1 below `edge - soft`, 0 above `edge + soft`, smooth between.
double fallOff(double v, double edge, double soft)
{
  double st, ds, dds;
  smoothStep((v - (edge - soft)) / (2 * soft), st, ds, dds);
  return 1 - st;
}
} // namespace

ProgressiveDesign::ProgressiveDesign(const ProgressiveParams& p)
  : mP(p)
{
  if (!(p.addD >= 0 && p.addD <= 4.5))
    throw LensError("--add " + messageNumber(p.addD) + ": expected 0 to 4.5 D");
  if (!(p.corridorMm >= 5 && p.corridorMm <= 30))
    throw LensError("--corridor-mm " + messageNumber(p.corridorMm) + ": expected 5 to 30 mm");
  if (!(std::abs(p.insetMm) <= 6))
    throw LensError("--inset-mm " + messageNumber(p.insetMm) + ": expected -6 to 6 mm");
  if (!(p.fittingCrossYMm - p.nearPointYMm > 1))
    throw LensError("progressive design: the near point must lie below the fitting cross");
  const StyleWeights w = styleWeights(p.style);
  const int n = 2 * static_cast<int>(std::lround(p.halfWidthMm / p.spacingMm)) + 1;
  const auto t0 = std::chrono::steady_clock::now();
  mSurface = solveCurvatureLeastSquares(n, p.spacingMm, w.thinPlate,
    [&](double x, double y, std::vector<CurvatureTerm>& terms) {
      const double d = x - meridianX(y); // across the meridian
      const double target = addAt(y);
      // Zones: the far zone above the fitting cross, the near zone about the
      // meridian from a little above the near point down; the meridian
      // itself all the way.
      const double onMeridian = std::exp(-(d * d) / (w.meridianMm * w.meridianMm));
      const double far = w.far * (1 - fallOff(y, p.fittingCrossYMm + 2, 2)) * fallOff(std::abs(x), w.farHalfMm, 4);
      const double nearTop = p.nearPointYMm + 0.25 * (p.fittingCrossYMm - p.nearPointYMm - p.corridorMm) + 2;
      const double near = w.near * fallOff(y, nearTop, 2) * fallOff(std::abs(d), w.nearHalfMm, 3);
      const double wC = w.meridian * onMeridian + far + near + w.peripheryC;
      const double wH = w.meridianH * onMeridian + far + near + w.peripheryH;
      // Mean power (fxx + fyy) / 2 against the target; cylinder^2 as
      // (fxx - fyy)^2 + (2 fxy)^2.
      terms.push_back({ 0.5, 0, 0.5, target, wH });
      terms.push_back({ 1, 0, -1, 0, wC });
      terms.push_back({ 0, 2, 0, 0, wC });
    });
  mSolveSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double ProgressiveDesign::meridianX(double y) const
{
  // Straight down to the fitting cross, then turned toward the nose so that
  // it passes through the inset near point (right eye: nose at -x).
  const double e = mP.rightEye ? 1.0 : -1.0;
  const double depth = mP.fittingCrossYMm - y;
  return depth <= 0 ? 0.0 : -e * mP.insetMm * depth / (mP.fittingCrossYMm - mP.nearPointYMm);
}

double ProgressiveDesign::addAt(double y, double* slope) const
{
  double s, ds, dds;
  const double t = (mP.fittingCrossYMm - y) / mP.corridorMm;
  smoothStep(t, s, ds, dds);
  if (slope)
    *slope = -mP.addD * ds / mP.corridorMm;
  return mP.addD * s;
}

glm::dmat2 ProgressiveDesign::zonePower(double tx, double ty) const
{
  const GazeGeometry g{ mP.leverMm, mP.fittingCrossYMm };
  const glm::dvec2 p = g.lensPoint(tx, ty);
  return powerAtLensPoint(p.x, p.y);
}

std::string ProgressiveDesign::describe() const
{
  std::ostringstream s;
  s << progressiveStyleName(mP.style) << " progressive lens, add " << mP.addD << " D, corridor " << mP.corridorMm
    << " mm, inset " << mP.insetMm << " mm (" << (mP.rightEye ? "right" : "left")
    << " eye), designed surface on a " << mSurface.size() << " x " << mSurface.size() << " grid at "
    << mP.spacingMm << " mm";
  return s.str();
}

std::string progressiveFiguresText(const ProgressiveDesign& d)
{
  const ProgressiveFigures f = progressiveFigures(d);
  const ProgressiveParams& p = d.params();
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << "design " << progressiveStyleName(p.style) << ", add " << p.addD << " D, within 40 mm of the prism reference point:\n"
    << "  largest cylinder " << f.maxCylinderD << " D (" << f.maxCylinderD / std::max(1e-9, p.addD) << " x add)\n"
    << "  near reference point (" << d.nearReferencePoint().x << ", " << d.nearReferencePoint().y << ") mm: mean power "
    << f.nearPowerD << " D, clear width " << f.nearWidthMm << " mm at 0.5 D cylinder\n"
    << "  far zone 5 mm above the fitting cross: clear width " << f.farWidthMm << " mm at 0.5 D cylinder"
    << (f.farWidthMm >= 40 - 1e-9 ? " (all of it, to the 40 mm limit)\n" : "\n")
    << "  corridor at y = " << f.steepestYMm << " mm (steepest): width " << f.corridorWidthMm
    << " mm at 0.5 D cylinder, Minkwitz " << f.minkwitzWidthMm << " mm\n"
    << "  surface solved on " << d.surface().size() << " x " << d.surface().size() << " nodes in " << d.solveSeconds()
    << " s";
  return s.str();
}

double clearWidth(const std::function<glm::dmat2(double, double)>& powerAt, double x0, double y,
  double threshold, double limit)
{
  const double step = 0.05;
  auto edge = [&](double dir) {
    double x = 0;
    while (x < limit && plusCylinder(powerAt(x0 + dir * (x + step), y)).cylinder < threshold)
      x += step;
    if (x >= limit)
      return limit;
    // Refine the crossing linearly between the last clear and the first
    // unclear sample.
    const double c0 = plusCylinder(powerAt(x0 + dir * x, y)).cylinder;
    const double c1 = plusCylinder(powerAt(x0 + dir * (x + step), y)).cylinder;
    return x + step * std::clamp((threshold - c0) / std::max(1e-12, c1 - c0), 0.0, 1.0);
  };
  if (plusCylinder(powerAt(x0, y)).cylinder >= threshold)
    return 0;
  return edge(-1) + edge(+1);
}

ProgressiveFigures progressiveFigures(const ProgressiveDesign& d, double radius)
{
  const ProgressiveParams& p = d.params();
  auto power = [&](double x, double y) { return d.powerAtLensPoint(x, y); };
  ProgressiveFigures f;
  for (double y = -radius; y <= radius; y += 0.25)
    for (double x = -radius; x <= radius; x += 0.25)
      if (x * x + y * y <= radius * radius)
        f.maxCylinderD = std::max(f.maxCylinderD, plusCylinder(power(x, y)).cylinder);
  const glm::dvec2 nrp = d.nearReferencePoint();
  f.nearPowerD = sphericalEquivalent(power(nrp.x, nrp.y));
  f.nearWidthMm = clearWidth(power, nrp.x, nrp.y, 0.5, radius);
  f.farWidthMm = clearWidth(power, 0.0, p.fittingCrossYMm + 5, 0.5, radius);
  // The quintic profile is steepest half way down the corridor.
  f.steepestYMm = p.fittingCrossYMm - 0.5 * p.corridorMm;
  double slope;
  d.addAt(f.steepestYMm, &slope);
  // Minkwitz across the meridian, C_t / |P'| with P' along the meridian's
  // arc length, measured here along lens x (the meridian leans by theta).
  const double lean = std::atan(std::abs(p.insetMm) / (p.fittingCrossYMm - p.nearPointYMm));
  const double slopeAlong = std::abs(slope) * std::cos(lean);
  f.minkwitzWidthMm = 0.5 / slopeAlong / std::cos(lean);
  f.corridorWidthMm = clearWidth(power, d.meridianX(f.steepestYMm), f.steepestYMm, 0.5, radius);
  return f;
}

PowerMapDesign::PowerMapDesign(const std::string& path, double leverMm, double fittingCrossYMm)
  : mPath(path), mGaze{ leverMm, fittingCrossYMm }
{
  std::ifstream in(path);
  if (!in)
    throw LensError(path + ": cannot open the power map");
  std::string line;
  int lineNo = 0;
  int col[5] = { -1, -1, -1, -1, -1 };
  const char* names[5] = { "x_mm", "y_mm", "sphere_D", "cylinder_D", "axis_deg" };
  while (readTextLine(in, line, lineNo))
  {
    if (line.empty() || line[0] == '#')
      continue;
    const std::vector<std::string> cells = splitCsvLine(line, path + ": line " + std::to_string(lineNo));
    if (col[0] < 0)
    {
      for (int k = 0; k < 5; ++k)
      {
        auto it = std::find(cells.begin(), cells.end(), names[k]);
        if (it == cells.end())
          throw LensError(path + ": line " + std::to_string(lineNo) + ": header lacks column '" + names[k] +
            "' (expected x_mm, y_mm, sphere_D, cylinder_D, axis_deg)");
        col[k] = static_cast<int>(it - cells.begin());
      }
      continue;
    }
    double v[5];
    for (int k = 0; k < 5; ++k)
    {
      if (col[k] >= static_cast<int>(cells.size()))
        throw LensError(path + ": line " + std::to_string(lineNo) + ": missing column '" + names[k] + "'");
      char* end = nullptr;
      v[k] = std::strtod(cells[col[k]].c_str(), &end);
      if (cells[col[k]].empty() || *end != '\0' || !std::isfinite(v[k]))
        throw LensError(path + ": line " + std::to_string(lineNo) + ": column '" + names[k] +
          "': expected a number, found '" + cells[col[k]] + "'");
    }
    mSamples.push_back({ glm::dvec2(v[0], v[1]), powerMatrix({ v[2], v[3], v[4] }) });
  }
  if (mSamples.size() < 3)
    throw LensError(path + ": a power map needs at least 3 measured points, found " + std::to_string(mSamples.size()));
  // Typical spacing: median distance to the nearest neighbour.
  std::vector<double> nearest;
  for (size_t i = 0; i < mSamples.size(); i += std::max<size_t>(1, mSamples.size() / 200))
  {
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < mSamples.size(); ++j)
      if (j != i)
        best = std::min(best, glm::length(mSamples[i].p - mSamples[j].p));
    nearest.push_back(best);
  }
  std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2, nearest.end());
  mSpacing = std::max(1e-6, nearest[nearest.size() / 2]);
  // The surface over the square that holds every measured point (and the
  // prism reference point), at half the measured spacing within 0.5 to 2 mm.
  double reach = 0;
  for (const auto& s : mSamples)
    reach = std::max({ reach, std::abs(s.p.x), std::abs(s.p.y) });
  const double h = std::clamp(mSpacing / 2, 0.5, 2.0);
  const int n = 2 * static_cast<int>(std::ceil(reach / h)) + 3;
  mSurface = integratePowerField(std::max(n, 5), h, [this](double x, double y) { return coversLensPoint(x, y); },
    [this](double x, double y) { return powerAtLensPoint(x, y); });
}

glm::dmat2 PowerMapDesign::powerAtLensPoint(double x, double y) const
{
  // Inverse-distance weighting of the power matrices over the 8 nearest
  // points: it serves regular grids and scattered measurements alike and
  // reproduces a measured point exactly.
  std::vector<std::pair<double, size_t>> d;
  d.reserve(mSamples.size());
  for (size_t i = 0; i < mSamples.size(); ++i)
    d.emplace_back(glm::length(mSamples[i].p - glm::dvec2(x, y)), i);
  const size_t k = std::min<size_t>(8, d.size());
  std::partial_sort(d.begin(), d.begin() + k, d.end());
  if (d[0].first < 1e-9)
    return mSamples[d[0].second].power;
  glm::dmat2 acc(0.0);
  double wsum = 0;
  for (size_t i = 0; i < k; ++i)
  {
    const double w = 1.0 / (d[i].first * d[i].first);
    acc += w * mSamples[d[i].second].power;
    wsum += w;
  }
  return acc / wsum;
}

bool PowerMapDesign::coversLensPoint(double x, double y) const
{
  double best = std::numeric_limits<double>::infinity();
  for (const auto& s : mSamples)
    best = std::min(best, glm::length(s.p - glm::dvec2(x, y)));
  return best <= 1.5 * mSpacing;
}

glm::dmat2 PowerMapDesign::zonePower(double tx, double ty) const
{
  const glm::dvec2 p = mGaze.lensPoint(tx, ty);
  return powerAtLensPoint(p.x, p.y);
}

bool PowerMapDesign::covers(double tx, double ty) const
{
  const glm::dvec2 p = mGaze.lensPoint(tx, ty);
  return coversLensPoint(p.x, p.y);
}

std::string PowerMapDesign::describe() const
{
  return "measured power map " + mPath + " (" + std::to_string(mSamples.size()) + " points)";
}
} // namespace lenssim
