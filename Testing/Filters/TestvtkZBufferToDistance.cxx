// The depth filter recovers known distances from a real render: three planes
// facing the camera at 0.4, 0.7 and 5 m, each filling a third of the view.
#include "vtkZBufferToDistance.h"

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPlaneSource.h>
#include <vtkPolyDataMapper.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkWindowToImageFilter.h>

#include <gtest/gtest.h>

#include <cmath>

namespace
{
void addPlane(vtkRenderer* ren, double x0, double x1, double z)
{
  // A plane at depth z spanning horizontal tangents [x0, x1] and all heights.
  vtkNew<vtkPlaneSource> p;
  p->SetOrigin(x0 * z, -z, -z);
  p->SetPoint1(x1 * z, -z, -z);
  p->SetPoint2(x0 * z, z, -z);
  vtkNew<vtkPolyDataMapper> m;
  m->SetInputConnection(p->GetOutputPort());
  vtkNew<vtkActor> a;
  a->SetMapper(m);
  ren->AddActor(a);
}
// The z-buffer of a rendered window converted by the filter, with the
// window's camera.
vtkSmartPointer<vtkZBufferToDistance> distanceOf(vtkRenderWindow* win, vtkCamera* cam)
{
  auto zb = vtkSmartPointer<vtkWindowToImageFilter>::New();
  zb->SetInput(win);
  zb->SetInputBufferTypeToZBuffer();
  zb->ReadFrontBufferOff();
  auto dist = vtkSmartPointer<vtkZBufferToDistance>::New();
  dist->SetInputConnection(zb->GetOutputPort());
  dist->SetCamera(cam);
  dist->Update();
  return dist;
}
} // namespace

TEST(vtkZBufferToDistance, RecoversPlanesAt40cm70cmAnd5m)
{
  for (bool horizontalAngle : { true, false })
  {
    vtkNew<vtkRenderWindow> win;
    win->SetOffScreenRendering(1);
    win->SetSize(300, 200);
    win->SetMultiSamples(0);
    vtkNew<vtkRenderer> ren;
    win->AddRenderer(ren);
    const double t = std::tan(30 * M_PI / 180); // 60 degrees across
    addPlane(ren, -2 * t, -t / 3, 0.4);
    addPlane(ren, -t / 3, t / 3, 0.7);
    addPlane(ren, t / 3, 2 * t, 5.0);
    vtkCamera* cam = ren->GetActiveCamera();
    cam->SetPosition(0, 0, 0);
    cam->SetFocalPoint(0, 0, -1);
    cam->SetViewUp(0, 1, 0);
    cam->SetUseHorizontalViewAngle(horizontalAngle);
    cam->SetViewAngle(horizontalAngle ? 60 : 2 * std::atan(t * 200 / 300) * 180 / M_PI);
    ren->ResetCameraClippingRange();
    win->Render();
    auto dist = distanceOf(win, cam);
    EXPECT_NEAR(dist->GetFieldOfViewH(), 60.0, 1e-6);
    vtkImageData* d = dist->GetOutput();
    const double p = 2 * t / 300;
    int checked = 0;
    for (int j = 5; j < 200; j += 10)
      for (int i = 5; i < 300; i += 7)
      {
        const double xt = (i + 0.5 - 150) * p, yt = (j + 0.5 - 100) * p;
        if (std::abs(std::abs(xt) - t / 3) < 3 * p)
          continue; // the seams between planes
        const double z = xt < -t / 3 ? 0.4 : (xt < t / 3 ? 0.7 : 5.0);
        const double expected = z * std::sqrt(1 + xt * xt + yt * yt);
        const double got = d->GetScalarComponentAsDouble(i, j, 0, 0);
        ASSERT_NEAR(got, expected, 0.005 * expected) << i << " " << j;
        ++checked;
      }
    EXPECT_GT(checked, 500);
  }
}

TEST(vtkZBufferToDistance, BackgroundIsInfinity)
{
  vtkNew<vtkRenderWindow> win;
  win->SetOffScreenRendering(1);
  win->SetSize(64, 64);
  win->SetMultiSamples(0); // the z-buffer of a multisampled window is not the scene's depth
  vtkNew<vtkRenderer> ren;
  win->AddRenderer(ren);
  addPlane(ren, -0.1, 0.1, 1.0);
  ren->GetActiveCamera()->SetPosition(0, 0, 0);
  ren->GetActiveCamera()->SetFocalPoint(0, 0, -1);
  ren->ResetCameraClippingRange();
  win->Render();
  auto dist = distanceOf(win, ren->GetActiveCamera());
  EXPECT_TRUE(std::isinf(dist->GetOutput()->GetScalarComponentAsDouble(0, 0, 0, 0)));
  EXPECT_NEAR(dist->GetOutput()->GetScalarComponentAsDouble(32, 32, 0, 0), 1.0, 0.01);
}
