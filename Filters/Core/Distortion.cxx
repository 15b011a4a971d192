#include "Distortion.h"

#include "LensError.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace lenssim
{
glm::dvec2 Prism::tangentOffset() const
{
  // A ray is deviated toward the base: its exit tangents move by P / 100 in
  // the base direction, so an object there is seen displaced toward the apex.
  const double b = baseDeg * M_PI / 180;
  return 0.01 * amountD * glm::dvec2(std::cos(b), std::sin(b));
}

Prism parsePrism(const std::string& text, const std::string& what)
{
  const size_t comma = text.find(',');
  auto number = [&](const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v))
      throw LensError(what + " '" + text + "': expected AMOUNT,BASE_DEG (prism diopters, base direction in degrees)");
    return v;
  };
  if (comma == std::string::npos)
    throw LensError(what + " '" + text + "': expected AMOUNT,BASE_DEG (prism diopters, base direction in degrees)");
  Prism p{ number(text.substr(0, comma)), number(text.substr(comma + 1)) };
  if (p.amountD < 0 || p.amountD > 20)
    throw LensError(what + " '" + text + "': the amount must be 0 to 20 prism diopters");
  return p;
}

double dispersionScale(double nd, double Vd, double lambdaNm)
{
  const double lF = 486.1e-3, lC = 656.3e-3, ld = 587.6e-3, l = lambdaNm * 1e-3; // micrometres
  const double B = (nd - 1) / Vd / (1 / (lF * lF) - 1 / (lC * lC));
  const double A = nd - B / (ld * ld);
  return (A + B / (l * l) - 1) / (nd - 1);
}

LensMaterial parseLensMaterial(const std::string& name)
{
  // n_d and V_d (brief section 8; typical catalogue values).
  if (name == "cr39")
    return { 1.498, 58 };
  if (name == "polycarbonate")
    return { 1.586, 30 };
  if (name == "1.67")
    return { 1.67, 32 };
  if (name == "1.74")
    return { 1.74, 33 };
  throw LensError("--material '" + name + "': expected cr39, polycarbonate, 1.67 or 1.74");
}

LensDeviation::LensDeviation(const Options& o)
  : mO(o)
{
  if (!(o.leverMm > 0))
    throw LensError("lens deviation: the lens must lie in front of the centre of rotation (s > 0)");
}

glm::dvec2 LensDeviation::exitTangents(glm::dvec2 t) const
{
  const glm::dvec2 p = lensPoint(t);
  // The prescription's quadric is centred on the prism reference point.
  glm::dvec2 grad = mO.prescription * p * 1e-3;
  if (mO.design)
    grad += mO.design->gradientAtLensPoint(p.x, p.y);
  return t + mO.scale * (mO.prism.tangentOffset() - grad);
}

glm::dmat2 LensDeviation::deviationJacobian(glm::dvec2 t) const
{
  const glm::dvec2 p = lensPoint(t);
  glm::dmat2 H = mO.prescription;
  if (mO.design)
    H += mO.design->surfacePowerAtLensPoint(p.x, p.y);
  // d grad f / dt = H dp/dt = H s (s in metres).
  return glm::dmat2(1.0) - mO.scale * mO.leverMm * 1e-3 * H;
}

void DeviationModel::exitTangentsOnRow(const double* tx, size_t n, double ty, glm::dvec2* te, glm::dmat2* J) const
{
  for (size_t i = 0; i < n; ++i)
  {
    te[i] = exitTangents(glm::dvec2(tx[i], ty));
    if (J)
      J[i] = deviationJacobian(glm::dvec2(tx[i], ty));
  }
}

glm::dvec2 DeviationModel::objectTangents(glm::dvec2 t, double d) const
{
  return objectTangentsOfRay(t, exitTangents(t), d, leverMm());
}

glm::dvec2 objectTangentsOfRay(glm::dvec2 t, glm::dvec2 te, double d, double leverMm)
{
  return RayToObject(t, te, leverMm).at(d);
}

bool DeviationModel::eyeTangents(glm::dvec2 tObject, glm::dvec2& t) const
{
  t = tObject;
  for (int it = 0; it < 30; ++it)
  {
    const glm::dvec2 r = exitTangents(t) - tObject;
    if (glm::length(r) < 1e-13)
      return true;
    t -= glm::inverse(deviationJacobian(t)) * r;
    if (!std::isfinite(t.x) || !std::isfinite(t.y))
      return false;
  }
  return glm::length(exitTangents(t) - tObject) < 1e-9;
}

