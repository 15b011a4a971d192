#include "CommandView.h"

#include "ColorImage.h"
#include "CommandRender.h"
#include "HeadlessDisplay.h"
#include "LensError.h"
#include "LensSimVersion.h"
#include "Views.h"
#include "WindowCapture.h"
#include "vtkDepthDependentConvolution.h"

#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkImageData.h>
#include <vtkInteractorStyleUser.h>
#include <vtkNew.h>
#include <vtkRenderWindow.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>

#include <iomanip>
#include <iostream>
#include <sstream>

namespace lenssim
{
namespace
{
struct ViewSession
{
  Simulator* sim = nullptr;
  Views* views = nullptr;
  vtkRenderWindow* window = nullptr;
  vtkRenderWindowInteractor* interactor = nullptr;
  int lastX = 0, lastY = 0;
  bool dragging = false;
  int screenshots = 0;
  bool showHelp = false;
  std::string commandLine;

  void frame()
  {
    const SimulatorFrame& f = sim->renderFrame();
    views->update();
    // Two short lines that fit the viewport; h shows every key.
    std::ostringstream s;
    s << std::fixed << std::setprecision(1) << "frame " << 1000 * f.totalSeconds << " ms (render "
      << 1000 * f.renderSeconds << ", blur " << 1000 * f.blurSeconds << ")  "
      << blurMethodName(f.stats.method) << "/" << blurModeName(static_cast<BlurMode>(sim->blurFilter()->GetMode()))
      << "\nnodes " << f.stats.nodesUsed << ", planes " << f.stats.planesUsed.size() << ", PSF windows "
      << supportRangeText(f.stats) << " px   h: " << (showHelp ? "hide the keys" : "keys");
    if (showHelp)
      s << "\ndrag: turn the head   wheel: walk   shift+click here: that pixel's PSF\n"
           "m: next method   g / c / l: gather / scatter / layered\n"
           "[ ]: depth plane of the PSF view   s: screenshot   q: quit";
    views->setStatusText(s.str());
    window->Render();
  }

  // Which of the four viewports holds display point (x, y), 0..3.
  vtkRenderer* viewportAt(int x, int y) const
  {
    return interactor->FindPokedRenderer(x, y);
  }

