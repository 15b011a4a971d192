#include "CommandSweep.h"
#include "CommandLine.h"

#include "AtomicFile.h"
#include "HeadlessDisplay.h"
#include "ImageFile.h"
#include "JsonFields.h"
#include "LensError.h"
#include "LensSimVersion.h"
#include "MemoryLimit.h"
#include "StudyTasks.h"
#include "Views.h"
#include "WindowCapture.h"

// MPI's C interface only (the C++ bindings are deprecated and need their own library).
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <tbb/global_control.h>

#include <vtkAxis.h>
#include <vtkCamera.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkFloatArray.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkPlotPoints.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTable.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include <X11/Xlib.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace lenssim
{
namespace fs = std::filesystem;
namespace
{
using Clock = std::chrono::steady_clock;

struct SweepCli
{
  std::string study, out;
  int jobs = 1;
  bool dryRun = false;
  int threads = 0;
};

struct TaskCli
{
  std::string study, out, hash;
  int task = -1;
  int threads = 0;
};


std::string baseName(const std::string& folder) { return fs::path(folder).filename().string(); }

// What became of a task.
struct Outcome
{
  bool ok = false;
  std::string message;
};

const char* kindName(StudyTaskKind k)
{
  return k == StudyTaskKind::Lens ? "lens" : k == StudyTaskKind::Reference ? "reference" : "job";
}

// The task's process: `lenssim sweep-task`, its output into a log; the
// last "lenssim: error:" line of the log is the failure's message.
class TaskProcess
{
public:
  TaskProcess(const std::string& exe, const std::vector<std::string>& args, const std::string& log)
  {
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(exe.c_str()));
    for (const auto& a : args)
      argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    // The sweep's own process group: Ctrl-C stops the sweep and its tasks.
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    const int rc = posix_spawn(&mPid, exe.c_str(), &fa, &attr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&attr);
    if (rc != 0)
      throw LensError("sweep: cannot start " + exe + " (" + std::strerror(rc) + ")");
  }
  pid_t pid() const { return mPid; }

private:
  pid_t mPid = -1;
};

std::string failureMessage(int status, const std::string& log)
{
  std::ifstream in(log);
  std::string line, last;
  const std::string tag = "lenssim: error: ";
  while (std::getline(in, line))
    if (line.compare(0, tag.size(), tag) == 0)
      last = line.substr(tag.size());
  if (WIFSIGNALED(status))
    return "the task's process was stopped by signal " + std::to_string(WTERMSIG(status)) + " (" +
      strsignal(WTERMSIG(status)) + ")";
  if (!last.empty())
    return last;
  return "the task's process exited with code " + std::to_string(WEXITSTATUS(status)) + " (see its log)";
}

// Which tasks can run, which ran, which failed; the same on every rank 0
// however the tasks fell.
class Scheduler
{
public:
  enum State
  {
    Todo,
    Running,
    Done,
    Failed
  };
  explicit Scheduler(const StudyPlan& plan) : mPlan(plan), mState(plan.tasks.size(), Todo), mMessage(plan.tasks.size()) {}

  void markDone(size_t t) { mState[t] = Done; }
  // The next task whose needs are done, or -1. A task whose need failed
  // fails too, naming it.
  long next()
  {
    for (size_t t = 0; t < mState.size(); ++t)
    {
      if (mState[t] != Todo)
        continue;
      bool ready = true;
      for (size_t n : mPlan.tasks[t].needs)
      {
        if (mState[n] == Failed)
        {
          finish(t, { false, "its " + std::string(kindName(mPlan.tasks[n].kind)) + " " + baseName(mPlan.tasks[n].folder) +
            " failed: " + mMessage[n] });
          ready = false;
          break;
        }
        ready = ready && mState[n] == Done;
      }
      if (ready && mState[t] == Todo)
      {
        mState[t] = Running;
        return static_cast<long>(t);
      }
    }
    return -1;
  }
  void finish(size_t t, const Outcome& o)
  {
    mState[t] = o.ok ? Done : Failed;
    mMessage[t] = o.message;
  }
  bool settled() const
  {
    return std::none_of(mState.begin(), mState.end(), [](State s) { return s == Todo || s == Running; });
  }
  size_t count(State s) const { return static_cast<size_t>(std::count(mState.begin(), mState.end(), s)); }
  State state(size_t t) const { return mState[t]; }
  const std::string& message(size_t t) const { return mMessage[t]; }

private:
  const StudyPlan& mPlan;
  std::vector<State> mState;
  std::vector<std::string> mMessage;
};

// Rough costs for --dry-run and the first estimates (measured ones replace
// them as tasks finish): seconds and bytes.
double guessSeconds(const StudyPlan& p, const StudyTask& t)
{
  if (t.kind == StudyTaskKind::Lens)
    return p.study.lenses[t.index].path.empty() ? 3.0 : 0.5;
  const double px = t.kind == StudyTaskKind::Reference
    ? static_cast<double>(p.references[t.index].width) * p.references[t.index].height
    : static_cast<double>(p.study.jobs[t.index].width) * p.study.jobs[t.index].height;
  return 1.5 + px * 2e-6; // process start and scene, then about linear in pixels
}

double guessBytes(const StudyPlan& p, const StudyTask& t)
{
  if (t.kind == StudyTaskKind::Lens)
    return p.study.lenses[t.index].path.empty() ? 5e6 : 1e4;
  if (t.kind == StudyTaskKind::Reference)
  {
    const auto& r = p.references[t.index];
    return 1.5 * 3 * r.width * r.height;
  }
  const auto& j = p.study.jobs[t.index];
  const double px = static_cast<double>(j.width) * j.height;
  double b = 4096;
  for (const auto& o : p.study.outputs)
    b += o == "blurred.exr" ? 8 * px : o == "depth.exr" ? 3 * px : o == "video.mp4" ? 250 * 0.05 * px
      : o == "summary.json" ? 4096 : 4.5 * px;
  return b;
}

std::string csvCell(const std::string& s)
{
  if (s.find_first_of(",\"\n") == std::string::npos)
    return s;
  std::string q = "\"";
  for (char c : s)
    q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string numberText(const Json& v)
{
  if (v.is_null())
    return "";
  if (v.is_string())
    return v.get<std::string>();
  if (v.is_boolean())
    return v.get<bool>() ? "true" : "false";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
  return buf;
}

std::string fixed(double v, int digits)
{
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// results.csv: one row per job in the study's order; only the study decides it.
void writeResults(const StudyPlan& p, const Scheduler& sched, const std::string& out)
{
  const Study& s = p.study;
  const auto figures = figureColumns(s);
  std::ostringstream csv;
  csv << "job,lens";
  for (const auto& w : s.sweptParameters)
    csv << "," << w;
  csv << ",scene,view,size_px,method,mode,status,message";
  for (const auto& f : figures)
    csv << "," << f;
  csv << "\n";
  Json failures = Json::array();
  for (size_t t = 0; t < p.tasks.size(); ++t)
    if (sched.state(t) == Scheduler::Failed)
      failures.push_back({ { "task", p.tasks[t].folder }, { "kind", kindName(p.tasks[t].kind) }, { "message", sched.message(t) } });
  for (size_t k = 0; k < s.jobs.size(); ++k)
  {
    const StudyJob& j = s.jobs[k];
    const size_t t = p.jobTask[k];
    const StudyLens& l = s.lenses[j.lens];
    csv << csvCell(j.folder()) << "," << csvCell(l.entry);
    for (const auto& w : s.sweptParameters)
      csv << "," << csvCell(l.params.contains(w) ? numberText(l.params.at(w)) : "");
    csv << "," << csvCell(s.scenes[j.scene].name) << "," << csvCell(s.views[j.view].name) << "," << j.width << "x"
        << j.height << "," << j.method << "," << j.mode;
    const bool ok = sched.state(t) == Scheduler::Done;
    csv << "," << (ok ? "ok" : "failed") << "," << csvCell(ok ? "" : sched.message(t));
    Json fig;
    if (ok)
      fig = readJsonFile((fs::path(out) / p.tasks[t].folder / "result.json").string()).at("figures");
    for (const auto& f : figures)
      csv << "," << (ok && fig.contains(f) ? numberText(fig.at(f)) : "");
    csv << "\n";
  }
  writeTextFile((fs::path(out) / "results.csv").string(), csv.str());
  writeTextFile((fs::path(out) / "failures.json").string(), failures.dump(2) + "\n");
}

// timings.csv: what each task took, from its timing record (this run's or
// the run that made it).
void writeTimings(const StudyPlan& p, const std::string& out)
{
  const std::vector<std::string> stages = { "generate", "render", "capture", "depth", "warp", "blur", "frame", "write",
    "video", "figures", "total" };
  std::ostringstream csv;
  csv << "task,kind";
  for (const auto& s : stages)
    csv << "," << s << "_s";
  csv << "\n";
  for (const auto& t : p.tasks)
  {
    const fs::path f = fs::path(out) / ".sweep" / "timings" / (baseName(t.folder) + ".json");
    std::error_code ec;
    if (!fs::exists(f, ec))
      continue;
    const Json j = readJsonFile(f.string());
    csv << csvCell(t.folder) << "," << kindName(t.kind);
    for (const auto& s : stages)
      csv << "," << (j["seconds"].contains(s) ? numberText(j["seconds"][s]) : "");
    csv << "\n";
  }
  writeTextFile((fs::path(out) / "timings.csv").string(), csv.str());
}

// A picture's box-filtered copy that fits in `box` pixels a side.
PlanarImage shrink(const PlanarImage& in, int box)
{
  const double k = std::max(1.0, std::max(in.width, in.height) / static_cast<double>(box));
  const int w = std::max(1, static_cast<int>(in.width / k)), h = std::max(1, static_cast<int>(in.height / k));
  PlanarImage out(w, h, 3);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < h; ++r)
      for (int x = 0; x < w; ++x)
      {
        const int r0 = static_cast<int>(r * k), r1 = std::max(r0 + 1, static_cast<int>((r + 1) * k));
        const int c0 = static_cast<int>(x * k), c1 = std::max(c0 + 1, static_cast<int>((x + 1) * k));
        double s = 0;
        int n = 0;
        for (int rr = r0; rr < std::min(r1, in.height); ++rr)
          for (int cc = c0; cc < std::min(c1, in.width); ++cc, ++n)
            s += in.at(std::min(c, in.channels - 1), rr, cc);
        out.at(c, r, x) = static_cast<float>(n ? s / n : 0);
      }
  return out;
}

// contact-sheet.png: one row per lens, one column per scene, view, size,
// method and mode, each labelled; a failed job is a grey cell so marked.
std::string writeContactSheet(const StudyPlan& p, const Scheduler& sched, const std::string& out)
{
  const Study& s = p.study;
  if (std::find(s.outputs.begin(), s.outputs.end(), "blurred.png") == s.outputs.end())
    return "no contact sheet: the study's outputs leave out blurred.png";
  std::vector<size_t> rows;
  std::vector<std::string> cols;
  std::map<std::pair<size_t, std::string>, size_t> cell;
  for (size_t k = 0; k < s.jobs.size(); ++k)
  {
    const StudyJob& j = s.jobs[k];
    std::string col = s.scenes[j.scene].name + " / " + s.views[j.view].name;
    if (j.key.find("__" + std::to_string(j.width) + "x") != std::string::npos)
      col += " / " + std::to_string(j.width) + "x" + std::to_string(j.height);
    if (j.key.find("__" + j.method) != std::string::npos)
      col += " / " + j.method;
    if (j.key.find("__" + j.mode) != std::string::npos)
      col += " / " + j.mode;
    if (std::find(rows.begin(), rows.end(), j.lens) == rows.end())
      rows.push_back(j.lens);
    if (std::find(cols.begin(), cols.end(), col) == cols.end())
      cols.push_back(col);
    cell[{ j.lens, col }] = k;
  }
  // Cells as large as the pictures, up to 240 pixels (160 for many columns).
  int largest = 16;
  for (const auto& j : s.jobs)
    largest = std::max({ largest, j.width, j.height });
  const int thumb = std::min(largest, cols.size() > 6 ? 160 : 240), gap = 6, labelW = 260, titleH = 30, headH = 24;
  const int W = labelW + static_cast<int>(cols.size()) * (thumb + gap) + gap;
  const int H = titleH + headH + static_cast<int>(rows.size()) * (thumb + gap) + gap;
  if (static_cast<double>(W) * H > 64e6)
    return "no contact sheet: " + std::to_string(rows.size()) + " x " + std::to_string(cols.size()) + " cells is too large a picture";
  PlanarImage sheet(W, H, 3);
  std::fill(sheet.data.begin(), sheet.data.end(), 1.0f);
  HeadlessDisplay display;
  vtkNew<vtkRenderWindow> win;
  win->SetOffScreenRendering(1);
  win->SetSize(W, H);
  win->SetMultiSamples(0);
  vtkNew<vtkRenderer> ren;
  ren->SetBackground(1, 1, 1);
  win->AddRenderer(ren);
  std::vector<vtkSmartPointer<vtkTextActor>> labels;
  auto label = [&](const std::string& text, int x, int yTop, int size, bool bold) {
    auto a = vtkSmartPointer<vtkTextActor>::New();
    a->SetInput(text.c_str());
    a->GetTextProperty()->SetFontSize(size);
    a->GetTextProperty()->SetColor(0.1, 0.1, 0.1);
    a->GetTextProperty()->SetBold(bold);
    a->GetTextProperty()->SetVerticalJustificationToTop();
    a->SetDisplayPosition(x, H - yTop);
    ren->AddActor2D(a);
    labels.push_back(a);
  };
  label(s.name + ": blurred views, one row per lens (" + std::to_string(s.jobs.size()) + " jobs)", gap, 6, 16, true);
  for (size_t c = 0; c < cols.size(); ++c)
    label(cols[c], labelW + gap + static_cast<int>(c) * (thumb + gap), titleH + 2, 13, false);
  for (size_t r = 0; r < rows.size(); ++r)
  {
    const int y0 = titleH + headH + static_cast<int>(r) * (thumb + gap);
    std::string name = s.lenses[rows[r]].key;
    // Long keys wrap at their parts.
    std::string wrapped, line;
    std::stringstream parts(name);
    std::string part;
    while (std::getline(parts, part, '_'))
    {
      if (!line.empty() && line.size() + part.size() > 28)
      {
        wrapped += line + "\n";
        line.clear();
      }
      line += (line.empty() ? "" : "_") + part;
    }
    label(wrapped + line, gap, y0 + 4, 13, false);
    for (size_t c = 0; c < cols.size(); ++c)
    {
      const int x0 = labelW + gap + static_cast<int>(c) * (thumb + gap);
      auto it = cell.find({ rows[r], cols[c] });
      if (it == cell.end())
        continue;
      const size_t t = p.jobTask[it->second];
      if (sched.state(t) != Scheduler::Done)
      {
        for (int ch = 0; ch < 3; ++ch)
          for (int y = 0; y < thumb; ++y)
            for (int x = 0; x < thumb; ++x)
              sheet.at(ch, y0 + y, x0 + x) = 0.8f;
        label("failed", x0 + 8, y0 + 8, 14, true);
        continue;
      }
      const PlanarImage img = shrink(readImageFile((fs::path(out) / p.tasks[t].folder / "blurred.png").string()), thumb);
      for (int ch = 0; ch < 3; ++ch)
        for (int y = 0; y < img.height; ++y)
          for (int x = 0; x < img.width; ++x)
            sheet.at(ch, y0 + y, x0 + x) = img.at(ch, y, x);
    }
  }
  auto image = pictureToVTK(sheet, true);
  vtkNew<vtkImageActor> actor;
  actor->SetInputData(image);
  actor->InterpolateOff();
  ren->AddActor(actor);
  vtkCamera* cam = ren->GetActiveCamera();
  cam->ParallelProjectionOn();
  cam->SetFocalPoint((W - 1) / 2.0, (H - 1) / 2.0, 0);
  cam->SetPosition((W - 1) / 2.0, (H - 1) / 2.0, 1000);
  cam->SetViewUp(0, 1, 0);
  cam->SetParallelScale(H / 2.0);
  ren->ResetCameraClippingRange();
  win->Render();
  const std::string path = (fs::path(out) / "contact-sheet.png").string();
  writeImageFile(path, captureWindow(win), { "R", "G", "B" }, { { "Software", "lenssim " LENSSIM_VERSION } }); // staged inside
  return "contact-sheet.png (" + std::to_string(rows.size()) + " x " + std::to_string(cols.size()) + ")";
}

// plots/FIGURE-vs-PARAMETER.png: each figure against each numeric swept
// lens parameter, one line per combination of everything else.
std::string writePlots(const StudyPlan& p, const Scheduler& sched, const std::string& out)
{
  const Study& s = p.study;
  std::vector<std::string> numeric;
  for (const auto& w : s.sweptParameters)
    for (const auto& l : s.lenses)
      if (l.swept.contains(w) && l.swept.at(w).is_number())
      {
        numeric.push_back(w);
        break;
      }
  if (numeric.empty())
    return "no plots: no numeric lens parameter is swept";
  const std::vector<std::string> figures = { "max_cylinder_D", "far_width_mm", "intermediate_width_mm", "near_width_mm",
    "max_prism_pD", "magnification_near_ratio", "swim_periphery_max_ratio", "ssim", "psf_rms_over_1arcmin_share" };
  std::vector<Json> fig(s.jobs.size());
  for (size_t k = 0; k < s.jobs.size(); ++k)
    if (sched.state(p.jobTask[k]) == Scheduler::Done)
      fig[k] = readJsonFile((fs::path(out) / p.tasks[p.jobTask[k]].folder / "result.json").string()).at("figures");
  const fs::path dir = fs::path(out) / "plots";
  fs::create_directories(dir);
  HeadlessDisplay display;
  const auto lensColumns = lensFigureColumns();
  int written = 0;
  for (const auto& param : numeric)
    for (const auto& name : figures)
    {
      // A lens's own figure is the same in every job of that lens: one
      // series per lens setting, one point per lens.
      const bool ofLens = std::find(lensColumns.begin(), lensColumns.end(), name) != lensColumns.end();
      std::set<size_t> lensesSeen;
      // Series: the jobs that agree on everything but `param`.
      std::map<std::string, std::vector<std::pair<double, double>>> series;
      for (size_t k = 0; k < s.jobs.size(); ++k)
      {
        const StudyJob& j = s.jobs[k];
        const StudyLens& l = s.lenses[j.lens];
        if (fig[k].is_null() || !fig[k].contains(name) || !fig[k][name].is_number() || !l.params.contains(param))
          continue;
        if (ofLens && !lensesSeen.insert(j.lens).second)
          continue;
        std::string key = l.entry;
        for (auto it = l.swept.begin(); it != l.swept.end(); ++it)
          if (it.key() != param)
            key += " " + it.key() + "=" + numberText(it.value());
        if (ofLens)
        {
          series[key].push_back({ l.params.at(param).get<double>(), fig[k][name].get<double>() });
          continue;
        }
        key += ", " + s.scenes[j.scene].name + "/" + s.views[j.view].name;
        if (j.key.find("__" + std::to_string(j.width) + "x") != std::string::npos)
          key += " " + std::to_string(j.width) + "px";
        if (j.key.find("__" + j.method) != std::string::npos)
          key += " " + j.method;
        series[key].push_back({ l.params.at(param).get<double>(), fig[k][name].get<double>() });
      }
      if (series.empty())
        continue;
      vtkNew<vtkContextView> view;
      view->GetRenderWindow()->SetOffScreenRendering(1);
      view->GetRenderWindow()->SetSize(800, 520);
      view->GetRenderer()->SetBackground(1, 1, 1);
      vtkNew<vtkChartXY> chart;
      view->GetScene()->AddItem(chart);
      chart->SetShowLegend(true);
      chart->GetLegend()->GetLabelProperties()->SetFontSize(11);
      chart->SetTitle((name + " against " + param + " (" + s.name + ")").c_str());
      chart->GetTitleProperties()->SetFontSize(14);
      chart->GetAxis(vtkAxis::BOTTOM)->SetTitle(param.c_str());
      chart->GetAxis(vtkAxis::LEFT)->SetTitle(name.c_str());
      const double colors[][3] = { { 0.1, 0.3, 0.8 }, { 0.85, 0.3, 0.1 }, { 0.1, 0.6, 0.2 }, { 0.6, 0.1, 0.6 },
        { 0.4, 0.4, 0.4 }, { 0.9, 0.6, 0.0 }, { 0.0, 0.6, 0.7 }, { 0.5, 0.3, 0.0 } };
      std::vector<vtkSmartPointer<vtkTable>> keep;
      int n = 0;
      for (auto& [key, pts] : series)
      {
        std::sort(pts.begin(), pts.end());
        auto table = vtkSmartPointer<vtkTable>::New();
        vtkNew<vtkFloatArray> tx, ty;
        tx->SetName(param.c_str());
        ty->SetName(key.c_str());
        table->AddColumn(tx);
        table->AddColumn(ty);
        table->SetNumberOfRows(static_cast<vtkIdType>(pts.size()));
        for (size_t i = 0; i < pts.size(); ++i)
        {
          table->SetValue(static_cast<vtkIdType>(i), 0, pts[i].first);
          table->SetValue(static_cast<vtkIdType>(i), 1, pts[i].second);
        }
        vtkPlot* line = chart->AddPlot(vtkChart::LINE);
        line->SetInputData(table, 0, 1);
        const double* c = colors[n % 8];
        line->SetColor(static_cast<unsigned char>(255 * c[0]), static_cast<unsigned char>(255 * c[1]),
          static_cast<unsigned char>(255 * c[2]), 255);
        line->SetWidth(2.0);
        if (auto* pts2 = vtkPlotPoints::SafeDownCast(line))
          pts2->SetMarkerStyle(vtkPlotPoints::CIRCLE);
        keep.push_back(table);
        ++n;
      }
      view->GetRenderWindow()->Render();
      const std::string path = (dir / (name + "-vs-" + param + ".png")).string();
      writeImageFile(path, captureWindow(view->GetRenderWindow()), { "R", "G", "B" },
        { { "Software", "lenssim " LENSSIM_VERSION } });
      ++written;
    }
  return std::to_string(written) + " plots in plots/";
}

std::string selfExe()
{
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec)
    throw LensError("sweep: cannot find lenssim's own executable (/proc/self/exe)");
  return p.string();
}

int envInt(const char* name, int fallback)
{
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

// Under mpirun: the rank and size Open MPI (or any PMI launcher) gives.
bool launchedByMPI()
{
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
}

constexpr int kTagRequest = 1, kTagTask = 2;

class Sweep
{
public:
  Sweep(const SweepCli& c, const StudyPlan& plan, int workers, int ranks)
    : mC(c), mPlan(plan), mSched(plan), mWorkers(workers), mRanks(ranks)
  {
    mOut = fs::absolute(c.out).lexically_normal().string();
    mStudy = fs::absolute(c.study).lexically_normal().string();
    mExe = selfExe();
    const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const int local = ranks > 1 ? std::max(1, envInt("OMPI_COMM_WORLD_LOCAL_SIZE", 1)) : workers;
    mThreads = c.threads > 0 ? c.threads : std::max(1, cores / local);
    mMemoryMb = static_cast<double>(memoryLimitBytes()) / 1048576.0 / local;
  }

  Outcome runBlocking(size_t t)
  {
    const TaskProcess proc(mExe, args(t), logOf(t));
    int status = 0;
    while (waitpid(proc.pid(), &status, 0) < 0 && errno == EINTR)
    {
    }
    return outcomeOf(t, status);
  }

  // Rank 0 (or the only process): hands tasks to local slots and to the
  // other ranks, until every task is settled.
  void coordinate()
  {
    for (size_t t = 0; t < mPlan.tasks.size(); ++t)
      if (taskFinished(mPlan, t, mOut))
        mSched.markDone(t);
    const size_t jobsBefore = countJobs(Scheduler::Done);
    std::cerr << "sweep: " << mPlan.study.jobs.size() << " jobs (" << mPlan.study.lenses.size() << " lenses, "
              << mPlan.references.size() << " reference views); " << jobsBefore << " jobs already finished, "
              << mPlan.study.jobs.size() - jobsBefore << " to do; "
              << (mRanks > 1 ? std::to_string(mRanks) + " MPI ranks" : std::to_string(mWorkers) + " worker(s)") << ", "
              << mThreads << " thread(s) per task\n";
    mStart = Clock::now();
    std::map<pid_t, size_t> local;
    std::deque<int> idle;
    int stoppedRanks = 0;
    const int slots = mRanks > 1 ? 1 : mWorkers;
    while (!mSched.settled() || stoppedRanks < mRanks - 1)
    {
      bool busy = false;
      // Local slots.
      while (static_cast<int>(local.size()) < slots)
      {
        const long t = mSched.next();
        if (t < 0)
          break;
        TaskProcess proc(mExe, args(static_cast<size_t>(t)), logOf(static_cast<size_t>(t)));
        local[proc.pid()] = static_cast<size_t>(t);
        busy = true;
      }
      // Remote ranks asking for work, each with its last task's outcome.
      if (mRanks > 1)
      {
        int flag = 0;
        MPI_Status st;
        MPI_Iprobe(MPI_ANY_SOURCE, kTagRequest, MPI_COMM_WORLD, &flag, &st);
        if (flag)
        {
          int len = 0;
          MPI_Get_count(&st, MPI_CHAR, &len);
          std::string msg(static_cast<size_t>(len), '\0');
          MPI_Recv(msg.data(), len, MPI_CHAR, st.MPI_SOURCE, kTagRequest, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
          if (!msg.empty())
          {
            const Json r = Json::parse(msg);
            settle(r.at("task").get<size_t>(), { r.at("ok").get<bool>(), r.at("message").get<std::string>() },
              st.MPI_SOURCE);
          }
          idle.push_back(st.MPI_SOURCE);
          busy = true;
        }
        while (!idle.empty())
        {
          long t = mSched.next();
          if (t < 0 && !mSched.settled())
            break; // wait: what is left needs tasks still running
          int id = static_cast<int>(t);
          MPI_Send(&id, 1, MPI_INT, idle.front(), kTagTask, MPI_COMM_WORLD);
          if (t < 0)
            ++stoppedRanks;
          idle.pop_front();
          busy = true;
        }
      }
      // Local tasks that ended.
      for (auto it = local.begin(); it != local.end();)
      {
        int status = 0;
        const pid_t r = waitpid(it->first, &status, WNOHANG);
        if (r == it->first)
        {
          settle(it->second, outcomeOf(it->second, status), 0);
          it = local.erase(it);
          busy = true;
        }
        else
          ++it;
      }
      if (!busy)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  // Ranks other than 0: ask, run, report, until told to stop.
  void serve()
  {
    std::string report;
    for (;;)
    {
      MPI_Send(report.data(), static_cast<int>(report.size()), MPI_CHAR, 0, kTagRequest, MPI_COMM_WORLD);
      int id = -1;
      MPI_Recv(&id, 1, MPI_INT, 0, kTagTask, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (id < 0)
        return;
      Outcome o;
      try
      {
        o = runBlocking(static_cast<size_t>(id));
      }
      catch (const std::exception& e)
      {
        // Reported, not thrown: rank 0 waits for every rank's answer.
        o = { false, e.what() };
      }
      report = Json({ { "task", id }, { "ok", o.ok }, { "message", o.message } }).dump();
    }
  }

  std::string finish()
  {
    writeResults(mPlan, mSched, mOut);
    writeTimings(mPlan, mOut);
    std::string sheet, plots;
    try
    {
      sheet = writeContactSheet(mPlan, mSched, mOut);
      plots = writePlots(mPlan, mSched, mOut);
    }
    catch (const LensError& e)
    {
      sheet = std::string("no contact sheet or plots: ") + e.what();
    }
    const size_t ok = countJobs(Scheduler::Done), failed = countJobs(Scheduler::Failed);
    std::ostringstream line;
    line << "sweep: wrote " << mC.out << "/ (results.csv, timings.csv, failures.json, " << sheet << ", " << plots
         << "): " << ok << " of " << mPlan.study.jobs.size() << " jobs finished, " << failed << " failed; "
         << mRan << " task(s) ran in " << fixed(std::chrono::duration<double>(Clock::now() - mStart).count(), 1)
         << " s";
    return line.str();
  }

  size_t failedJobs() const { return countJobs(Scheduler::Failed); }

private:
  std::vector<std::string> args(size_t t) const
  {
    std::ostringstream mem;
    mem << std::fixed << std::setprecision(0) << std::max(64.0, mMemoryMb);
    return { "--max-memory", mem.str(), "sweep-task", "--study", mStudy, "--out", mOut, "--task", std::to_string(t),
      "--hash", mPlan.tasks[t].hash, "--threads", std::to_string(mThreads) };
  }
  std::string logOf(size_t t) const
  {
    const fs::path dir = fs::path(mOut) / ".sweep" / "logs";
    fs::create_directories(dir);
    return (dir / (baseName(mPlan.tasks[t].folder) + ".log")).string();
  }
  Outcome outcomeOf(size_t t, int status) const
  {
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && taskFinished(mPlan, t, mOut))
      return { true, "" };
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
      return { false, "the task's process ended without its outputs (see its log)" };
    return { false, failureMessage(status, logOf(t)) };
  }
  size_t countJobs(Scheduler::State s) const
  {
    size_t n = 0;
    for (size_t t : mPlan.jobTask)
      n += mSched.state(t) == s;
    return n;
  }
  void settle(size_t t, const Outcome& o, int rank)
  {
    mSched.finish(t, o);
    ++mRan;
    const StudyTask& task = mPlan.tasks[t];
    if (!o.ok)
      std::cerr << "sweep: " << kindName(task.kind) << " " << baseName(task.folder) << " failed: " << o.message << "\n";
    const double elapsed = std::chrono::duration<double>(Clock::now() - mStart).count();
    // What is left, at the pace so far (the slowest part of a study comes
    // first: its lenses and references).
    size_t todo = 0;
    for (size_t k = 0; k < mPlan.tasks.size(); ++k)
      todo += mSched.state(k) == Scheduler::Todo || mSched.state(k) == Scheduler::Running;
    const double left = mRan ? elapsed / static_cast<double>(mRan) * static_cast<double>(todo) : 0;
    std::cerr << "sweep: " << countJobs(Scheduler::Done) << "/" << mPlan.study.jobs.size() << " jobs done, "
              << countJobs(Scheduler::Failed) << " failed, " << todo << " task(s) to do; about " << fixed(left, 0)
              << " s left (" << kindName(task.kind) << " " << baseName(task.folder) << (mRanks > 1 ? " on rank " + std::to_string(rank) : std::string()) << ")\n";
  }

  SweepCli mC;
  const StudyPlan& mPlan;
  Scheduler mSched;
  int mWorkers, mRanks;
  std::string mOut, mStudy, mExe;
  int mThreads = 1;
  double mMemoryMb = 0;
  size_t mRan = 0;
  Clock::time_point mStart = Clock::now();
};

std::string dryRun(const StudyPlan& p, const std::string& out, int workers)
{
  std::ostringstream s;
  double seconds = 0, bytes = 0;
  size_t finished = 0;
  s << "sweep --dry-run: " << p.study.source << ": study " << p.study.name << ", " << p.study.jobs.size() << " jobs ("
    << p.study.lenses.size() << " lenses x " << p.study.scenes.size() << " scenes x " << p.study.views.size()
    << " views, or the listed jobs), " << p.references.size() << " reference views\n";
  for (size_t t = 0; t < p.tasks.size(); ++t)
  {
    const StudyTask& task = p.tasks[t];
    const bool done = fs::exists(out) && taskFinished(p, t, out);
    finished += done;
    if (!done)
    {
      seconds += guessSeconds(p, task);
      bytes += guessBytes(p, task);
    }
    s << "  " << (done ? "finished " : "to do    ") << std::left << std::setw(10) << kindName(task.kind) << task.folder << "\n";
  }
  s << "sweep --dry-run: " << finished << " of " << p.tasks.size() << " tasks finished; the rest take about "
    << fixed(seconds / std::max(1, workers), 0) << " s on " << workers << " worker(s) (" << fixed(seconds, 0)
    << " s of work, a rough guess from the image sizes) and about " << fixed(bytes / 1e6, 1) << " MB of disk; nothing written";
  return s.str();
}
} // namespace

void addSweepCommand(CLI::App& app, int& exitCode, const std::string& commandLine)
{
  (void)commandLine;
  auto c = std::make_shared<SweepCli>();
  CLI::App* cmd = app.add_subcommand("sweep",
    "Run a study: every job of STUDY.json (format lenssim-study, Documentation/Studies.md: lenses with\n"
    "parameter lists or ranges, scenes, views or head paths, sizes, methods, modes) into --out DIR: a folder\n"
    "per job (jobs/KEY-HASH/), results.csv (each lens's figures and each image's similarity index against the\n"
    "view through no lens, overall and per depth band), timings.csv, failures.json, contact-sheet.png and\n"
    "plots/. Each task runs in its own process; a rerun with the same arguments skips finished jobs.\n"
    "Under MPI (mpirun -n N lenssim sweep ...) rank 0 hands out the tasks to every rank, itself included.\n"
    "Exit 0: every job finished; 4: finished, some jobs failed (failures.json); 1: a bad study file.");
  cmd->add_option("STUDY", c->study, "the study file (.json, format lenssim-study)")->required();
  cmd->add_option("--out", c->out, "the sweep's folder (made if missing; a rerun resumes it)")->required();
  cmd->add_option("--jobs", c->jobs, "local workers, each running one task at a time (default 1; under MPI each\n"
                                     "rank is one worker)")->check(wholeNumberIn(1, 1024));
  cmd->add_option("--threads", c->threads, "threads per task (default: the cores divided among the workers)")
    ->check(wholeNumberIn(1, 1024));
  cmd->add_flag("--dry-run", c->dryRun, "list the tasks, which are finished, and the estimated time and disk; write nothing");
  cmd->callback([c, &exitCode]() {
    const bool mpi = launchedByMPI() && !c->dryRun;
    int rank = 0, ranks = 1;
    if (mpi)
    {
      MPI_Init(nullptr, nullptr);
      MPI_Comm_rank(MPI_COMM_WORLD, &rank);
      MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    }
    // MPI_Finalize on every way out, errors included (each rank reads the
    // study itself: a bad one stops them all with the same message).
    struct Finalize
    {
      bool on;
      ~Finalize()
      {
        if (on)
          MPI_Finalize();
      }
    } finalize{ mpi };
    const StudyPlan plan = planStudy(c->study);
    if (c->dryRun)
    {
      std::cout << dryRun(plan, c->out, c->jobs) << "\n";
      exitCode = 0;
      return;
    }
    if (rank == 0)
    {
      std::error_code ec;
      fs::create_directories(fs::path(c->out) / ".sweep", ec);
      if (ec)
        throw LensError(c->out + ": cannot create the sweep's folder (" + ec.message() + ")");
      // Staging folders of a sweep that was stopped are left-overs.
      for (const char* sub : { "lenses", "references", "jobs" })
        if (fs::is_directory(fs::path(c->out) / sub))
          for (const auto& e : fs::directory_iterator(fs::path(c->out) / sub))
            if (e.path().filename().string().find(".tmp-") != std::string::npos)
              fs::remove_all(e.path(), ec);
      std::ifstream in(c->study, std::ios::binary);
      std::ostringstream copy;
      copy << in.rdbuf();
      writeTextFile((fs::path(c->out) / "study.json").string(), copy.str());
    }
    if (mpi)
      MPI_Barrier(MPI_COMM_WORLD);
    // The tasks render headless: one display for this rank's tasks. The
    // sweep holds a connection to it throughout: an X server started
    // without -noreset (xvfb-run's default) resets whenever its last client
    // leaves, and a task connecting during a reset would fail.
    HeadlessDisplay display;
    struct HeldConnection
    {
      Display* d = XOpenDisplay(nullptr);
      ~HeldConnection()
      {
        if (d)
          XCloseDisplay(d);
      }
    } held;
    Sweep sweep(*c, plan, c->jobs, ranks);
    if (rank == 0)
    {
      sweep.coordinate();
      std::cout << sweep.finish() << "\n";
      exitCode = sweep.failedJobs() ? 4 : 0;
    }
    else
    {
      sweep.serve();
      exitCode = 0;
    }
  });

  auto t = std::make_shared<TaskCli>();
  CLI::App* task = app.add_subcommand("sweep-task", "");
  task->group(""); // internal: the process of one task of `lenssim sweep`
  task->add_option("--study", t->study)->required();
  task->add_option("--out", t->out)->required();
  task->add_option("--task", t->task)->required();
  task->add_option("--hash", t->hash); // the task the sweep means: a study edited meanwhile is refused
  task->add_option("--threads", t->threads);
  task->callback([t, &exitCode]() {
    std::unique_ptr<tbb::global_control> limit;
    if (t->threads > 0)
      limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, t->threads);
    const StudyPlan plan = planStudy(t->study);
    if (t->task < 0 || static_cast<size_t>(t->task) >= plan.tasks.size())
      throw LensError("sweep-task: no task " + std::to_string(t->task) + " in " + t->study);
    if (!t->hash.empty() && plan.tasks[static_cast<size_t>(t->task)].hash != t->hash)
      throw LensError(t->study + ": the study file changed while the sweep ran; run the sweep again");
    runStudyTask(plan, static_cast<size_t>(t->task), t->out);
    exitCode = 0;
  });
}
} // namespace lenssim