SampledDeviation::SampledDeviation(const DeviationMap& map, size_t channel)
  : mMap(map), mChannel(channel)
{
  const size_t nh = map.hAnglesDeg.size(), nv = map.vAnglesDeg.size();
  if (channel >= map.channels() || nh < 2 || nv < 2 || map.data.width != static_cast<int>(nh) ||
    map.data.height != static_cast<int>(nv))
    throw LensError("deviation map: channel or size out of range");
  // d(deviation)/dt at the nodes by central differences in tangents (one
  // sided at the edges).
  auto tan = [](double deg) { return std::tan(deg * M_PI / 180); };
  mJacobian.resize(nh * nv);
  for (size_t v = 0; v < nv; ++v)
    for (size_t h = 0; h < nh; ++h)
    {
      const size_t h0 = h ? h - 1 : 0, h1 = std::min(h + 1, nh - 1);
      const size_t v0 = v ? v - 1 : 0, v1 = std::min(v + 1, nv - 1);
      const double dtx = tan(map.hAnglesDeg[h1]) - tan(map.hAnglesDeg[h0]);
      const double dty = tan(map.vAnglesDeg[v1]) - tan(map.vAnglesDeg[v0]);
      mJacobian[v * nh + h] = { (map.at(channel, 0, h1, v) - map.at(channel, 0, h0, v)) / dtx,
        (map.at(channel, 1, h1, v) - map.at(channel, 1, h0, v)) / dtx,
        (map.at(channel, 0, h, v1) - map.at(channel, 0, h, v0)) / dty,
        (map.at(channel, 1, h, v1) - map.at(channel, 1, h, v0)) / dty };
    }
}

void SampledDeviation::cell(const std::vector<double>& axis, double tangent, size_t& i, double& f)
{
  const double deg = std::atan(tangent) * 180 / M_PI;
  const double step = (axis.back() - axis.front()) / (axis.size() - 1);
  const double u = std::clamp((deg - axis.front()) / step, 0.0, static_cast<double>(axis.size() - 1));
  i = std::min(static_cast<size_t>(u), axis.size() - 2);
  f = u - i;
}

glm::dvec2 SampledDeviation::exitAt(glm::dvec2 t, size_t h, size_t v, double fh, double fv) const
{
  glm::dvec2 d;
  for (int k = 0; k < 2; ++k)
    d[k] = (1 - fv) * ((1 - fh) * mMap.at(mChannel, k, h, v) + fh * mMap.at(mChannel, k, h + 1, v)) +
      fv * ((1 - fh) * mMap.at(mChannel, k, h, v + 1) + fh * mMap.at(mChannel, k, h + 1, v + 1));
  return t + d;
}

glm::dmat2 SampledDeviation::jacobianAt(size_t h, size_t v, double fh, double fv) const
{
  const size_t nh = mMap.hAnglesDeg.size();
  auto J = [&](size_t a, size_t b) { return mJacobian[b * nh + a]; };
  const glm::dvec4 j = (1 - fv) * ((1 - fh) * J(h, v) + fh * J(h + 1, v)) + fv * ((1 - fh) * J(h, v + 1) + fh * J(h + 1, v + 1));
  // Columns: d/dtx, d/dty.
  return glm::dmat2(1.0) + glm::dmat2(j.x, j.y, j.z, j.w);
}

glm::dvec2 SampledDeviation::exitTangents(glm::dvec2 t) const
{
  size_t h, v;
  double fh, fv;
  cell(mMap.hAnglesDeg, t.x, h, fh);
  cell(mMap.vAnglesDeg, t.y, v, fv);
  return exitAt(t, h, v, fh, fv);
}

glm::dmat2 SampledDeviation::deviationJacobian(glm::dvec2 t) const
{
  size_t h, v;
  double fh, fv;
  cell(mMap.hAnglesDeg, t.x, h, fh);
  cell(mMap.vAnglesDeg, t.y, v, fv);
  return jacobianAt(h, v, fh, fv);
}