  void saveScreenshot()
  {
    const PlanarImage p = captureWindow(window);
    const std::string name = "lenssim-screenshot-" + std::to_string(++screenshots) + ".png";
    writeImageFile(name, p, { "R", "G", "B" },
      { { "Software", "lenssim " LENSSIM_VERSION }, { "lenssim:command_line", commandLine } });
    std::cout << "view: saved " << name << "\n";
  }
};

void onEvent(vtkObject*, unsigned long event, void* data, void*)
{
  auto* s = static_cast<ViewSession*>(data);
  int x, y;
  s->interactor->GetEventPosition(x, y);
  vtkCamera* cam = s->sim->camera();
  switch (event)
  {
    case vtkCommand::LeftButtonPressEvent:
      if (s->interactor->GetShiftKey() && s->viewportAt(x, y) == s->views->blurred())
      {
        // Pick a pixel of the blurred view: its interpolated PSF shows in the
        // PSF view.
        vtkRenderer* ren = s->views->blurred();
        ren->SetDisplayPoint(x, y, 0);
        ren->DisplayToWorld();
        const double* w = ren->GetWorldPoint();
        const int col = static_cast<int>(std::lround(w[0]));
        const int row = s->sim->options().height - 1 - static_cast<int>(std::lround(w[1]));
        s->views->setPickedPixel(col, row);
        s->window->Render();
        return;
      }
      s->dragging = true;
      s->lastX = x;
      s->lastY = y;
      return;
    case vtkCommand::LeftButtonReleaseEvent:
      s->dragging = false;
      return;
    case vtkCommand::MouseMoveEvent:
      if (!s->dragging)
        return;
      // Turning the head: yaw and pitch about the eye.
      cam->Yaw(-0.15 * (x - s->lastX));
      cam->Pitch(0.15 * (y - s->lastY));
      cam->OrthogonalizeViewUp();
      s->lastX = x;
      s->lastY = y;
      s->frame();
      return;
    case vtkCommand::MouseWheelForwardEvent:
    case vtkCommand::MouseWheelBackwardEvent:
    {
      // Walking forward or back by 5 cm.
      double p[3], f[3], d[3];
      cam->GetPosition(p);
      cam->GetFocalPoint(f);
      cam->GetDirectionOfProjection(d);
      const double step = event == vtkCommand::MouseWheelForwardEvent ? 0.05 : -0.05;
      cam->SetPosition(p[0] + step * d[0], p[1] + step * d[1], p[2] + step * d[2]);
      cam->SetFocalPoint(f[0] + step * d[0], f[1] + step * d[1], f[2] + step * d[2]);
      s->frame();
      return;
    }
    case vtkCommand::KeyPressEvent:
    {
      const std::string key = s->interactor->GetKeySym() ? s->interactor->GetKeySym() : "";
      vtkDepthDependentConvolution* blur = s->sim->blurFilter();
      if (key == "m")
        blur->SetMethod((blur->GetMethod() + 1) % 4);
      else if (key == "g")
        blur->SetMode(0);
      else if (key == "c")
        blur->SetMode(1);
      else if (key == "l")
        blur->SetMode(2);
      else if (key == "bracketleft")
        s->views->setPlane(s->views->plane() - 1);
      else if (key == "bracketright")
        s->views->setPlane(s->views->plane() + 1);
      else if (key == "h")
        s->showHelp = !s->showHelp;
      else if (key == "s")
      {
        s->saveScreenshot();
        return;
      }
      else if (key == "q" || key == "Escape")
      {
        s->interactor->TerminateApp();
        return;
      }
      else
        return;
      s->frame();
      return;
    }
    default:
      return;
  }
}
} // namespace

void addViewCommand(CLI::App& app, int& exitCode, const std::string& commandLine)
{
  auto r = std::make_shared<RenderRequest>();
  auto script = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("view",
    "Open the simulator window (needs an X display): original, blurred, depth bands and PSF slices.\n"
    "Drag to turn the head, wheel to walk, shift+click the blurred view to see that pixel's PSF;\n"
    "keys: h help, m method, g gather, c scatter, l layered, [ ] depth plane of the PSF view, s screenshot, q quit.");
  addSimulatorOptions(cmd, *r);
  cmd->add_option("--screenshot", *script,
    "render --frames frames turning the head, save the window to this PNG and quit (for tests and figures)");
  cmd->add_option("--frames", r->frames, "with --screenshot: frames to render first (default 1)");
  cmd->add_flag("--fullscreen", r->fullscreen,
    "fill the screen (with a calibrated display: --display-width-mm, --display-px, --viewing-distance-mm)");
  cmd->callback([r, script, &exitCode, commandLine]() {
    finishSimulatorOptions(*r);
    if (r->listCameras)
    {
      std::cout << listSceneCameras(*r);
      exitCode = 0;
      return;
    }
    // view needs a display a person can see, unless it only makes a
    // screenshot.
    HeadlessDisplay display(!script->empty());
    std::vector<std::string> warnings;
    r->sim.offScreen = true;
    Simulator sim(r->sim, &warnings);
    for (const auto& w : warnings)
      std::cerr << "warning: " << w << "\n";
    const DisplayReport shown = displayReport(*r, *sim.lens(), sim.options().fovH);
    if (!shown.warning.empty())
      std::cerr << "warning: " << shown.warning << "\n";
    if (!shown.line.empty())
      std::cout << "view: " << shown.line << "\n";
    sim.renderFrame();
    Views views(sim);
    vtkNew<vtkRenderWindow> window;
    window->SetWindowName("lenssim " LENSSIM_VERSION);
    window->SetSize(1280, 1024);
    if (r->fullscreen)
      window->SetFullScreen(true);
    window->SetMultiSamples(0);
    vtkRenderer* order[4] = { views.original(), views.blurred(), views.depthBands(), views.psfSlices() };
    const double vp[4][4] = { { 0, 0.5, 0.5, 1 }, { 0.5, 0.5, 1, 1 }, { 0, 0, 0.5, 0.5 }, { 0.5, 0, 1, 0.5 } };
    for (int i = 0; i < 4; ++i)
    {
      order[i]->SetViewport(vp[i]);
      window->AddRenderer(order[i]);
    }
    ViewSession session;
    session.sim = &sim;
    session.views = &views;
    session.window = window;
    session.commandLine = commandLine;
    if (!script->empty())
    {
      window->SetOffScreenRendering(1);
      for (int i = 0; i < r->frames; ++i)
      {
        if (i > 0)
          sim.camera()->Yaw(0.25);
        session.frame();
      }
      session.frame();
      writeImageFile(*script, captureWindow(window), { "R", "G", "B" },
        { { "Software", "lenssim " LENSSIM_VERSION }, { "lenssim:command_line", commandLine } });
      std::cout << "view: saved " << *script << " after " << r->frames << " frame(s); last frame "
                << sim.lastFrame().totalSeconds << " s\n";
      exitCode = 0;
      return;
    }
    vtkNew<vtkRenderWindowInteractor> interactor;
    vtkNew<vtkInteractorStyleUser> style; // events are handled below
    interactor->SetInteractorStyle(style);
    interactor->SetRenderWindow(window);
    session.interactor = interactor;
    vtkNew<vtkCallbackCommand> cb;
    cb->SetCallback(onEvent);
    cb->SetClientData(&session);
    for (unsigned long e : { vtkCommand::LeftButtonPressEvent, vtkCommand::LeftButtonReleaseEvent,
           vtkCommand::MouseMoveEvent, vtkCommand::MouseWheelForwardEvent, vtkCommand::MouseWheelBackwardEvent,
           vtkCommand::KeyPressEvent })
      interactor->AddObserver(e, cb);
    session.frame();
    interactor->Initialize();
    interactor->Start();
    exitCode = 0;
  });
}
} // namespace lenssim
