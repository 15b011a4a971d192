#include "PowerMaps.h"

#include "AtomicFile.h"
#include "HeadlessDisplay.h"
#include "ImageFile.h"
#include "LensError.h"
#include "LensSimVersion.h"
#include "WindowCapture.h"
#include "ColorScale.h"

#include <vtkActor.h>
#include <vtkAxisActor2D.h>
#include <vtkProperty2D.h>
#include <vtkCellArray.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkCamera.h>
#include <vtkContourFilter.h>
#include <vtkDoubleArray.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkImageMapToColors.h>
#include <vtkImageMapper3D.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRendererCollection.h>
#include <vtkSmartPointer.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <array>
#include <cmath>
#include <iomanip>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace lenssim
{
namespace
{
constexpr int kMapWidth = 720, kMapHeight = 640;
} // namespace

vtkSmartPointer<vtkRenderWindow> lensMapWindow()
{
  auto win = vtkSmartPointer<vtkRenderWindow>::New();
  win->SetOffScreenRendering(1);
  win->SetSize(kMapWidth, kMapHeight);
  return win;
}

// One map rendered to a picture, in the same style for every map: the field
// on the perceptual colour scale (ColorScale.h), iso-lines every isoStep
// with their values written on them, millimetre axes with ticks, the
// reference points of the lens and the lens points where the grid's PSFs
// were computed, a title and a colour bar sized to the picture. Image x, y
// are lens millimetres, wearer's view.
PlanarImage renderLensMap(vtkRenderWindow* window, vtkImageData* field, double maxValue, const std::string& title,
  const MapMarks& marks, double minValue, double isoStep, const char* unit)
{
  const vtkSmartPointer<vtkRenderWindow> win = window ? vtkSmartPointer<vtkRenderWindow>(window) : lensMapWindow();
  vtkNew<vtkLookupTable> lut;
  maxValue = std::max(maxValue, minValue + isoStep);
  // The scale ends on multiples of the iso step, so that the bar's labels
  // are the iso-lines' values.
  const double scaleMin = std::floor(minValue / isoStep + 1e-6) * isoStep;
  const double scaleMax = std::ceil(maxValue / isoStep - 1e-6) * isoStep;
  int barSteps = static_cast<int>(std::lround((scaleMax - scaleMin) / isoStep));
  while (barSteps > 10 && barSteps % 2 == 0)
    barSteps /= 2;
  lut->SetRange(scaleMin, scaleMax);
  lut->SetNumberOfTableValues(256);
  for (int i = 0; i < 256; ++i)
  {
    double rgb[3];
    perceptualColor(i / 255.0, rgb);
    lut->SetTableValue(i, rgb[0], rgb[1], rgb[2], 1.0);
  }
  vtkNew<vtkImageMapToColors> colors;
  colors->SetInputData(field);
  colors->SetLookupTable(lut);
  vtkNew<vtkImageActor> image;
  image->GetMapper()->SetInputConnection(colors->GetOutputPort());
  image->InterpolateOn();
  vtkNew<vtkContourFilter> iso;
  iso->SetInputData(field);
  // Iso-lines every isoStep from the first multiple above the minimum.
  std::vector<double> levels;
  for (double v = std::floor(minValue / isoStep + 1) * isoStep; v < maxValue - 1e-9 && levels.size() < 40; v += isoStep)
  {
    iso->SetValue(static_cast<int>(levels.size()), v);
    levels.push_back(v);
  }
  iso->Update();
  vtkNew<vtkPolyDataMapper> isoMapper;
  isoMapper->SetInputConnection(iso->GetOutputPort());
  isoMapper->ScalarVisibilityOff();
  vtkNew<vtkActor> lines;
  lines->SetMapper(isoMapper);
  lines->GetProperty()->SetColor(1, 1, 1);
  lines->GetProperty()->SetOpacity(0.85);
  lines->GetProperty()->SetLineWidth(1.2);
  lines->SetPosition(0, 0, 0.01);

  vtkNew<vtkRenderer> ren;
  ren->SetBackground(1, 1, 1);
  ren->AddActor(image);
  ren->AddActor(lines);
  double b[6];
  field->GetBounds(b);
  auto worldText = [&](const std::string& t, double x, double y, int size, const double* rgb, bool bold, int hj,
                       bool patch) {
    vtkNew<vtkTextActor> a;
    a->SetInput(t.c_str());
    a->GetTextProperty()->SetFontSize(size);
    a->GetTextProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
    a->GetTextProperty()->SetBold(bold);
    a->GetTextProperty()->SetJustification(hj);
    a->GetTextProperty()->SetVerticalJustificationToCentered();
    if (patch)
    {
      a->GetTextProperty()->SetBackgroundColor(1, 1, 1);
      a->GetTextProperty()->SetBackgroundOpacity(0.75);
    }
    a->GetPositionCoordinate()->SetCoordinateSystemToWorld();
    a->GetPositionCoordinate()->SetValue(x, y, 0.05);
    ren->AddViewProp(a);
  };
  // Each iso-line's value written on it, where the line is farthest right
  // in the upper half (away from the corridor), on a small white patch.
  vtkPolyData* contours = iso->GetOutput();
  vtkDataArray* values = contours->GetPointData()->GetScalars();
  const double black[3] = { 0, 0, 0 }, white[3] = { 1, 1, 1 };
  for (double level : levels)
  {
    double best[2] = { 0, 0 };
    double score = -1e300;
    for (vtkIdType i = 0; values && i < contours->GetNumberOfPoints(); ++i)
    {
      if (std::abs(values->GetComponent(i, 0) - level) > 1e-9)
        continue;
      double p[3];
      contours->GetPoint(i, p);
      const double sc = p[0] - 0.5 * std::abs(p[1] - 8);
      if (sc > score && p[0] < b[1] - 2 && p[1] < b[3] - 2 && p[1] > b[2] + 2)
      {
        score = sc;
        best[0] = p[0];
        best[1] = p[1];
      }
    }
    if (score > -1e300)
    {
      std::ostringstream v;
      v << std::setprecision(isoStep >= 0.1 ? 2 : 3) << level;
      worldText(v.str(), best[0], best[1], 12, black, false, VTK_TEXT_CENTERED, true);
    }
  }
  // Where the grid's PSFs were computed: small dots.
  if (!marks.nodes.empty())
  {
    vtkNew<vtkPoints> pts;
    vtkNew<vtkCellArray> verts;
    for (const glm::dvec2& n : marks.nodes)
      if (n.x >= b[0] && n.x <= b[1] && n.y >= b[2] && n.y <= b[3])
        verts->InsertNextCell(1, std::array<vtkIdType, 1>{ pts->InsertNextPoint(n.x, n.y, 0.02) }.data());
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(pts);
    pd->SetVerts(verts);
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputData(pd);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    a->GetProperty()->SetColor(0.1, 0.1, 0.1);
    a->GetProperty()->SetPointSize(4);
    ren->AddActor(a);
  }
  // Reference points: a cross for the fitting cross, circles for the prism
  // and near reference points, each named.
  auto markAt = [&](glm::dvec2 p, bool cross, const char* name) {
    vtkNew<vtkPoints> pts;
    vtkNew<vtkCellArray> cells;
    if (cross)
    {
      const double arm = 1.6;
      const vtkIdType a0 = pts->InsertNextPoint(p.x - arm, p.y, 0.03), a1 = pts->InsertNextPoint(p.x + arm, p.y, 0.03);
      const vtkIdType b0 = pts->InsertNextPoint(p.x, p.y - arm, 0.03), b1 = pts->InsertNextPoint(p.x, p.y + arm, 0.03);
      cells->InsertNextCell(2, std::array<vtkIdType, 2>{ a0, a1 }.data());
      cells->InsertNextCell(2, std::array<vtkIdType, 2>{ b0, b1 }.data());
    }
    else
    {
      const int n = 24;
      cells->InsertNextCell(n + 1);
      for (int i = 0; i <= n; ++i)
        cells->InsertCellPoint(pts->InsertNextPoint(
          p.x + 1.0 * std::cos(2 * M_PI * i / n), p.y + 1.0 * std::sin(2 * M_PI * i / n), 0.03));
    }
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(pts);
    pd->SetLines(cells);
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputData(pd);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    a->GetProperty()->SetColor(0.9, 0.1, 0.1);
    a->GetProperty()->SetLineWidth(2.5);
    ren->AddActor(a);
    const double red[3] = { 0.85, 0.05, 0.05 };
    worldText(name, p.x + 1.6, p.y + 1.2, 12, red, true, VTK_TEXT_LEFT, false);
  };
  if (marks.fittingCross)
    markAt(*marks.fittingCross, true, "FC");
  markAt(glm::dvec2(0, 0), false, "PRP");
  if (marks.nearPoint)
    markAt(*marks.nearPoint, false, "NRP");

  // Millimetre axes with ticks along the bottom and the left of the field.
  auto axis = [&](double x0, double y0, double x1, double y1, double from, double to) {
    vtkNew<vtkAxisActor2D> a;
    a->GetPositionCoordinate()->SetCoordinateSystemToWorld();
    a->GetPosition2Coordinate()->SetCoordinateSystemToWorld();
    a->GetPositionCoordinate()->SetValue(x0, y0, 0);
    a->GetPosition2Coordinate()->SetValue(x1, y1, 0);
    a->SetRange(from, to);
    a->SetNumberOfLabels(9);
    a->AdjustLabelsOff();
    a->SetLabelFormat("%.0f");
    a->TitleVisibilityOff();
    a->SetFontFactor(1.0);
    a->SetLabelFactor(0.8);
    a->GetProperty()->SetColor(0, 0, 0);
    for (vtkTextProperty* t : { a->GetLabelTextProperty(), a->GetTitleTextProperty() })
    {
      t->SetColor(0, 0, 0);
      t->ShadowOff();
      t->ItalicOff();
      t->SetFontSize(12);
    }
    a->SetTickLength(6);
    a->SetMinorTickLength(3);
    a->SetNumberOfMinorTicks(1);
    ren->AddViewProp(a);
  };
  // vtkAxisActor2D draws ticks and labels to the right of its direction:
  // the x axis runs left to right along the bottom and the y axis top to
  // bottom along the left, so that both fall outside the map.
  axis(b[0], b[2], b[1], b[2], b[0], b[1]);
  axis(b[0], b[3], b[0], b[2], b[3], b[2]);
  for (int k = 0; k < 2; ++k)
  {
    vtkNew<vtkTextActor> t;
    t->SetInput(k == 0 ? "x (mm), wearer's view" : "y (mm)");
    t->GetTextProperty()->SetFontSize(13);
    t->GetTextProperty()->SetColor(0, 0, 0);
    t->GetTextProperty()->SetJustificationToCentered();
    t->GetTextProperty()->SetVerticalJustificationToCentered();
    t->GetTextProperty()->SetOrientation(k == 0 ? 0 : 90);
    t->GetPositionCoordinate()->SetCoordinateSystemToWorld();
    const double off = 0.1 * (b[3] - b[2]);
    t->GetPositionCoordinate()->SetValue(k == 0 ? (b[0] + b[1]) / 2 : b[0] - off, k == 0 ? b[2] - off : (b[2] + b[3]) / 2, 0);
    ren->AddViewProp(t);
  }

  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(lut);
  bar->SetTitle(unit);
  bar->SetNumberOfLabels(barSteps <= 10 ? barSteps + 1 : 6);
  bar->SetLabelFormat(isoStep >= 0.1 ? "%.1f" : "%.2f");
  bar->SetPosition(0.87, 0.12);
  bar->SetWidth(0.1);
  bar->SetHeight(0.76);
  bar->SetUnconstrainedFontSize(true);
  for (vtkTextProperty* t : { bar->GetLabelTextProperty(), bar->GetTitleTextProperty() })
  {
    t->SetColor(0, 0, 0);
    t->ShadowOff();
    t->ItalicOff();
    t->SetFontSize(13);
  }
  bar->GetTitleTextProperty()->SetFontSize(14);
  ren->AddViewProp(bar);
  vtkNew<vtkTextActor> text;
  text->SetInput(title.c_str());
  text->GetTextProperty()->SetFontSize(16);
  text->GetTextProperty()->SetColor(0, 0, 0);
  text->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  text->SetPosition(0.02, 0.95);
  ren->AddViewProp(text);
  ren->SetViewport(0, 0, 1, 1);
  win->GetRenderers()->RemoveAllItems();
  win->AddRenderer(ren);
  vtkCamera* cam = ren->GetActiveCamera();
  cam->ParallelProjectionOn();
  // Room for the axes (left, below), the title (above) and the bar (right).
  const double span = b[3] - b[2];
  const double cx = (b[0] + b[1]) / 2 + span * 0.1, cy = (b[2] + b[3]) / 2 - span * 0.04;
  cam->SetFocalPoint(cx, cy, 0);
  cam->SetPosition(cx, cy, 100);
  cam->SetViewUp(0, 1, 0);
  cam->SetParallelScale(span * 0.64);
  ren->ResetCameraClippingRange();
  win->Render();
  PlanarImage picture = captureWindow(win);
  win->RemoveRenderer(ren);
  return picture;
}

std::string writeDistortionMaps(const DeviationModel& d, const LensDesign* design, const std::string& folder,
  const std::map<std::string, std::string>& md, const MapMarks& marks, vtkRenderWindow* window)
{
  namespace fs = std::filesystem;
  const int n = 161;
  const double half = 20.0;
  const char* names[5] = { "prism", "magnification", "anisotropy", "motion-gain", "swim" };
  vtkNew<vtkImageData> f[5];
  for (auto& img : f)
  {
    img->SetDimensions(n, n, 1);
    img->SetOrigin(-half, -half, 0);
    img->SetSpacing(2 * half / (n - 1), 2 * half / (n - 1), 1);
    img->AllocateScalars(VTK_DOUBLE, 1);
  }
  double lo[5], hi[5];
  std::fill(lo, lo + 5, 1e300);
  std::fill(hi, hi + 5, -1e300);
  const glm::dmat2 jRef = d.magnification(glm::dvec2(0));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
    {
      const double x = -half + 2 * half * i / (n - 1), y = -half + 2 * half * j / (n - 1);
      const DistortionAt at = distortionAt(d, x, y, jRef);
      const double v[5] = { at.prismD, at.magnification, at.anisotropy, at.motionGain, at.swim };
      for (int k = 0; k < 5; ++k)
      {
        f[k]->SetScalarComponentFromDouble(i, j, 0, 0, v[k]);
        lo[k] = std::min(lo[k], v[k]);
        hi[k] = std::max(hi[k], v[k]);
      }
    }
  const char* titles[5] = { "prism (prism diopters), lens mm, wearer's view",
    "mean magnification (J's singular values), lens mm", "anisotropy (ratio of J's singular values), lens mm",
    "motion gain |J - I|, lens mm", "swim |J - J(primary gaze)|, lens mm" };
  const double steps[5] = { 0.5, 0.01, 0.01, 0.01, 0.01 };
  const char* units[5] = { "pD", "", "", "", "" };
  const vtkSmartPointer<vtkRenderWindow> win = window ? vtkSmartPointer<vtkRenderWindow>(window) : lensMapWindow();
  for (int k = 0; k < 5; ++k)
    writeImageFile((fs::path(folder) / (std::string(names[k]) + ".png")).string(),
      renderLensMap(win, f[k], hi[k], titles[k], marks, k == 0 ? 0.0 : lo[k], steps[k], units[k]), { "R", "G", "B" }, md);
  const DistortionFigures fig = distortionFigures(d, design);
  std::ostringstream s2;
  s2.setf(std::ios::fixed);
  s2.precision(3);
  s2 << "distortion within 20 mm of the prism reference point: largest prism " << fig.maxPrismD
     << " prism D; magnification " << fig.minMagnification << " to " << fig.maxMagnification
     << "; largest anisotropy " << fig.maxAnisotropy << "; motion gain up to " << fig.maxMotionGainClear
     << " (clear zones) / " << fig.maxMotionGainPeriphery << " (periphery); swim up to " << fig.maxSwimClear
     << " / " << fig.maxSwimPeriphery;
  return s2.str();
}

std::string writePowerMaps(const LensGeneratorOptions& o, const LensDesign& design, const std::string& dir,
  const std::string& commandLine)
{
  namespace fs = std::filesystem;
  if (o.preset == LensPreset::Paper || o.preset == LensPreset::Eye)
    throw LensError(std::string("--maps: preset '") + lensPresetName(o.preset) + "' has no spectacle lens design to map");
  const double lever = o.vertexMm + o.rotationCentreMm;
  const double fc = o.preset == LensPreset::SingleVision ? 0.0 : 4.0;
  // The lens area the gaze sweeps: 40 x 40 mm about the prism reference point.
  const int n = 161;
  const double half = 20.0;
  vtkNew<vtkImageData> meanAdd, cylinder;
  for (vtkImageData* f : { meanAdd.GetPointer(), cylinder.GetPointer() })
  {
    f->SetDimensions(n, n, 1);
    f->SetOrigin(-half, -half, 0);
    f->SetSpacing(2 * half / (n - 1), 2 * half / (n - 1), 1);
    f->AllocateScalars(VTK_DOUBLE, 1);
  }
  std::ostringstream csv;
  csv << "x_mm,y_mm,mean_add_D,cylinder_D,axis_deg,prism_D,prism_base_deg\n";
  double maxAdd = 0, maxCyl = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
    {
      const double x = -half + 2 * half * i / (n - 1), y = -half + 2 * half * j / (n - 1);
      const glm::dmat2 P = design.zonePower(x / lever, (y - fc) / lever);
      const SphereCylinder rx = plusCylinder(P);
      const double se = rx.sphere + rx.cylinder / 2;
      meanAdd->SetScalarComponentFromDouble(i, j, 0, 0, se);
      cylinder->SetScalarComponentFromDouble(i, j, 0, 0, rx.cylinder);
      maxAdd = std::max(maxAdd, se);
      maxCyl = std::max(maxCyl, rx.cylinder);
      if (i % 4 == 0 && j % 4 == 0)
      {
        // The design's prism: the ray is deviated by -grad f, toward the base.
        const glm::dvec2 g = design.gradientAtLensPoint(x, y);
        const double prism = 100 * glm::length(g);
        double base = prism > 0 ? std::atan2(-g.y, -g.x) * 180 / M_PI : 0.0;
        if (base < 0)
          base += 360;
        csv << x << "," << y << "," << se << "," << rx.cylinder << "," << rx.axisDeg << "," << prism << "," << base
            << "\n";
      }
    }
  // The marks: fitting cross and near reference point of the design, and the
  // lens points of the grid's directions (where its PSFs were computed).
  MapMarks marks;
  if (o.preset != LensPreset::SingleVision)
    marks.fittingCross = glm::dvec2(0, fc);
  if (const auto* pd = dynamic_cast<const ProgressiveDesign*>(&design))
    marks.nearPoint = pd->nearReferencePoint();
  for (double h : o.hAnglesDeg)
    for (double v : o.vAnglesDeg)
      marks.nodes.push_back(
        { lever * std::tan(h * M_PI / 180), fc + lever * std::tan(v * M_PI / 180) });
  HeadlessDisplay display;
  std::string distortionLine;
  const std::string staged = stagingFolderFor(dir);
  fs::create_directories(staged);
  try
  {
    const std::map<std::string, std::string> md = { { "Software", "lenssim " LENSSIM_VERSION },
      { "lenssim:command_line", commandLine } };
    const auto win = lensMapWindow();
    writeImageFile((fs::path(staged) / "mean-add.png").string(),
      renderLensMap(win, meanAdd, maxAdd, "mean add power (D) over the lens, wearer's view", marks), { "R", "G", "B" }, md);
    writeImageFile((fs::path(staged) / "cylinder.png").string(),
      renderLensMap(win, cylinder, maxCyl, "cylinder (D) over the lens, wearer's view", marks), { "R", "G", "B" }, md);
    std::ofstream(fs::path(staged) / "power-maps.csv") << csv.str();
    const LensDeviation dev(deviationOptions(o, design, 550.0));
    distortionLine = writeDistortionMaps(dev, &design, staged, md, marks, win);
    replaceFolder(staged, dir);
  }
  catch (...)
  {
    std::error_code ec;
    fs::remove_all(staged, ec);
    throw;
  }
  std::ostringstream s;
  s << "make-lens: wrote " << dir << "/mean-add.png, cylinder.png, power-maps.csv (max add " << maxAdd
    << " D, max cylinder " << maxCyl << " D over 40 x 40 mm)";
  s << "\n  and prism.png, magnification.png, anisotropy.png, motion-gain.png, swim.png: " << distortionLine;
  if (const auto* pd = dynamic_cast<const ProgressiveDesign*>(&design))
    s << "\n" << progressiveFiguresText(*pd);
  return s.str();
}
} // namespace lenssim
