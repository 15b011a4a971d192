#include "GroundTruth.h"

#include "ColorImage.h"
#include "LensError.h"
#include "WindowCapture.h"

#include <vtkCamera.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include <cmath>

namespace lenssim
{
PlanarImage renderGroundTruth(Simulator& sim, const GroundTruthOptions& o)
{
  if (o.samples < 1 || o.samples > 100000 || !(o.pupilMm > 0) || !(o.focusM > 0))
    throw LensError("ground truth: samples 1 to 100000, pupil and focus distance positive");
  vtkCamera* cam = sim.camera();
  double pos[3], fp[3], up[3], dir[3];
  cam->GetPosition(pos);
  cam->GetFocalPoint(fp);
  cam->GetViewUp(up);
  cam->GetDirectionOfProjection(dir);
  double right[3] = { dir[1] * up[2] - dir[2] * up[1], dir[2] * up[0] - dir[0] * up[2], dir[0] * up[1] - dir[1] * up[0] };
  const double rn = std::sqrt(right[0] * right[0] + right[1] * right[1] + right[2] * right[2]);
  for (double& v : right)
    v /= rn;
  // Orthogonal up in the view plane.
  double u[3] = { right[1] * dir[2] - right[2] * dir[1], right[2] * dir[0] - right[0] * dir[2],
    right[0] * dir[1] - right[1] * dir[0] };
  const DisplayGeometry disp = sim.display();
  const double tanH = std::tan(disp.fovHDeg * M_PI / 360.0);
  const double tanV = tanH * disp.height / disp.width;
  const double R = o.pupilMm * 0.5e-3;
  PlanarImage acc(disp.width, disp.height, 3);
  vtkRenderWindow* win = sim.sceneWindow();
  for (int k = 0; k < o.samples; ++k)
  {
    // Fermat spiral: area-uniform points over the pupil disk.
    const double rho = R * std::sqrt((k + 0.5) / o.samples);
    const double phi = k * M_PI * (3.0 - std::sqrt(5.0));
    const double ox = rho * std::cos(phi), oy = rho * std::sin(phi);
    double p[3], f[3];
    for (int i = 0; i < 3; ++i)
    {
      p[i] = pos[i] + ox * right[i] + oy * u[i];
      f[i] = fp[i] + ox * right[i] + oy * u[i];
    }
    cam->SetPosition(p);
    cam->SetFocalPoint(f);
    cam->SetViewUp(up);
    // Shear the frustum so that the plane at the focus distance stays put:
    // a point there is seen from the moved eye at -offset / focus, and the
    // window centre is in units of the view plane's half size.
    cam->SetWindowCenter(-ox / (o.focusM * tanH), -oy / (o.focusM * tanV));
    sim.sceneRenderer()->ResetCameraClippingRange();
    win->Render();
    const PlanarImage frame = captureWindow(win);
    for (size_t i = 0; i < acc.data.size(); ++i)
      acc.data[i] += static_cast<float>(srgbToLinear(frame.data[i]) / o.samples);
  }
  cam->SetPosition(pos);
  cam->SetFocalPoint(fp);
  cam->SetViewUp(up);
  cam->SetWindowCenter(0, 0);
  return acc;
}

LensGeneratorOptions eyeLensForGroundTruth(const GroundTruthOptions& o, double maxVergenceD, double pitchArcmin)
{
  LensGeneratorOptions g;
  g.preset = LensPreset::Eye;
  g.model = PSFModel::Geometric;
  g.pupilMm = o.pupilMm;
  g.fixationM = o.focusM;
  g.accommodationD = 20; // whatever the focus needs
  g.vertexMm = 0;
  g.rotationCentreMm = 0; // the pupil at the projection centre, as in the accumulation
  g.pitchArcmin = pitchArcmin;
  for (double v = 0; v <= maxVergenceD + 1e-9; v += 0.125)
    g.depths.push_back(v);
  g.depthAxis = DepthAxis::VergenceD;
  return g;
}
} // namespace lenssim
