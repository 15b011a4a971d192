#include "PowerMaps.h"

#include "AtomicFile.h"
#include "HeadlessDisplay.h"
#include "ImageFile.h"
#include "LensError.h"
#include "LensSimVersion.h"
#include "WindowCapture.h"

#include <vtkActor.h>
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
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace lenssim
{
namespace
{
// One map rendered to a picture: the field, its colour map, iso-lines every
// 0.5 D, a legend and a title. Image x, y are lens millimetres (wearer's view).
PlanarImage renderMap(vtkImageData* field, double maxValue, const std::string& title, double minValue = 0,
  double isoStep = 0.5, const char* unit = "D")
{
  vtkNew<vtkLookupTable> lut;
  maxValue = std::max(maxValue, minValue + isoStep);
  lut->SetRange(minValue, maxValue);
  lut->SetHueRange(0.66, 0.0);
  lut->Build();
  vtkNew<vtkImageMapToColors> colors;
  colors->SetInputData(field);
  colors->SetLookupTable(lut);
  vtkNew<vtkImageActor> image;
  image->GetMapper()->SetInputConnection(colors->GetOutputPort());
  vtkNew<vtkContourFilter> iso;
  iso->SetInputData(field);
  // Iso-lines every isoStep from the first multiple above the minimum.
  int levels = 0;
  for (double v = std::floor(minValue / isoStep + 1) * isoStep; v < maxValue && levels < 40; v += isoStep)
    iso->SetValue(levels++, v);
  vtkNew<vtkPolyDataMapper> isoMapper;
  isoMapper->SetInputConnection(iso->GetOutputPort());
  isoMapper->ScalarVisibilityOff();
  vtkNew<vtkActor> lines;
  lines->SetMapper(isoMapper);
  lines->GetProperty()->SetColor(0, 0, 0);
  lines->GetProperty()->SetLineWidth(1.5);
  lines->SetPosition(0, 0, 0.01);
  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(lut);
  bar->SetTitle(unit);
  bar->SetNumberOfLabels(std::min(9, levels + 1));
  bar->SetPosition(0.86, 0.1);
  bar->SetWidth(0.12);
  bar->SetHeight(0.8);
  vtkNew<vtkTextActor> text;
  text->SetInput(title.c_str());
  text->GetTextProperty()->SetFontSize(18);
  text->GetTextProperty()->SetColor(0, 0, 0);
  text->SetPosition(10, 10);
  vtkNew<vtkRenderer> ren;
  ren->SetBackground(1, 1, 1);
  ren->AddActor(image);
  ren->AddActor(lines);
  ren->AddViewProp(bar);
  ren->AddViewProp(text);
  ren->SetViewport(0, 0, 1, 1);
  vtkNew<vtkRenderWindow> win;
  win->SetOffScreenRendering(1);
  win->SetSize(700, 600);
  win->AddRenderer(ren);
  double b[6];
  field->GetBounds(b);
  vtkCamera* cam = ren->GetActiveCamera();
  cam->ParallelProjectionOn();
  const double cx = (b[0] + b[1]) / 2 + (b[1] - b[0]) * 0.07, cy = (b[2] + b[3]) / 2;
  cam->SetFocalPoint(cx, cy, 0);
  cam->SetPosition(cx, cy, 100);
  cam->SetViewUp(0, 1, 0);
  cam->SetParallelScale((b[3] - b[2]) * 0.56);
  ren->ResetCameraClippingRange();
  win->Render();
  return captureWindow(win);
}
} // namespace

std::string writeDistortionMaps(const DeviationModel& d, const LensDesign* design, const std::string& folder,
  const std::map<std::string, std::string>& md)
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
  for (int k = 0; k < 5; ++k)
    writeImageFile((fs::path(folder) / (std::string(names[k]) + ".png")).string(),
      renderMap(f[k], hi[k], titles[k], k == 0 ? 0.0 : lo[k], steps[k], units[k]), { "R", "G", "B" }, md);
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
  HeadlessDisplay display;
  std::string distortionLine;
  const std::string staged = stagingFolderFor(dir);
  fs::create_directories(staged);
  try
  {
    const std::map<std::string, std::string> md = { { "Software", "lenssim " LENSSIM_VERSION },
      { "lenssim:command_line", commandLine } };
    writeImageFile((fs::path(staged) / "mean-add.png").string(),
      renderMap(meanAdd, maxAdd, "mean add power (D), lens mm, wearer's view"), { "R", "G", "B" }, md);
    writeImageFile((fs::path(staged) / "cylinder.png").string(),
      renderMap(cylinder, maxCyl, "cylinder (D), lens mm, wearer's view"), { "R", "G", "B" }, md);
    std::ofstream(fs::path(staged) / "power-maps.csv") << csv.str();
    const LensDeviation dev(deviationOptions(o, design, 550.0));
    distortionLine = writeDistortionMaps(dev, &design, staged, md);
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