void SampledDeviation::exitTangentsOnRow(const double* tx, size_t n, double ty, glm::dvec2* te, glm::dmat2* J) const
{
  size_t v;
  double fv;
  cell(mMap.vAnglesDeg, ty, v, fv);
  for (size_t i = 0; i < n; ++i)
  {
    size_t h;
    double fh;
    cell(mMap.hAnglesDeg, tx[i], h, fh);
    te[i] = exitAt(glm::dvec2(tx[i], ty), h, v, fh, fv);
    if (J)
      J[i] = jacobianAt(h, v, fh, fv);
  }
}

DeviationMap sampleDeviationMap(const std::vector<const DeviationModel*>& channels,
  const std::vector<double>& wavelengthsNm, double reachDeg, double stepDeg)
{
  if (channels.empty() || channels.size() != wavelengthsNm.size())
    throw LensError("deviation map: one deviation per wavelength");
  DeviationMap m;
  m.leverMm = channels[0]->leverMm();
  m.fittingCrossYMm = channels[0]->fittingCrossYMm();
  m.wavelengthsNm = wavelengthsNm;
  const int n = 2 * static_cast<int>(std::ceil(reachDeg / stepDeg)) + 1;
  for (int i = 0; i < n; ++i)
    m.hAnglesDeg.push_back(-reachDeg + (2 * reachDeg) * i / (n - 1));
  m.vAnglesDeg = m.hAnglesDeg;
  m.data = PlanarImage(n, n, static_cast<int>(2 * channels.size()));
  for (size_t c = 0; c < channels.size(); ++c)
    for (int v = 0; v < n; ++v)
      for (int h = 0; h < n; ++h)
      {
        const glm::dvec2 t(std::tan(m.hAnglesDeg[h] * M_PI / 180), std::tan(m.vAnglesDeg[v] * M_PI / 180));
        const glm::dvec2 d = channels[c]->exitTangents(t) - t;
        m.data.at(static_cast<int>(2 * c), n - 1 - v, h) = static_cast<float>(d.x);
        m.data.at(static_cast<int>(2 * c + 1), n - 1 - v, h) = static_cast<float>(d.y);
      }
  return m;
}

void singularValues(const glm::dmat2& m, double& sMax, double& sMin)
{
  // Of m^T m: eigenvalues of a symmetric 2 x 2.
  const glm::dmat2 a = glm::transpose(m) * m;
  const double tr = a[0][0] + a[1][1], det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
  const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
  sMax = std::sqrt(std::max(0.0, tr / 2 + disc));
  sMin = std::sqrt(std::max(0.0, tr / 2 - disc));
}

DistortionAt distortionAt(const DeviationModel& d, double x, double y, const glm::dmat2& jRef)
{
  const glm::dvec2 t(x / d.leverMm(), (y - d.fittingCrossYMm()) / d.leverMm());
  const glm::dmat2 J = d.magnification(t);
  double sMax, sMin, gain, swim, unused;
  singularValues(J, sMax, sMin);
  singularValues(J - glm::dmat2(1.0), gain, unused);
  singularValues(J - jRef, swim, unused);
  return { 100 * glm::length(d.exitTangents(t) - t), 0.5 * (sMax + sMin), sMax / std::max(1e-12, sMin), gain, swim };
}

DistortionFigures distortionFigures(const DeviationModel& d, const LensDesign* design, double radius)
{
  DistortionFigures f;
  const glm::dmat2 jRef = d.magnification(glm::dvec2(0));
  for (double y = -radius; y <= radius; y += 0.5)
    for (double x = -radius; x <= radius; x += 0.5)
    {
      if (x * x + y * y > radius * radius)
        continue;
      const DistortionAt at = distortionAt(d, x, y, jRef);
      f.maxPrismD = std::max(f.maxPrismD, at.prismD);
      f.minMagnification = std::min(f.minMagnification, at.magnification);
      f.maxMagnification = std::max(f.maxMagnification, at.magnification);
      f.maxAnisotropy = std::max(f.maxAnisotropy, at.anisotropy);
      const bool clear = !design || plusCylinder(design->surfacePowerAtLensPoint(x, y)).cylinder < 0.5;
      double& g = clear ? f.maxMotionGainClear : f.maxMotionGainPeriphery;
      double& w = clear ? f.maxSwimClear : f.maxSwimPeriphery;
      g = std::max(g, at.motionGain);
      w = std::max(w, at.swim);
    }
  return f;
}
} // namespace lenssim
