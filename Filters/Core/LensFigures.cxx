#include "LensFigures.h"

namespace lenssim
{
LensFigures lensFigures(const LensDesign* design, const DeviationModel* deviation, double radius)
{
  LensFigures f;
  const auto* progressive = dynamic_cast<const ProgressiveDesign*>(design);
  const auto* measured = dynamic_cast<const PowerMapDesign*>(design);
  double fittingCrossY = 0;
  if (progressive)
    fittingCrossY = progressive->params().fittingCrossYMm;
  else if (measured)
    fittingCrossY = measured->fittingCrossYMm();
  else if (deviation)
    fittingCrossY = deviation->fittingCrossYMm();
  f.farPoint = { 0.0, fittingCrossY + 5.0 };
  f.nearPoint = progressive ? progressive->nearReferencePoint() : glm::dvec2(0.0, -14.0);
  if (progressive)
  {
    // The design's own figures (make-lens --maps prints the same).
    const ProgressiveFigures p = progressiveFigures(*progressive, radius);
    f.maxCylinderD = p.maxCylinderD;
    f.farWidthMm = p.farWidthMm;
    f.intermediateWidthMm = p.corridorWidthMm;
    f.nearWidthMm = p.nearWidthMm;
  }
  else if (measured)
  {
    // A measured map: the same lines, through the points a progressive's
    // defaults put them (no corridor profile to find the steepest point).
    auto power = [&](double x, double y) { return measured->powerAtLensPoint(x, y); };
    double maxCyl = 0;
    for (double y = -radius; y <= radius; y += 0.25)
      for (double x = -radius; x <= radius; x += 0.25)
        if (x * x + y * y <= radius * radius && measured->coversLensPoint(x, y))
          maxCyl = std::max(maxCyl, plusCylinder(power(x, y)).cylinder);
    f.maxCylinderD = maxCyl;
    f.farWidthMm = clearWidth(power, f.farPoint.x, f.farPoint.y, 0.5, radius);
    f.intermediateWidthMm = clearWidth(power, 0.0, fittingCrossY - 7.0, 0.5, radius);
    f.nearWidthMm = clearWidth(power, f.nearPoint.x, f.nearPoint.y, 0.5, radius);
  }
  if (deviation)
  {
    const DistortionFigures d = distortionFigures(*deviation, design, radius);
    const glm::dmat2 jRef = deviation->magnification(glm::dvec2(0));
    f.maxPrismD = d.maxPrismD;
    f.magnificationFar = distortionAt(*deviation, f.farPoint.x, f.farPoint.y, jRef).magnification;
    f.magnificationNear = distortionAt(*deviation, f.nearPoint.x, f.nearPoint.y, jRef).magnification;
    f.motionGainClearMax = d.maxMotionGainClear;
    f.swimClearMax = d.maxSwimClear;
    // Without a design nothing is known to be periphery.
    if (design)
    {
      f.motionGainPeripheryMax = d.maxMotionGainPeriphery;
      f.swimPeripheryMax = d.maxSwimPeriphery;
    }
  }
  return f;
}
} // namespace lenssim
