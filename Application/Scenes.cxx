#include "Scenes.h"

#include "LensError.h"
#include "ModelImport.h"
#include "SceneFile.h"
#include "vtkAssimpImporter.h"

#include <vtkActor.h>
#include <vtkActorCollection.h>
#include <vtkCellArray.h>
#include <vtkCubeSource.h>
#include <vtkImageData.h>
#include <vtkLight.h>
#include <vtkMapper.h>
#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPlaneSource.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTexture.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkVectorText.h>
#include <vtkXMLPolyDataReader.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

namespace lenssim
{
namespace
{
namespace fs = std::filesystem;

// Data/Scenes/*.json, compiled in (see Application/CMakeLists.txt).
struct BuiltinScene
{
  const char* name;
  const char* text;
};
const BuiltinScene kBuiltinScenes[] = {
#include "BuiltinScenes.inc"
};

// A procedural texture of px x px texels: colour(i, j, rgb) fills texel
// (i, j); interpolated, mipmapped, repeated.
template <typename F>
vtkSmartPointer<vtkTexture> proceduralTexture(int px, F colour)
{
  vtkNew<vtkImageData> img;
  img->SetDimensions(px, px, 1);
  img->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* p = static_cast<unsigned char*>(img->GetScalarPointer());
  for (int j = 0; j < px; ++j)
    for (int i = 0; i < px; ++i, p += 3)
      colour(i, j, p);
  auto t = vtkSmartPointer<vtkTexture>::New();
  t->SetInputData(img);
  t->InterpolateOn();
  t->MipmapOn();
  t->RepeatOn();
  return t;
}

// Checks of two colours, n x n cells.
vtkSmartPointer<vtkTexture> checkerTexture(int cells, const double a[3], const double b[3], int px = 256)
{
  return proceduralTexture(px, [&](int i, int j, unsigned char* rgb) {
    const double* c = ((i * cells / px) + (j * cells / px)) % 2 ? a : b;
    for (int k = 0; k < 3; ++k)
      rgb[k] = static_cast<unsigned char>(255 * c[k]);
  });
}

// White tiles with dark grout lines: `cells` x `cells` tiles, lines
// `linePx` of `px` texels wide (long straight lines that make distortion plain).
vtkSmartPointer<vtkTexture> tileTexture(int cells, int linePx, int px = 512)
{
  const int cell = px / cells;
  return proceduralTexture(px, [&](int i, int j, unsigned char* rgb) {
    const bool line = i % cell < linePx || j % cell < linePx;
    rgb[0] = rgb[1] = rgb[2] = line ? 20 : 235;
  });
}

// The placement of an object: translate to its position, then yaw about y,
// pitch about x, roll about z (R = Ry Rx Rz: roll acts first), the head
// path's convention.
vtkSmartPointer<vtkTransform> placement(const SceneObject& o)
{
  auto t = vtkSmartPointer<vtkTransform>::New();
  t->Translate(o.position);
  t->RotateY(o.rotationDeg[0]);
  t->RotateX(o.rotationDeg[1]);
  t->RotateZ(o.rotationDeg[2]);
  return t;
}

vtkSmartPointer<vtkActor> actorFor(vtkAlgorithm* source, vtkTransform* t)
{
  vtkNew<vtkTransformPolyDataFilter> tf;
  tf->SetInputConnection(source->GetOutputPort());
  tf->SetTransform(t);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(tf->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  return actor;
}

// A w x h rectangle centred at the origin of `t` in its x-y plane, facing
// +z; texture coordinates 0 to 1 from its lower left corner, scaled by
// (repeatU, repeatV).
vtkSmartPointer<vtkActor> planeActor(vtkTransform* t, double w, double h, vtkTexture* texture, double repeatU,
  double repeatV, const double* color, double ambient, double diffuse)
{
  vtkNew<vtkPlaneSource> plane;
  plane->SetOrigin(-w / 2, -h / 2, 0);
  plane->SetPoint1(w / 2, -h / 2, 0);
  plane->SetPoint2(-w / 2, h / 2, 0);
  auto actor = actorFor(plane, t);
  if (texture)
  {
    vtkNew<vtkTransform> tt;
    tt->Scale(repeatU, repeatV, 1);
    texture->SetTransform(tt);
    actor->SetTexture(texture);
  }
  if (color)
    actor->GetProperty()->SetColor(color[0], color[1], color[2]);
  actor->GetProperty()->SetAmbient(ambient);
  actor->GetProperty()->SetDiffuse(diffuse);
  return actor;
}

// Flat text in the x-y plane of `t`, left end of its baseline at (x, y, z)
// there, letters `height` tall; unlit so that it reads as ink.
vtkSmartPointer<vtkActor> textActor(vtkTransform* t, const std::string& text, double x, double y, double z,
  double height, const double* color)
{
  vtkNew<vtkVectorText> vt;
  vt->SetText(text.c_str());
  vtkNew<vtkTransform> lt;
  lt->DeepCopy(t);
  lt->Translate(x, y, z);
  lt->Scale(height, height, height);
  auto actor = actorFor(vt, lt);
  actor->GetProperty()->SetColor(color[0], color[1], color[2]);
  actor->GetProperty()->SetAmbient(1.0);
  actor->GetProperty()->SetDiffuse(0.0);
  return actor;
}

// Lines of text on a surface whose top edge is at y = top and left edge at
// x = left (in the frame of `t`), raised `z` above it: the first baseline
// first_baseline_m below the top, each next one line_spacing times its own
// letter height lower; left-aligned after margin_m, or centred on x = 0
// (vtkVectorText's letters are about 0.8 of their height wide).
void addLines(vtkRenderer* ren, vtkTransform* t, const SceneObject& o, double top, double left, double z)
{
  double y = top - o.firstBaselineM;
  for (size_t i = 0; i < o.lines.size(); ++i)
  {
    const SceneTextLine& line = o.lines[i];
    if (i > 0)
      y -= line.heightM * o.lineSpacing;
    const double x = o.centred ? -line.heightM * 0.8 * line.text.size() / 2 : left + o.marginM;
    ren->AddActor(textActor(t, line.text, x, y, z, line.heightM, o.ink));
  }
}

// A box of `size` centred at `centre`, turned by `t` about that centre.
// vtkCubeSource's texture coordinates follow its point coordinates (a
// texture repeats once per metre), so the box is built at its centre and
// only turned there, not built at the origin and moved.
vtkSmartPointer<vtkActor> boxActor(vtkTransform* t, const double centre[3], const double size[3], vtkTexture* texture,
  const double* color)
{
  vtkNew<vtkCubeSource> cube;
  cube->SetCenter(centre[0], centre[1], centre[2]);
  cube->SetXLength(size[0]);
  cube->SetYLength(size[1]);
  cube->SetZLength(size[2]);
  vtkNew<vtkTransform> about;
  about->DeepCopy(t);
  about->Translate(-centre[0], -centre[1], -centre[2]);
  auto actor = actorFor(cube, about);
  if (texture)
    actor->SetTexture(texture);
  actor->GetProperty()->SetColor(color[0], color[1], color[2]);
  actor->GetProperty()->SetAmbient(0.35);
  actor->GetProperty()->SetDiffuse(0.75);
  return actor;
}

// Flat polygons given in the x-y plane of `t` (z = `z`), in one colour,
// unlit like ink.
vtkSmartPointer<vtkActor> inkActor(vtkPolyData* polys, vtkTransform* t, const double* color)
{
  vtkNew<vtkTransformPolyDataFilter> tf;
  tf->SetInputData(polys);
  tf->SetTransform(t);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(tf->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(color[0], color[1], color[2]);
  actor->GetProperty()->SetAmbient(1.0);
  actor->GetProperty()->SetDiffuse(0.0);
  return actor;
}

// Axis-aligned rectangles [x0, x1] x [y0, y1] at height z, as one poly data.
vtkSmartPointer<vtkPolyData> rectangles(const std::vector<std::array<double, 4>>& boxes, double z)
{
  vtkNew<vtkPoints> pts;
  vtkNew<vtkCellArray> cells;
  for (const auto& b : boxes)
  {
    const vtkIdType i0 = pts->InsertNextPoint(b[0], b[2], z), i1 = pts->InsertNextPoint(b[1], b[2], z);
    const vtkIdType i2 = pts->InsertNextPoint(b[1], b[3], z), i3 = pts->InsertNextPoint(b[0], b[3], z);
    const vtkIdType q[4] = { i0, i1, i2, i3 };
    cells->InsertNextCell(4, q);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pts);
  pd->SetPolys(cells);
  return pd;
}

// A Landolt C of gap g at height z: the ring between radii 1.5 g and 2.5 g,
// less the band of width g that opens it toward +x (before the rotation
// that turns it to its side).
vtkSmartPointer<vtkPolyData> landoltRing(double g, double z)
{
  vtkNew<vtkPoints> pts;
  vtkNew<vtkCellArray> cells;
  const int n = 360;
  for (int i = 0; i < n; ++i)
  {
    const double a0 = 2 * M_PI * i / n, a1 = 2 * M_PI * (i + 1) / n, am = (a0 + a1) / 2;
    // The gap: the part of the ring right of the centre within g/2 of the x axis.
    if (std::cos(am) > 0 && std::abs(2.0 * g * std::sin(am)) < g / 2)
      continue;
    const vtkIdType q[4] = { pts->InsertNextPoint(1.5 * g * std::cos(a0), 1.5 * g * std::sin(a0), z),
      pts->InsertNextPoint(2.5 * g * std::cos(a0), 2.5 * g * std::sin(a0), z),
      pts->InsertNextPoint(2.5 * g * std::cos(a1), 2.5 * g * std::sin(a1), z),
      pts->InsertNextPoint(1.5 * g * std::cos(a1), 1.5 * g * std::sin(a1), z) };
    cells->InsertNextCell(4, q);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(pts);
  pd->SetPolys(cells);
  return pd;
}

std::string lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char ch) { return std::tolower(ch); });
  return s;
}

// Distance from the origin to the triangle (a, b, c): the closest point is
// a vertex, a point on an edge or inside (Ericson, Real-Time Collision
// Detection, 5.1.5, with the query point at the origin).
double originTriangleDistance(const double a[3], const double b[3], const double c[3])
{
  double ab[3], ac[3], ap[3];
  for (int k = 0; k < 3; ++k)
  {
    ab[k] = b[k] - a[k];
    ac[k] = c[k] - a[k];
    ap[k] = -a[k];
  }
  auto at = [&](double v, double w) {
    double q[3];
    for (int k = 0; k < 3; ++k)
      q[k] = a[k] + v * ab[k] + w * ac[k];
    return std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  };
  const double d1 = vtkMath::Dot(ab, ap), d2 = vtkMath::Dot(ac, ap);
  if (d1 <= 0 && d2 <= 0)
    return at(0, 0);
  double bp[3], cp[3];
  for (int k = 0; k < 3; ++k)
  {
    bp[k] = -b[k];
    cp[k] = -c[k];
  }
  const double d3 = vtkMath::Dot(ab, bp), d4 = vtkMath::Dot(ac, bp);
  if (d3 >= 0 && d4 <= d3)
    return at(1, 0);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0)
    return at(d1 / (d1 - d3), 0);
  const double d5 = vtkMath::Dot(ab, cp), d6 = vtkMath::Dot(ac, cp);
  if (d6 >= 0 && d5 <= d6)
    return at(0, 1);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0)
    return at(0, d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
  {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return at(1 - w, w);
  }
  const double denom = 1 / (va + vb + vc);
  return at(vb * denom, vc * denom);
}

// Smallest distance from the origin (the default eye) to any point of the
// actors' surfaces, lines and points, each actor's transform applied: the
// face of a large box is nearer than all of its corners.
double nearestSurfaceDistance(const std::vector<vtkActor*>& actors)
{
  double best = std::numeric_limits<double>::infinity();
  for (vtkActor* a : actors)
  {
    auto* pd = a->GetMapper() ? vtkPolyData::SafeDownCast(a->GetMapper()->GetInputAsDataSet()) : nullptr;
    if (!pd || !pd->GetPoints())
      continue;
    vtkNew<vtkMatrix4x4> m;
    a->GetMatrix(m);
    std::vector<double> p(static_cast<size_t>(pd->GetNumberOfPoints()) * 3);
    for (vtkIdType i = 0; i < pd->GetNumberOfPoints(); ++i)
    {
      double q[4] = { 0, 0, 0, 1 }, w[4];
      pd->GetPoint(i, q);
      q[3] = 1;
      m->MultiplyPoint(q, w); // four components out
      std::copy(w, w + 3, &p[i * 3]);
      best = std::min(best, std::sqrt(p[i * 3] * p[i * 3] + p[i * 3 + 1] * p[i * 3 + 1] + p[i * 3 + 2] * p[i * 3 + 2]));
    }
    vtkCellArray* polys = pd->GetPolys();
    vtkIdType n = 0;
    const vtkIdType* ids = nullptr;
    for (polys->InitTraversal(); polys->GetNextCell(n, ids);)
      for (vtkIdType k = 1; k + 1 < n; ++k) // fan: triangles come as they are
        best = std::min(best, originTriangleDistance(&p[ids[0] * 3], &p[ids[k] * 3], &p[ids[k + 1] * 3]));
  }
  return best;
}

double metresPerUnit(const std::string& units)
{
  if (units == "m")
    return 1;
  if (units == "cm")
    return 0.01;
  if (units == "mm")
    return 0.001;
  if (units == "in")
    return 0.0254;
  throw LensError("units '" + units + "': expected m, cm, mm or in");
}

// Rotation that takes a model's up axis to +y.
void rotateUp(vtkTransform* t, const std::string& up, const std::string& what)
{
  if (up == "z")
    t->RotateX(-90);
  else if (up == "-z")
    t->RotateX(90);
  else if (up == "x")
    t->RotateZ(90);
  else if (up == "-x")
    t->RotateZ(-90);
  else if (up == "-y")
    t->RotateX(180);
  else if (up != "y")
    throw LensError(what + " '" + up + "': expected x, y, z, -x, -y or -z");
}

// The model's units and axes as asked, else as the file states, else metres and y up.
struct ModelFrame
{
  std::string units;  // "" = the file's
  double scale = 0;   // metres per unit, 0 = from units
  std::string up;     // "" = the file's
};

// Adds one model file to `ren` (its actors only, appended), with
// `outer` applied after units and up axis. Returns what it brought, and the
// new actors in `added`.
SceneImport addModel(const std::string& path, const ModelFrame& frame, vtkTransform* outer,
  const SceneOptions& o, vtkRenderer* ren, vtkRenderWindow* win, std::vector<vtkActor*>& added)
{
  SceneImport imp;
  imp.file = path;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw LensError(path + ": no such file (expected builtin:NAME, a scene file .json or a model file)");
  const std::string ext = lower(fs::path(path).extension().string());
  const int before = ren->GetActors()->GetNumberOfItems();
  double fileMetres = 0;
  std::string fileUp = "y";
  std::vector<vtkAssimpImporter::Camera> cameras;
  if (ext == ".vtp")
  {
    // VTK's own format: VTK's reader.
    const auto t0 = std::chrono::steady_clock::now();
    vtkNew<vtkXMLPolyDataReader> r;
    r->SetFileName(path.c_str());
    r->Update();
    vtkPolyData* poly = r->GetOutput();
    if (!poly || poly->GetNumberOfPoints() == 0)
      throw LensError(path + ": could not be read as VTK XML poly data, or holds no geometry");
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputData(poly);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    a->GetProperty()->SetColor(0.8, 0.75, 0.65);
    ren->AddActor(a);
    imp.reader = "VTK vtkXMLPolyDataReader";
    imp.triangles = poly->GetNumberOfPolys();
    imp.importSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  else
  {
    vtkNew<vtkAssimpImporter> importer;
    importer->SetFileName(path.c_str());
    importer->SetTimeLimit(o.importTimeoutS);
    importer->SetRenderWindow(win);
    importer->Update(); // fills the window's first renderer: ours
    if (!importer->GetError().empty())
      throw LensError(importer->GetError());
    imp.reader = "assimp " + assimpVersion() + " (" + importer->GetFormat() + ")";
    imp.importSeconds = importer->GetImportSeconds();
    imp.texturesFound = importer->GetTexturesFound();
    imp.texturesMissing = importer->GetTexturesMissing();
    imp.warnings = importer->GetWarnings();
    imp.triangles = importer->GetNumberOfTriangles();
    fileMetres = importer->GetMetresPerUnit();
    imp.unitsSource = importer->GetUnitsSource();
    fileUp = importer->GetUpAxis();
    cameras = importer->GetCameras();
  }
  if (ren->GetActors()->GetNumberOfItems() == before)
    throw LensError(path + ": holds nothing to render (no meshes with faces, lines or points)");

  // Units, then up axis, then `outer`.
  if (frame.scale > 0)
  {
    imp.metresPerUnit = frame.scale;
    imp.unitsSource = "given (--scale or metres_per_unit)";
  }
  else if (!frame.units.empty())
  {
    imp.metresPerUnit = metresPerUnit(frame.units);
    imp.unitsSource = "given: " + frame.units;
  }
  else if (fileMetres > 0)
    imp.metresPerUnit = fileMetres;
  else
  {
    imp.metresPerUnit = 1;
    imp.unitsSource = "assumed metres: the format states no unit (--units or --scale)";
  }
  imp.up = frame.up.empty() ? fileUp : frame.up;
  vtkNew<vtkTransform> t;
  t->PostMultiply();
  t->Scale(imp.metresPerUnit, imp.metresPerUnit, imp.metresPerUnit);
  rotateUp(t, imp.up, "--up");
  t->Concatenate(outer);
  // Importers place the parts of a model with each actor's own matrix (the
  // node hierarchy): keep it, and apply units, up axis and placement after.
  vtkActorCollection* actors = ren->GetActors();
  actors->InitTraversal();
  int index = 0;
  for (vtkActor* a = actors->GetNextActor(); a; a = actors->GetNextActor(), ++index)
  {
    if (index < before)
      continue;
    vtkNew<vtkTransform> each;
    each->PostMultiply();
    if (vtkMatrix4x4* own = a->GetUserMatrix())
    {
      vtkNew<vtkMatrix4x4> copy;
      copy->DeepCopy(own);
      each->Concatenate(copy);
    }
    each->Concatenate(t);
    a->SetUserTransform(each);
    added.push_back(a);
  }
  // Cameras in lenssim's frame (before any placement the caller adds later:
  // `outer` is live, so read it now as the caller set it).
  for (const auto& c : cameras)
  {
    SceneCamera sc;
    sc.name = c.name;
    t->TransformPoint(c.position, sc.eye);
    t->TransformPoint(c.focalPoint, sc.look);
    t->TransformVector(c.viewUp, sc.viewUp);
    vtkMath::Normalize(sc.viewUp);
    sc.fovHDeg = c.fovHDeg;
    sc.aspect = c.aspect;
    sc.orthographic = c.orthographic;
    sc.convention = c.convention;
    imp.cameras.push_back(sc);
  }
  return imp;
}

const SceneCamera& pickCamera(const SceneImport& imp, const std::string& which)
{
  if (imp.cameras.empty())
    throw LensError("--camera " + which + ": " + imp.file + " holds no cameras");
  const SceneCamera* found = nullptr;
  for (const auto& c : imp.cameras)
    if (c.name == which)
      found = &c;
  if (!found)
  {
    char* end = nullptr;
    const long i = std::strtol(which.c_str(), &end, 10);
    if (!which.empty() && *end == '\0' && i >= 0 && i < static_cast<long>(imp.cameras.size()))
      found = &imp.cameras[static_cast<size_t>(i)];
  }
  if (!found)
  {
    std::string names;
    for (size_t i = 0; i < imp.cameras.size(); ++i)
      names += (i ? ", " : "") + std::to_string(i) + " '" + imp.cameras[i].name + "'";
    throw LensError("--camera " + which + ": no camera of that name or index in " + imp.file + " (" + names + ")");
  }
  if (found->orthographic)
    throw LensError("--camera " + which + ": an orthographic camera; lenssim renders what an eye sees (perspective)");
  if (!(found->fovHDeg > 1 && found->fovHDeg < 170))
    throw LensError("--camera " + which + ": its field of view (" + messageNumber(found->fovHDeg) +
      " degrees) is outside 1 to 170 degrees");
  return *found;
}

// One model as the whole scene: units and up axis, then either the file
// camera asked for or lenssim's placement (nearest point at --distance-m
// ahead, centred on the view axis).
void buildModelScene(const SceneOptions& o, vtkRenderer* ren, vtkRenderWindow* win, SceneInfo& info)
{
  const std::string& path = o.scene;
  info.name = fs::path(path).filename().string();
  info.description = "imported model " + path;
  info.source = path;
  vtkNew<vtkTransform> place;
  place->PostMultiply();
  ModelFrame frame{ o.units, o.scale, o.up };
  std::vector<vtkActor*> added;
  SceneImport imp = addModel(path, frame, place, o, ren, win, added);
  if (!o.camera.empty())
  {
    const SceneCamera& c = pickCamera(imp, o.camera);
    std::copy(c.eye, c.eye + 3, info.eye);
    std::copy(c.look, c.look + 3, info.look);
    std::copy(c.viewUp, c.viewUp + 3, info.viewUp);
    info.fovHDeg = c.fovHDeg;
    info.cameraName = c.name;
    info.imports.push_back(imp);
    return;
  }
  double b[6];
  ren->ComputeVisiblePropBounds(b);
  if (!vtkMath::AreBoundsInitialized(b))
    throw LensError(path + ": nothing visible");
  place->Translate(-(b[0] + b[1]) / 2, -(b[2] + b[3]) / 2, -o.distanceM - b[5]);
  // The bounding box's front face is nearer than the model's nearest point
  // unless the model is a box: move it until its nearest point is at the
  // distance asked. A shift of s toward the eye brings no point nearer by
  // more than s, so the steps approach the distance from above.
  // A sprawling model (legs, branches) may have its nearest point far to the
  // side: the box's front face then stops at half the distance, so that the
  // eye never ends up inside the model.
  double shifted = 0;
  for (int step = 0; step < 8; ++step)
  {
    const double nearest = nearestSurfaceDistance(added);
    if (!std::isfinite(nearest) || std::abs(nearest - o.distanceM) < 1e-4 * o.distanceM)
      break;
    const double shift = std::min(nearest - o.distanceM, o.distanceM / 2 - shifted);
    if (shift <= 0)
      break;
    place->Translate(0, 0, shift);
    shifted += shift;
  }
  info.look[0] = 0;
  info.look[1] = 0;
  info.look[2] = -o.distanceM - (b[5] - b[4]) / 2;
  info.imports.push_back(imp);
}

void addObject(const SceneObject& o, const std::string& baseDir, const SceneOptions& opts, vtkRenderer* ren,
  vtkRenderWindow* win, SceneInfo& info)
{
  auto t = placement(o);
  if (o.type == "checkered-plane")
    ren->AddActor(planeActor(t, o.size[0], o.size[1], checkerTexture(o.cells, o.colors[0], o.colors[1]), o.repeat,
      o.repeat, nullptr, 0.35, 0.75));
  else if (o.type == "line-grid")
  {
    // The texture holds 4 x 4 tiles of 128 texels; lines of whole texels.
    const int linePx = std::max(1, static_cast<int>(std::lround(o.lineWidthM / o.tileM * 128)));
    ren->AddActor(planeActor(t, o.size[0], o.size[1], tileTexture(4, linePx), o.size[0] / (4 * o.tileM),
      o.size[1] / (4 * o.tileM), nullptr, 0.35, 0.75));
  }
  else if (o.type == "box")
    ren->AddActor(
      boxActor(t, o.position, o.size, o.checker ? checkerTexture(o.cells, o.colors[0], o.colors[1]) : nullptr, o.color));
  else if (o.type == "text-card")
  {
    ren->AddActor(planeActor(t, o.size[0], o.size[1], nullptr, 1, 1, o.color, 0.5, 1.0));
    addLines(ren, t, o, o.size[1] / 2, -o.size[0] / 2, 0.0005);
  }
  else if (o.type == "letter-chart")
  {
    ren->AddActor(planeActor(t, o.size[0], o.size[1], nullptr, 1, 1, o.color, 0.35, 0.75));
    addLines(ren, t, o, o.size[1] / 2, -o.size[0] / 2, 0.001);
  }
  else if (o.type == "screen")
  {
    ren->AddActor(boxActor(t, o.position, o.frameSize, nullptr, o.frameColor));
    vtkSmartPointer<vtkTexture> image;
    if (!o.image.empty())
    {
      const fs::path p = fs::path(o.image).is_absolute() ? fs::path(o.image) : fs::path(baseDir) / o.image;
      try
      {
        image = vtkAssimpImporter::MakeTexture(readTextureFile(p.string()), false);
      }
      catch (const std::exception& e)
      {
        throw LensError(info.source + ": screen '" + o.name + "': image " + p.string() + ": " + e.what());
      }
      image->RepeatOff();
    }
    const double white[3] = { 1, 1, 1 };
    vtkNew<vtkTransform> display;
    display->DeepCopy(t);
    display->Translate(0, 0, o.frameSize[2] / 2 + 0.001);
    ren->AddActor(planeActor(display, o.size[0], o.size[1], image, 1, 1, image ? white : o.color, 0.35, 0.75));
    addLines(ren, display, o, o.size[1] / 2, -o.size[0] / 2, 0.001);
  }
  else if (o.type == "text")
    addLines(ren, t, o, 0, 0, 0);
  else if (o.type == "landolt-ring")
  {
    // Its size from its distance: the gap subtends gap_arcmin at the eye.
    const double d = std::sqrt(vtkMath::Dot(o.position, o.position));
    const double g = d * std::tan(o.gapArcmin * M_PI / 180 / 60);
    ren->AddActor(planeActor(t, 7 * g, 7 * g, nullptr, 1, 1, o.color, 0.35, 0.75));
    vtkNew<vtkTransform> turn;
    turn->DeepCopy(t);
    turn->RotateZ(o.opening == "up" ? 90 : o.opening == "left" ? 180 : o.opening == "down" ? 270 : 0);
    ren->AddActor(inkActor(landoltRing(g, std::max(1e-4, 0.01 * g)), turn, o.ink));
  }
  else if (o.type == "ruler")
  {
    const double w = o.size[0], h = o.size[1], top = h / 2, left = -w / 2, line = std::min(0.001, h / 40);
    ren->AddActor(planeActor(t, w, h, nullptr, 1, 1, o.color, 0.35, 0.75));
    std::vector<std::array<double, 4>> ticks;
    const int n = static_cast<int>(std::floor(w * 100 + 1e-9));
    for (int cm = 0; cm <= n; ++cm)
    {
      const double x = left + cm * 0.01, len = h * (cm % 10 == 0 ? 0.55 : cm % 5 == 0 ? 0.4 : 0.25);
      ticks.push_back({ x - line / 2, x + line / 2, top - len, top });
    }
    ren->AddActor(inkActor(rectangles(ticks, 0.0005), t, o.ink));
    for (int cm = 0; cm <= n; cm += 10)
      ren->AddActor(textActor(t, std::to_string(cm), left + cm * 0.01 - 0.2 * h * 0.4 * std::to_string(cm).size(),
        top - 0.85 * h, 0.0005, 0.22 * h, o.ink));
  }
  else if (o.type == "model")
  {
    const fs::path p = fs::path(o.file).is_absolute() ? fs::path(o.file) : fs::path(baseDir) / o.file;
    ModelFrame frame{ o.units, o.metresPerUnit, o.up };
    vtkNew<vtkTransform> outer;
    outer->PostMultiply();
    outer->Concatenate(t);
    std::vector<vtkActor*> added;
    info.imports.push_back(addModel(p.string(), frame, outer, opts, ren, win, added));
  }
}

void addLights(const SceneDescription& d, vtkRenderer* ren)
{
  for (const SceneLight& l : d.lights)
  {
    vtkNew<vtkLight> light;
    if (l.type == "headlight")
      light->SetLightTypeToHeadlight();
    else
    {
      light->SetLightTypeToSceneLight();
      light->SetPosition(l.position[0], l.position[1], l.position[2]);
      if (l.type == "directional")
      {
        light->PositionalOff();
        light->SetFocalPoint(l.look[0], l.look[1], l.look[2]);
      }
      else
      {
        light->PositionalOn();
        light->SetConeAngle(180); // all round
      }
    }
    light->SetColor(l.color[0], l.color[1], l.color[2]);
    light->SetIntensity(l.intensity);
    ren->AddLight(light);
  }
}

void buildDescription(const SceneDescription& d, const std::string& baseDir, const SceneOptions& o, vtkRenderer* ren,
  vtkRenderWindow* win, SceneInfo& info)
{
  if (!d.name.empty())
    info.name = d.name;
  info.description = d.description;
  for (const SceneObject& obj : d.objects)
    addObject(obj, baseDir, o, ren, win, info);
  addLights(d, ren);
  ren->SetBackground(d.background[0], d.background[1], d.background[2]);
  std::copy(d.eye, d.eye + 3, info.eye);
  std::copy(d.look, d.look + 3, info.look);
  info.fovHDeg = d.fovHDeg;
}
} // namespace

std::string builtinSceneList()
{
  std::string s;
  for (const auto& b : kBuiltinScenes)
    s += (s.empty() ? "" : ", ") + std::string(b.name);
  return s;
}

const char* builtinSceneText(const std::string& name)
{
  for (const auto& b : kBuiltinScenes)
    if (name == b.name)
      return b.text;
  return nullptr;
}

SceneInfo buildScene(const SceneOptions& o, vtkRenderer* ren, vtkRenderWindow* win)
{
  SceneInfo info;
  const std::string prefix = "builtin:";
  ren->SetBackground(0.05, 0.05, 0.08);
  if (o.scene.compare(0, prefix.size(), prefix) == 0)
  {
    info.name = o.scene.substr(prefix.size());
    info.source = "builtin";
    const char* text = builtinSceneText(info.name);
    if (!text)
      throw LensError("--scene '" + o.scene + "': no built-in scene of that name (built-in scenes: " +
        builtinSceneList() + ")");
    buildDescription(parseSceneText(text, o.scene), ".", o, ren, win, info);
  }
  else if (lower(fs::path(o.scene).extension().string()) == ".json")
  {
    info.name = fs::path(o.scene).stem().string();
    info.source = o.scene;
    const SceneDescription d = readSceneFile(o.scene);
    std::error_code ec;
    buildDescription(d, fs::absolute(o.scene, ec).parent_path().string(), o, ren, win, info);
  }
  else
    buildModelScene(o, ren, win, info);
  if (!o.camera.empty() && info.cameraName.empty())
    throw LensError("--camera " + o.camera + ": only a single model file (--scene MODEL) brings cameras");
  double b[6];
  ren->ComputeVisiblePropBounds(b);
  if (!vtkMath::AreBoundsInitialized(b))
    throw LensError("scene '" + o.scene + "' has nothing visible");
  // Distance range of the bounding box corners from the default eye.
  double nearest = std::numeric_limits<double>::infinity(), farthest = 0;
  for (int i = 0; i < 8; ++i)
  {
    const double p[3] = { b[i & 1], b[2 + ((i >> 1) & 1)], b[4 + ((i >> 2) & 1)] };
    const double dd = std::sqrt(vtkMath::Distance2BetweenPoints(p, info.eye));
    farthest = std::max(farthest, dd);
    nearest = std::min(nearest, dd);
  }
  info.nearestM = nearest;
  info.farthestM = farthest;
  return info;
}
} // namespace lenssim
