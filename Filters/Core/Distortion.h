#pragma once
// What a lens does to directions (brief section 8): for each line of sight of
// the eye, which object direction it sees; the Jacobian of that map
// (magnification, anisotropic distortion), the motion gain and the swim; the
// dispersion of the lens material. Thin lens, the gaze model of section 5: a
// line of sight leaves the eye's centre of rotation with tangents t, crosses
// the lens at p = (s tx, y_fc + s ty) and leaves it with tangents
// t' = t - grad f(p) + prism, where f is the whole lens (the distance
// prescription's quadric plus the design) and the prism term is the
// prescribed (and thinning) prism, pointing to its base. Plain C++.
#include "LensDesign.h"
#include "LensModel.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>

namespace lenssim
{
// A prism in prism diopters with its base direction in the wearer's frame
// (degrees counter-clockwise from +x): it deviates every ray toward the base,
// so the image moves toward the apex.
struct Prism
{
  double amountD = 0;
  double baseDeg = 0;
  // The constant it adds to exit tangents.
  glm::dvec2 tangentOffset() const;
};
// "AMOUNT,BASE_DEG" (e.g. "2,270" = 2 prism diopters base down); throws
// LensError naming `what`.
Prism parsePrism(const std::string& text, const std::string& what);

// Two-term Cauchy law n(l) = A + B / l^2 through n_d (587.6 nm) with
// n_F - n_C = (n_d - 1) / V_d (486.1 and 656.3 nm): the factor
// (n(l) - 1) / (n_d - 1) by which a thin lens's deviation and power scale at
// wavelength l.
double dispersionScale(double indexD, double abbeD, double wavelengthNm);

// Lens materials: n_d and V_d.
struct LensMaterial
{
  double index = 1.5;
  double abbe = 58;
};
// cr39 | polycarbonate | 1.67 | 1.74; throws LensError.
LensMaterial parseLensMaterial(const std::string& name);

// Which object direction each line of sight sees: the interface the warp
// and the figures use, served by a lens (LensDeviation, below) or by a lens
// model's stored map (SampledDeviation).
class DeviationModel
{
public:
  virtual ~DeviationModel() = default;
  // Exit tangents t' of the line of sight t: the object direction for an
  // object at infinity.
  virtual glm::dvec2 exitTangents(glm::dvec2 t) const = 0;
  // dt'/dt (dimensionless).
  virtual glm::dmat2 deviationJacobian(glm::dvec2 t) const = 0;
  // The same along a row of lines of sight (tx[i], ty), i < n: te[i] =
  // exitTangents and, where J is not null, J[i] = deviationJacobian, the
  // same values point by point (a warp plan's rows). A stored map locates
  // the row's cell once and each point's column once for both (its atan had
  // been two thirds of making a plan).
  virtual void exitTangentsOnRow(const double* tx, size_t n, double ty, glm::dvec2* te, glm::dmat2* J) const;
  // s and y_fc: where the line of sight crosses the lens.
  virtual double leverMm() const = 0;
  virtual double fittingCrossYMm() const = 0;

  // Where the line of sight t crosses the lens (mm, lens coordinates).
  glm::dvec2 lensPoint(glm::dvec2 t) const { return { leverMm() * t.x, fittingCrossYMm() + leverMm() * t.y }; }
  // J = (dt'/dt)^-1: eye-direction change per object-direction change (the
  // magnification matrix; motion gain J - I).
  glm::dmat2 magnification(glm::dvec2 t) const { return glm::inverse(deviationJacobian(t)); }
  // The object direction (tangents, seen from the centre of rotation) of the
  // point at `distanceM` from the centre of rotation on the ray that leaves
  // the lens point with tangents t'; +inf gives t'. The parallax term: this
  // differs from t' by about s^2 F / d.
  glm::dvec2 objectTangents(glm::dvec2 t, double distanceM) const;
  // The inverse at infinity: the line of sight that sees object tangents
  // `tObject` (Newton on exitTangents; converges in a few steps wherever the
  // map is invertible). Returns false where it does not converge.
  bool eyeTangents(glm::dvec2 tObject, glm::dvec2& t) const;
};

// The object direction of the point at `distanceM` from the centre of
// rotation on the ray that leaves the lens point of line of sight t with exit
// tangents te (what DeviationModel::objectTangents computes, for callers that
// keep te).
glm::dvec2 objectTangentsOfRay(glm::dvec2 t, glm::dvec2 te, double distanceM, double leverMm);
// The same ray, kept for several distances (the warp's depth fixed point
// asks for two or three per pixel): what does not depend on the distance is
// computed once; at() gives objectTangentsOfRay's bits.
struct RayToObject
{
  // The centre of rotation at the origin, looking along -z; the lens point
  // at s t on the plane z = -s. The ray X(l) = L + l D meets the sphere of
  // radius d about the centre of rotation at l >= 0.
  glm::dvec3 L, D;
  double a, b, LL;
  glm::dvec2 te;
  RayToObject(glm::dvec2 t, glm::dvec2 exit, double leverMm)
    : L(leverMm * 1e-3 * t.x, leverMm * 1e-3 * t.y, -leverMm * 1e-3), D(exit.x, exit.y, -1.0), a(glm::dot(D, D)),
      b(glm::dot(L, D)), LL(glm::dot(L, L)), te(exit)
  {
  }
  glm::dvec2 at(double d) const
  {
    if (std::isinf(d))
      return te;
    const double c = LL - d * d;
    const double disc = b * b - a * c;
    // An object nearer than the lens point cannot be seen through it; take
    // the lens point itself then (the caller's depth is then meaningless).
    const double l = disc > 0 ? std::max(0.0, (-b + std::sqrt(disc)) / a) : 0.0;
    const glm::dvec3 X = L + l * D;
    const double perZ = 1 / -X.z; // one division, not two
    return { X.x * perZ, X.y * perZ };
  }
};

class LensDeviation : public DeviationModel
{
public:
  struct Options
  {
    double leverMm = 25.5;          // s: lens to the eye's centre of rotation
    double fittingCrossYMm = 0;     // y_fc: the primary gaze's lens point above the prism reference point
    glm::dmat2 prescription{ 0.0 }; // the distance prescription's power matrix (D, wearer's frame)
    const LensDesign* design = nullptr; // the design beyond the prescription (may be null); not owned
    Prism prism;                    // prescribed plus thinning prism
    double scale = 1;               // dispersion: every deviation and power times this
  };
  explicit LensDeviation(const Options& o);

