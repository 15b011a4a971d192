#pragma once
// Spectacle lens designs: the power a lens zone adds beyond the wearer's
// distance prescription, for a gaze direction (brief sections 5 and 6).
// Plain C++; lens coordinates in millimetres in the wearer's frame, origin at
// the prism reference point.
#include "LensSurface.h"
#include "Refraction.h"

#include <glm/glm.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace lenssim
{
// Where a gaze crosses the lens: the eye rotates about its centre, which is
// `leverMm` (vertex + cornea-to-rotation-centre) behind the lens.
struct GazeGeometry
{
  double leverMm = 25.5;
  double fittingCrossYMm = 0; // lens point of the primary gaze (x = 0)
  glm::dvec2 lensPoint(double tx, double ty) const { return { leverMm * tx, fittingCrossYMm + leverMm * ty }; }
};

class LensDesign
{
public:
  virtual ~LensDesign() = default;
  // Zone power matrix (D, wearer's frame) for a gaze with tangents (tx, ty).
  virtual glm::dmat2 zonePower(double tx, double ty) const = 0;
  // False where the design has no data (outside a measured power map).
  virtual bool covers(double /*tx*/, double /*ty*/) const { return true; }
  // Gradient of the design's lens function f at a lens point (mm): the ray
  // there is deviated by -gradient (radians; brief section 8). Zero at the
  // prism reference point; the distance prescription is not included.
  virtual glm::dvec2 gradientAtLensPoint(double /*xMm*/, double /*yMm*/) const { return glm::dvec2(0); }
  // Its Hessian there (D): the surface's own power, without the oblique
  // astigmatism zonePower adds for a single-vision lens.
  virtual glm::dmat2 surfacePowerAtLensPoint(double /*xMm*/, double /*yMm*/) const { return glm::dmat2(0.0); }
  virtual std::string describe() const = 0;
};

// No spectacle lens: the eye alone.
std::unique_ptr<LensDesign> makeNoLens();

// A thin spherical (or sphero-cylindrical) lens of index n, with the oblique
// astigmatism a rotating eye meets through it (Coddington's equations traced
// through both surfaces of the given front curve).
struct SingleVisionParams
{
  SphereCylinder extra;        // power beyond the distance prescription (wearer's axis)
  double prescriptionSphere = 0; // the lens's distance sphere (sets its total power)
  double index = 1.5;
  double baseCurveD = NAN;     // front surface power; NaN = best form (Vogel's rule)
  double leverMm = 25.5;
};
std::unique_ptr<LensDesign> makeSingleVision(const SingleVisionParams& p);
// Coddington through a thin lens: (sagittal, tangential) power errors in D for
// a ray from the rotation centre at angle thetaRad to the axis, object at
// infinity, relative to the far-point sphere. Exposed for tests.
void obliqueErrors(double totalPowerD, double frontPowerD, double index, double leverMm, double thetaRad,
  double& sagittalErrD, double& tangentialErrD);
double vogelBaseCurve(double totalPowerD);

// A progressive addition lens designed as a surface (brief section 6): the
// weighted least-squares functional of mean power against a target, cylinder
// and a thin-plate term, on a grid over the whole lens (LensSurface.h).
enum class ProgressiveStyle
{
  Soft, // narrower clear zones, gentler lateral cylinder
  Hard  // wider clear zones, steeper lateral cylinder
};
const char* progressiveStyleName(ProgressiveStyle s);
ProgressiveStyle parseProgressiveStyle(const std::string& name); // throws LensError

struct ProgressiveParams
{
  double addD = 2.0;
  double corridorMm = 14.0;     // fitting cross to where the full add is reached
  double insetMm = 2.5;
  double fittingCrossYMm = 4.0; // above the prism reference point
  double nearPointYMm = -14.0;  // below the prism reference point
  ProgressiveStyle style = ProgressiveStyle::Soft;
  bool rightEye = true;
  double leverMm = 25.5;
  // The design grid: (2 halfWidth / spacing + 1)^2 nodes.
  double halfWidthMm = 32.0;
  double spacingMm = 0.5;
};
class ProgressiveDesign : public LensDesign
{
public:
  explicit ProgressiveDesign(const ProgressiveParams& p); // solves the surface
  glm::dmat2 zonePower(double tx, double ty) const override;
  std::string describe() const override;
  glm::dvec2 gradientAtLensPoint(double xMm, double yMm) const override { return mSurface.gradient(xMm, yMm); }
  glm::dmat2 surfacePowerAtLensPoint(double xMm, double yMm) const override { return mSurface.hessian(xMm, yMm); }
  // Surface power matrix at lens point (mm).
  glm::dmat2 powerAtLensPoint(double xMm, double yMm) const { return mSurface.hessian(xMm, yMm); }
  // The meridian (the umbilic line the design keeps): its lens x at height y.
  double meridianX(double yMm) const;
  // The lens point of the meridian at design depth t (mm below the fitting
  // cross).
  glm::dvec2 umbilicPoint(double depthMm) const { return { meridianX(mP.fittingCrossYMm - depthMm), mP.fittingCrossYMm - depthMm }; }
  // The near reference point: on the meridian at the near point's height.
  glm::dvec2 nearReferencePoint() const { return { meridianX(mP.nearPointYMm), mP.nearPointYMm }; }
  // The target mean power along the corridor at lens height y (mm) and its
  // derivative (D/mm).
  double addAt(double yMm, double* slopeDPerMm = nullptr) const;
  const ProgressiveParams& params() const { return mP; }
  const LensSurface& surface() const { return mSurface; }
  double solveSeconds() const { return mSolveSeconds; }

private:
  ProgressiveParams mP;
  LensSurface mSurface;
  double mSolveSeconds = 0;
};

// What a designer reads off a progressive lens, all on lens x lines through
// the clear zones (mm, D); evaluated within `radiusMm` of the prism reference
// point (the 40 mm circle the maps draw).
struct ProgressiveFigures
{
  double maxCylinderD = 0;      // the largest (unwanted) cylinder within the circle
  double nearPowerD = 0;        // mean power at the near reference point
  double nearWidthMm = 0;       // 0.5 D cylinder, through the near reference point
  double farWidthMm = 0;        // 0.5 D cylinder, 5 mm above the fitting cross
  double corridorWidthMm = 0;   // 0.5 D cylinder, at the steepest point of the profile
  double minkwitzWidthMm = 0;   // Minkwitz's estimate there
  double steepestYMm = 0;
};
ProgressiveFigures progressiveFigures(const ProgressiveDesign& d, double radiusMm = 20.0);
// The figures as lines for people (make-lens --maps).
std::string progressiveFiguresText(const ProgressiveDesign& d);
// Width (mm) of the run of lens x around x0 at height y where cylinder stays
// below `thresholdD`, each side limited to `limitMm` from x0.
double clearWidth(const std::function<glm::dmat2(double, double)>& powerAt, double x0,
  double y, double thresholdD, double limitMm);

// A lens measured by a lens mapper: CSV with columns x_mm, y_mm, sphere_D,
// cylinder_D, axis_deg (plus-cylinder form, wearer's frame, power beyond the
// distance prescription), on a regular grid or scattered. The PSFs use the
// measured power (interpolated); the deviation comes from the surface
// integrated from it by least squares, as a design's would.
class PowerMapDesign : public LensDesign
{
public:
  PowerMapDesign(const std::string& csvPath, double leverMm, double fittingCrossYMm);
  glm::dmat2 zonePower(double tx, double ty) const override;
  bool covers(double tx, double ty) const override;
  std::string describe() const override;
  glm::dvec2 gradientAtLensPoint(double xMm, double yMm) const override { return mSurface.gradient(xMm, yMm); }
  glm::dmat2 surfacePowerAtLensPoint(double xMm, double yMm) const override { return mSurface.hessian(xMm, yMm); }
  glm::dmat2 powerAtLensPoint(double xMm, double yMm) const;
  bool coversLensPoint(double xMm, double yMm) const;
  const LensSurface& surface() const { return mSurface; }
  double fittingCrossYMm() const { return mGaze.fittingCrossYMm; }

private:
  struct Sample
  {
    glm::dvec2 p;
    glm::dmat2 power;
  };
  std::string mPath;
  std::vector<Sample> mSamples;
  double mSpacing = 1; // typical distance to the nearest neighbour, mm
  GazeGeometry mGaze;
  LensSurface mSurface;
};
} // namespace lenssim
