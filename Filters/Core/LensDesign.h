#pragma once
// Spectacle lens designs: the power a lens zone adds beyond the wearer's
// distance prescription, for a gaze direction (brief sections 5 and 6).
// Plain C++; lens coordinates in millimetres in the wearer's frame, origin at
// the prism reference point.
#include "Refraction.h"

#include <glm/glm.hpp>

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

// A progressive addition lens, f = P(y) phi(x) + G(y) (brief section 6).
struct ProgressiveParams
{
  double addD = 2.0;
  double corridorMm = 14.0;
  double insetMm = 2.5;
  double fittingCrossYMm = 4.0; // above the prism reference point
  double nearPointYMm = -14.0;  // below the prism reference point
  double flattenMm = 3.0;       // w of phi = w^2 (sqrt(1 + x^2/w^2) - 1)
  bool rightEye = true;
  double leverMm = 25.5;
};
class ProgressiveDesign : public LensDesign
{
public:
  explicit ProgressiveDesign(const ProgressiveParams& p);
  glm::dmat2 zonePower(double tx, double ty) const override;
  std::string describe() const override;
  // Surface power matrix at lens point (mm).
  glm::dmat2 powerAtLensPoint(double xMm, double yMm) const;
  // The corridor's umbilic line: lens point at design depth t (mm below the
  // fitting cross).
  glm::dvec2 umbilicPoint(double depthMm) const;
  // Add power along the corridor at design y (mm) and its derivative (D/mm).
  double addAt(double yDesignMm, double* slopeDPerMm = nullptr) const;
  const ProgressiveParams& params() const { return mP; }

private:
  ProgressiveParams mP;
  double mRotation; // radians, about the fitting cross
};

// A lens measured by a lens mapper: CSV with columns x_mm, y_mm, sphere_D,
// cylinder_D, axis_deg (plus-cylinder form, wearer's frame, power beyond the
// distance prescription), on a regular grid or scattered.
class PowerMapDesign : public LensDesign
{
public:
  PowerMapDesign(const std::string& csvPath, double leverMm, double fittingCrossYMm);
  glm::dmat2 zonePower(double tx, double ty) const override;
  bool covers(double tx, double ty) const override;
  std::string describe() const override;
  glm::dmat2 powerAtLensPoint(double xMm, double yMm) const;
  bool coversLensPoint(double xMm, double yMm) const;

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
};
} // namespace lenssim