  glm::dvec2 exitTangents(glm::dvec2 t) const override;
  // I - s (Hessian of the whole lens).
  glm::dmat2 deviationJacobian(glm::dvec2 t) const override;
  double leverMm() const override { return mO.leverMm; }
  double fittingCrossYMm() const override { return mO.fittingCrossYMm; }
  const Options& options() const { return mO; }

private:
  Options mO;
};

// A lens model's stored deviation map (format version 2), one channel of it:
// bilinear in angle between its nodes, clamped at its edge; the Jacobian from
// central differences at the nodes, bilinear between them.
class SampledDeviation : public DeviationModel
{
public:
  SampledDeviation(const DeviationMap& map, size_t channel);
  glm::dvec2 exitTangents(glm::dvec2 t) const override;
  glm::dmat2 deviationJacobian(glm::dvec2 t) const override;
  void exitTangentsOnRow(const double* tx, size_t n, double ty, glm::dvec2* te, glm::dmat2* J) const override;
  double leverMm() const override { return mMap.leverMm; }
  double fittingCrossYMm() const override { return mMap.fittingCrossYMm; }

private:
  const DeviationMap& mMap;
  size_t mChannel;
  std::vector<glm::dvec4> mJacobian; // (d dx/d tx, d dy/d tx, d dx/d ty, d dy/d ty) per node
  // A tangent's cell along an axis of angles (degrees): its lower node and the fraction beyond it.
  static void cell(const std::vector<double>& axis, double tangent, size_t& i, double& f);
  glm::dvec2 exitAt(glm::dvec2 t, size_t h, size_t v, double fh, double fv) const;
  glm::dmat2 jacobianAt(size_t h, size_t v, double fh, double fv) const;
};

// Samples `lens` over eye directions (a regular grid of angles, `stepDeg`
// apart, out to `reachDeg` each way) into a map for a lens model; one channel
// per deviation given.
DeviationMap sampleDeviationMap(const std::vector<const DeviationModel*>& channels,
  const std::vector<double>& wavelengthsNm, double reachDeg, double stepDeg);

// What a lens does to the line of sight through lens point (x, y) mm:
// prism diopters 100 |t' - t|; the mean and the ratio of the singular values
// of J (magnification, anisotropy); |J - I| (motion gain) and |J - jRef|
// (swim against the primary gaze's J), spectral norms.
struct DistortionAt
{
  double prismD, magnification, anisotropy, motionGain, swim;
};
DistortionAt distortionAt(const DeviationModel& d, double xMm, double yMm, const glm::dmat2& jRef);

// The four maps of a lens over eye directions, and their largest values.
struct DistortionFigures
{
  double maxPrismD = 0;            // prism diopters, 100 |t' - t|
  double minMagnification = 1e300; // mean of J's singular values
  double maxMagnification = 0;
  double maxAnisotropy = 1;        // ratio of J's singular values
  double maxMotionGainClear = 0;   // |J - I| (spectral norm) in the clear zones
  double maxMotionGainPeriphery = 0;
  double maxSwimClear = 0;         // |J(e) - J(e_ref)| in the clear zones
  double maxSwimPeriphery = 0;
};
// Over lens points within `radiusMm` of the prism reference point, where the
// design (if any) says what is clear (cylinder below 0.5 D) and what is
// periphery.
DistortionFigures distortionFigures(const DeviationModel& d, const LensDesign* design, double radiusMm = 20.0);

// The spectral norm of a 2 x 2 matrix and its singular values.
void singularValues(const glm::dmat2& m, double& sMax, double& sMin);
} // namespace lenssim
