#include "CommandView.h"
#include "CommandLine.h"

#include "ColorImage.h"
#include "CommandRender.h"
#include "Binocular.h"
#include "HeadPath.h"
#include "LensSource.h"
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

#include <chrono>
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
  // --compare: the other lens's simulator and views; `shownB` says which is up.
  Simulator* simA = nullptr;
  Simulator* simB = nullptr;
  Views* viewsA = nullptr;
  Views* viewsB = nullptr;
  bool shownB = false;
  bool blind = false, aIsFirst = true;
  std::string nameA, nameB;
  SessionRecorder* recorder = nullptr;
  // --stereo: `sim` is the right eye, `left` the left; the blurred view
  // shows the pair composed by `stereoMode`.
  Simulator* left = nullptr;
  double ipdM = 0.064;
  std::string stereoMode;
  CameraPose start;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  vtkRenderWindow* window = nullptr;
  vtkRenderWindowInteractor* interactor = nullptr;
  int lastX = 0, lastY = 0;
  bool dragging = false;
  int screenshots = 0;
  bool showHelp = false;
  std::string commandLine;
  // The a key's adaptive blur: --tolerance (else 1e-3) with its PSF
  // threshold; the exact methods keep the threshold they started with.
  double tolerance = 1e-3, adaptiveEps = psfEpsForTolerance(1e-3), exactEps = 1e-4;

  // Method m (lenssim::BlurMethod) with the tolerance and threshold it takes.
  void setMethod(int m)
  {
    vtkDepthDependentConvolution* blur = sim->blurFilter();
    const bool adaptive = m == static_cast<int>(BlurMethod::Adaptive);
    blur->SetMethod(m);
    blur->SetTolerance(adaptive ? tolerance : 0.0);
    blur->SetEnergyThreshold(adaptive ? adaptiveEps : exactEps);
    log(std::string("method ") + blurMethodName(static_cast<BlurMethod>(m)));
  }

  // What the subject is told the lens is: its name, or under --blind only
  // "lens 1" or "lens 2".
  std::string lensLabel() const
  {
    if (!simB)
      return sim->lens()->name;
    const bool first = shownB != aIsFirst;
    if (blind)
      return first ? "lens 1" : "lens 2";
    return shownB ? nameB : nameA;
  }

  void log(const std::string& event)
  {
    if (!recorder)
      return;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    recorder->row(headPoseOf(start, sim->camera(), t), lensLabel(),
      blurMethodName(static_cast<BlurMethod>(sim->blurFilter()->GetMethod())), event);
  }

  // --compare: the other lens, at the same head pose.
  void toggleLens()
  {
    if (!simB)
      return;
    Simulator* to = shownB ? simA : simB;
    Views* toViews = shownB ? viewsA : viewsB;
    to->camera()->DeepCopy(sim->camera());
    vtkRenderer* from[4] = { views->original(), views->blurred(), views->depthBands(), views->psfSlices() };
    vtkRenderer* next[4] = { toViews->original(), toViews->blurred(), toViews->depthBands(), toViews->psfSlices() };
    for (int i = 0; i < 4; ++i)
    {
      double vp[4];
      from[i]->GetViewport(vp);
      window->RemoveRenderer(from[i]);
      next[i]->SetViewport(vp);
      window->AddRenderer(next[i]);
    }
    sim = to;
    views = toViews;
    shownB = !shownB;
    views->setBlurredTitle("blurred through " + lensLabel());
    log("toggle " + lensLabel());
  }

  // One frame of the window: the simulator's frame, the views, the status
  // line. `simulate` false: the simulator's last frame still stands (the
  // window's first frame, when the camera has not changed since the frame
  // the views were made from; stereo shifts it), so it is shown without
  // being rendered again.
  void frame(bool simulate = true)
  {
    const SimulatorFrame& f = simulate ? sim->renderFrame() : sim->lastFrame();
    views->update();
    if (left)
    {
      // The left eye: the right eye's camera moved by the IPD along the
      // head's x axis (the head is rigid; the lenses move with it).
      left->camera()->DeepCopy(sim->camera());
      shiftSideways(left->camera(), -ipdM);
      const PlanarImage& L = left->renderFrame().blurred;
      const PlanarImage& R = f.blurred;
      if (stereoMode == "anaglyph")
        views->setBlurredPicture(duboisAnaglyph(L, R));
      else if (stereoMode == "interlaced")
      {
        // Row-interlaced for line-polarised displays: even rows left.
        PlanarImage il = R;
        for (int c = 0; c < il.channels; ++c)
          for (int r = 0; r < il.height; r += 2)
            for (int i = 0; i < il.width; ++i)
              il.at(c, r, i) = L.at(c, r, i);
        views->setBlurredPicture(il);
      }
      else
        views->setBlurredPicture(sideBySide(L, R, std::max(4, R.width / 32)));
    }
    log("");
    // Two short lines that fit the viewport; h shows every key.
    std::ostringstream s;
    s << std::fixed << std::setprecision(1) << "frame " << 1000 * f.totalSeconds << " ms (render "
      << 1000 * f.renderSeconds << ", blur " << 1000 * f.blurSeconds << ")  "
      << blurMethodName(f.stats.method) << "/" << blurModeName(static_cast<BlurMode>(sim->blurFilter()->GetMode()))
      << (f.stats.method == BlurMethod::Adaptive ? [&] {
           std::ostringstream t;
           t << " T " << std::defaultfloat << f.stats.tolerance;
           return t.str();
         }()
                                                 : std::string())
      << "\nnodes " << f.stats.nodesUsed << ", planes " << f.stats.planesUsed.size() << ", PSF windows "
      << supportRangeText(f.stats) << " px   h: " << (showHelp ? "hide the keys" : "keys");
    if (showHelp)
      s << "\ndrag: turn the head   wheel: walk   shift+click here: that pixel's PSF\n"
           "m: next method   a: exact / adaptive   g / c / l: gather / scatter / layered\n"
           "[ ]: depth plane of the PSF view   s: screenshot   q: quit\n"
           "1..9: rating   space: seen it   t: the other lens (--compare)";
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
    window->Render();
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
        s->setMethod((blur->GetMethod() + 1) % 5);
      else if (key == "a")
        s->setMethod(static_cast<int>(
          blur->GetLastStats().method == BlurMethod::Adaptive ? BlurMethod::FFT : BlurMethod::Adaptive));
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
      else if (key.size() == 1 && key[0] >= '1' && key[0] <= '9')
      {
        // A rating, logged with the pose and the lens shown.
        s->log(std::string("rating ") + key);
        std::cout << "view: rating " << key << " for " << s->lensLabel() << "\n";
        return;
      }
      else if (key == "space")
      {
        s->log("seen");
        std::cout << "view: seen (" << s->lensLabel() << ")\n";
        return;
      }
      else if (key == "t" && s->simB)
        s->toggleLens();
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
    "keys: h help, m method, a exact / adaptive (--tolerance, else 1e-3), g gather, c scatter, l layered, [ ] depth plane of the PSF view, s screenshot, q quit.");
  addSimulatorOptions(cmd, *r);
  cmd->add_option("--screenshot", *script,
    "render --frames frames turning the head, save the window to this PNG and quit (for tests and figures)");
  cmd->add_option("--frames", r->frames, "with --screenshot: frames to render first (default 1)")
    ->check(wholeNumberIn(1, 100000));
  cmd->add_option("--record", r->record,
    "log the session into this file (the head path format, '# lenssim-path 1', plus lens, method and event\n"
    "columns: every frame, ratings 1-9, space 'seen', lens toggles); `render --path FILE --as-recorded` replays it");
  cmd->add_option("--compare", r->compareLens, "LENS_B: a second lens; t toggles between the two at the same head pose");
  cmd->add_flag("--blind", r->blind, "with --compare: show 'lens 1' and 'lens 2', assigned at random from --seed (logged)");
  cmd->add_option("--seed", r->seed, "with --blind: the seed of the assignment (default from the clock; logged)");
  cmd->add_flag("--stereo", r->stereo, "both eyes: the blurred view shows the pair (--stereo-mode), the others the right eye");
  auto mode = std::make_shared<std::string>("side-by-side");
  cmd->add_option("--stereo-mode", *mode, "side-by-side (default) | anaglyph (red-cyan, Dubois) | interlaced (rows)")
    ->check(CLI::IsMember({ "side-by-side", "anaglyph", "interlaced" }));
  addPairOptions(cmd, *r);
  cmd->add_flag("--fullscreen", r->fullscreen,
    "fill the screen (with a calibrated display: --display-width-mm, --display-px, --viewing-distance-mm)");
  cmd->callback([r, script, mode, &exitCode, commandLine]() {
    finishSimulatorOptions(*r);
    if (r->stereo)
      checkIpdMm(r->ipdMm);
    if (r->stereo && !r->compareLens.empty())
      throw LensError("--stereo and --compare: not together yet (compare lenses one eye at a time)");
    if (r->stereo && !r->lensRight.empty())
      r->sim.lens = r->lensRight;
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
    if (r->blind && r->compareLens.empty())
      throw LensError("--blind needs --compare LENS_B (two lenses to tell apart)");
    std::unique_ptr<Simulator> simB;
    if (!r->compareLens.empty())
    {
      SimulatorOptions ob = r->sim;
      ob.lens = r->compareLens;
      ob.lensModel = nullptr;
      simB = std::make_unique<Simulator>(ob, &warnings);
    }
    const unsigned long long seed = r->seed >= 0 ? static_cast<unsigned long long>(r->seed)
                                                 : static_cast<unsigned long long>(
                                                     std::chrono::system_clock::now().time_since_epoch().count());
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
    session.simA = &sim;
    session.viewsA = &views;
    session.nameA = sim.lens()->name;
    std::unique_ptr<Views> viewsB;
    if (simB)
    {
      simB->camera()->DeepCopy(sim.camera());
      simB->renderFrame();
      viewsB = std::make_unique<Views>(*simB);
      session.simB = simB.get();
      session.viewsB = viewsB.get();
      session.nameB = simB->lens()->name;
      session.blind = r->blind;
      session.aIsFirst = blindLensAIsFirst(seed);
      views.setBlurredTitle("blurred through " + session.lensLabel());
    }
    std::unique_ptr<Simulator> leftEye;
    if (r->stereo)
    {
      SimulatorOptions ol = r->sim;
      ol.lensModel = r->lensLeft.empty() ? std::make_shared<const LensModel>(mirroredLens(*sim.lens()))
                                         : std::make_shared<const LensModel>(loadLens(r->lensLeft, &warnings));
      leftEye = std::make_unique<Simulator>(ol, &warnings);
      // The right eye sits half the IPD right of the cyclopean point.
      shiftSideways(sim.camera(), r->ipdMm * 0.5e-3);
      session.left = leftEye.get();
      session.ipdM = r->ipdMm * 1e-3;
      session.stereoMode = *mode;
      views.setBlurredTitle("both eyes (" + *mode + "), right eye in the other views");
    }
    session.start = cameraPoseOf(sim.camera());
    std::unique_ptr<SessionRecorder> recorder;
    if (!r->record.empty())
    {
      std::ostringstream notes;
      notes << "# lens A: " << r->sim.lens << "\n";
      if (simB)
        notes << "# lens B: " << r->compareLens << "\n# blind: " << (r->blind ? "yes" : "no") << "\n# seed: " << seed
              << "\n";
      recorder = std::make_unique<SessionRecorder>(r->record, commandLine, notes.str());
      session.recorder = recorder.get();
    }
    session.window = window;
    session.commandLine = commandLine;
    if (r->toleranceGiven)
      session.tolerance = r->sim.tolerance;
    session.adaptiveEps = r->epsGiven ? r->sim.eps : psfEpsForTolerance(session.tolerance);
    session.exactEps = r->epsGiven ? r->sim.eps : 1e-4;
    if (!script->empty())
    {
      window->SetOffScreenRendering(1);
      for (int i = 0; i < r->frames; ++i)
      {
        if (i > 0)
          sim.camera()->Yaw(0.25);
        session.frame(sim.cameraChangedSinceLastFrame());
      }
      session.frame();
      if (recorder)
        recorder->close();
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
    session.frame(sim.cameraChangedSinceLastFrame());
    interactor->Initialize();
    interactor->Start();
    if (recorder)
    {
      recorder->close();
      std::cout << "view: session recorded in " << r->record << "\n";
    }
    exitCode = 0;
  });
}
} // namespace lenssim
