#include "LensDesign.h"

#include "LensError.h"

#include <algorithm>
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

ProgressiveDesign::ProgressiveDesign(const ProgressiveParams& p)
  : mP(p)
{
  if (!(p.addD >= 0 && p.addD <= 4.5))
    throw LensError("--add " + std::to_string(p.addD) + ": expected 0 to 4.5 D");
  if (!(p.corridorMm >= 5 && p.corridorMm <= 30))
    throw LensError("--corridor-mm " + std::to_string(p.corridorMm) + ": expected 5 to 30 mm");
  if (!(std::abs(p.insetMm) <= 6))
    throw LensError("--inset-mm " + std::to_string(p.insetMm) + ": expected -6 to 6 mm");
  const double depth = p.fittingCrossYMm - p.nearPointYMm;
  // Right eye: the nose is at -x, so the near zone moves to -x.
  const double e = p.rightEye ? 1.0 : -1.0;
  mRotation = e * std::atan(p.insetMm / depth);
}

double ProgressiveDesign::addAt(double yd, double* slope) const
{
  double s, ds, dds;
  const double t = (mP.fittingCrossYMm - yd) / mP.corridorMm;
  smoothStep(t, s, ds, dds);
  if (slope)
    *slope = -mP.addD * ds / mP.corridorMm;
  return mP.addD * s;
}

glm::dvec2 ProgressiveDesign::umbilicPoint(double depthMm) const
{
  // Design point (0, yFC - depth) rotated back into lens coordinates.
  const double c = std::cos(mRotation), s = std::sin(mRotation);
  const glm::dvec2 q(0, -depthMm);
  // design = R(rot) (p - FC) + FC  =>  p = R(-rot) (design - FC) + FC
  return { c * q.x + s * q.y, -s * q.x + c * q.y + mP.fittingCrossYMm };
}

glm::dmat2 ProgressiveDesign::powerAtLensPoint(double xMm, double yMm) const
{
  const double c = std::cos(mRotation), s = std::sin(mRotation);
  const double px = xMm, py = yMm - mP.fittingCrossYMm;
  const double xd = c * px - s * py;                       // design coordinates (mm)
  const double yd = s * px + c * py + mP.fittingCrossYMm;
  double S, dS, ddS;
  smoothStep((mP.fittingCrossYMm - yd) / mP.corridorMm, S, dS, ddS);
  const double L = mP.corridorMm * 1e-3, w = mP.flattenMm * 1e-3, x = xd * 1e-3;
  const double P = mP.addD * S;
  const double P1 = -mP.addD * dS / L;   // dP/dy, D/m
  const double P2 = mP.addD * ddS / (L * L); // d2P/dy2, D/m^2
  const double q = std::sqrt(1 + x * x / (w * w));
  const double phi = w * w * (q - 1), phi1 = x / q, phi2 = 1 / (q * q * q);
  const double fxx = P * phi2, fyy = P2 * phi + P, fxy = P1 * phi1;
  // Hessian in design axes, turned into lens axes: H = R^T Hd R.
  const glm::dmat2 Hd(fxx, fxy, fxy, fyy);
  const glm::dmat2 R(c, s, -s, c); // column-major: [[c, -s], [s, c]]
  return glm::transpose(R) * Hd * R;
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
  s << "progressive lens, add " << mP.addD << " D, corridor " << mP.corridorMm << " mm, inset " << mP.insetMm
    << " mm (" << (mP.rightEye ? "right" : "left") << " eye), lateral flattening w = " << mP.flattenMm << " mm";
  return s.str();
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
  while (std::getline(in, line))
  {
    ++lineNo;
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    if (line.empty() || line[0] == '#')
      continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ','))
    {
      cell.erase(0, cell.find_first_not_of(" \t"));
      cell.erase(cell.find_last_not_of(" \t") + 1);
      cells.push_back(cell);
    }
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
