#include "Scenes.h"

#include "LensError.h"

#include <vtk3DSImporter.h>
#include <vtkActor.h>
#include <vtkActorCollection.h>
#include <vtkAppendPolyData.h>
#include <vtkCubeSource.h>
#include <vtkGLTFImporter.h>
#include <vtkImageData.h>
#include <vtkLinearExtrusionFilter.h>
#include <vtkMapper.h>
#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkOBJImporter.h>
#include <vtkPLYReader.h>
#include <vtkPlaneSource.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSTLReader.h>
#include <vtkSphereSource.h>
#include <vtkTexture.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkUnsignedCharArray.h>
#include <vtkPointData.h>
#include <vtkVectorText.h>
#include <vtkXMLPolyDataReader.h>

#include <algorithm>
#include <cstring>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>

namespace lenssim
{
namespace
{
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

vtkSmartPointer<vtkActor> planeActor(const double origin[3], const double p1[3], const double p2[3],
  vtkTexture* texture, double repeat = 1, const double color[3] = nullptr)
{
  vtkNew<vtkPlaneSource> plane;
  plane->SetOrigin(origin[0], origin[1], origin[2]);
  plane->SetPoint1(p1[0], p1[1], p1[2]);
  plane->SetPoint2(p2[0], p2[1], p2[2]);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(plane->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  if (texture)
  {
    // Repeat the texture by scaling the texture coordinates.
    vtkNew<vtkTransform> tt;
    tt->Scale(repeat, repeat, 1);
    texture->SetTransform(tt);
    actor->SetTexture(texture);
  }
  if (color)
    actor->GetProperty()->SetColor(color[0], color[1], color[2]);
  actor->GetProperty()->SetAmbient(0.35);
  actor->GetProperty()->SetDiffuse(0.75);
  return actor;
}

// Black text lying flat on the plane z = zPlane + 1 mm, `height` m tall
// letters, left edge at x, baseline at y.
vtkSmartPointer<vtkActor> textActor(const std::string& text, double x, double y, double z, double height,
  const double color[3], double tiltXDeg = 0)
{
  vtkNew<vtkVectorText> vt;
  vt->SetText(text.c_str());
  vtkNew<vtkTransform> t;
  t->Translate(x, y, z);
  t->RotateX(tiltXDeg);
  t->Scale(height, height, height);
  vtkNew<vtkTransformPolyDataFilter> tf;
  tf->SetInputConnection(vt->GetOutputPort());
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

vtkSmartPointer<vtkActor> boxActor(double cx, double cy, double cz, double sx, double sy, double sz,
  vtkTexture* texture, const double color[3])
{
  vtkNew<vtkCubeSource> cube;
  cube->SetCenter(cx, cy, cz);
  cube->SetXLength(sx);
  cube->SetYLength(sy);
  cube->SetZLength(sz);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(cube->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  if (texture)
    actor->SetTexture(texture);
  actor->GetProperty()->SetColor(color[0], color[1], color[2]);
  actor->GetProperty()->SetAmbient(0.35);
  actor->GetProperty()->SetDiffuse(0.75);
  return actor;
}

const double kWhite[3] = { 0.95, 0.95, 0.92 };
const double kBlack[3] = { 0.02, 0.02, 0.02 };

void buildOptometry(vtkRenderer* ren, SceneInfo& info)
{
  info.description = "optometry room: a reading card at 40 cm below eye level, a screen at 70 cm, a letter "
                     "chart at 5 m, textured floor and walls";
  const double floorA[3] = { 0.75, 0.7, 0.6 }, floorB[3] = { 0.35, 0.3, 0.25 };
  const double wallA[3] = { 0.85, 0.85, 0.8 }, wallB[3] = { 0.6, 0.65, 0.7 };
  // Room: floor 1.2 m below the eye, walls 1.5 m to the sides, back wall at
  // 5.5 m (the chart hangs just in front of it).
  {
    const double o[3] = { -1.5, -1.2, -0.2 }, p1[3] = { 1.5, -1.2, -0.2 }, p2[3] = { -1.5, -1.2, -5.6 };
    ren->AddActor(planeActor(o, p1, p2, checkerTexture(2, floorA, floorB), 8));
  }
  {
    const double o[3] = { -1.5, -1.2, -5.6 }, p1[3] = { 1.5, -1.2, -5.6 }, p2[3] = { -1.5, 1.3, -5.6 };
    ren->AddActor(planeActor(o, p1, p2, checkerTexture(2, wallA, wallB), 6));
  }
  for (double side : { -1.5, 1.5 })
  {
    const double o[3] = { side, -1.2, -0.2 }, p1[3] = { side, -1.2, -5.6 }, p2[3] = { side, 1.3, -0.2 };
    ren->AddActor(planeActor(o, p1, p2, checkerTexture(2, wallA, wallB), 6));
  }
  // Letter chart at 5 m: rows of letters from 20/200 (73 mm) down to 20/20.
  {
    const double o[3] = { -0.6, -0.1, -5.0 }, p1[3] = { 0.6, -0.1, -5.0 }, p2[3] = { -0.6, 1.1, -5.0 };
    ren->AddActor(planeActor(o, p1, p2, nullptr, 1, kWhite));
    // 20/400 down to 20/40 (a 20/20 letter is 7.3 mm at 5 m: smaller than
    // a pixel of the default view).
    const char* rows[] = { "E", "F P", "T O Z", "L P E D", "P E C F D", "E D F C Z P", "F E L O P Z D" };
    const double sizes[] = { 0.175, 0.0873, 0.0582, 0.0436, 0.0349, 0.0291, 0.0218 };
    double y = 1.05;
    for (int i = 0; i < 7; ++i)
    {
      y -= sizes[i] * 1.6;
      const double width = sizes[i] * 0.8 * std::strlen(rows[i]);
      ren->AddActor(textActor(rows[i], -width / 2, y, -4.999, sizes[i], kBlack));
    }
  }
  // Screen at 70 cm, to the right and below eye level (about 12 degrees
  // down: the intermediate zone), showing lines of text.
  {
    ren->AddActor(boxActor(0.2, -0.17, -0.72, 0.36, 0.23, 0.03, nullptr, kBlack));
    const double o[3] = { 0.03, -0.27, -0.704 }, p1[3] = { 0.37, -0.27, -0.704 }, p2[3] = { 0.03, -0.07, -0.704 };
    const double screen[3] = { 0.93, 0.95, 0.97 };
    ren->AddActor(planeActor(o, p1, p2, nullptr, 1, screen));
    const char* lines[] = { "INTERMEDIATE ZONE", "Screen at 70 cm", "Progressive lenses", "give a narrow",
      "corridor for this" };
    const double codeColor[3] = { 0.1, 0.2, 0.5 };
    for (int i = 0; i < 5; ++i)
      ren->AddActor(textActor(lines[i], 0.05, -0.10 - 0.034 * i, -0.703, 0.016, codeColor));
  }
  // Reading card at 40 cm from the eye, 28 degrees below eye level, tilted
  // toward the eye, with text from N12 down to N5 (1.75 to 0.75 mm x-height
  // scale: N-point sizes as letter heights).
  {
    const double a = 28.0 * M_PI / 180.0, d = 0.40;
    const double cy = -d * std::sin(a), cz = -d * std::cos(a);
    vtkNew<vtkTransform> t;
    t->Translate(-0.03, cy, cz);
    t->RotateX(28.0); // face the eye
    vtkNew<vtkPlaneSource> plane;
    plane->SetOrigin(-0.07, -0.05, 0);
    plane->SetPoint1(0.07, -0.05, 0);
    plane->SetPoint2(-0.07, 0.05, 0);
    vtkNew<vtkTransformPolyDataFilter> tf;
    tf->SetInputConnection(plane->GetOutputPort());
    tf->SetTransform(t);
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputConnection(tf->GetOutputPort());
    vtkNew<vtkActor> card;
    card->SetMapper(m);
    card->GetProperty()->SetColor(kWhite[0], kWhite[1], kWhite[2]);
    card->GetProperty()->SetAmbient(0.5);
    ren->AddActor(card);
    const char* lines[] = { "N12 The quick brown fox", "N10 jumps over the lazy dog", "N8 Progressive lenses have",
      "N6 a near zone for reading", "N5 and blur at the sides" };
    const double heights[] = { 0.0042, 0.0035, 0.0028, 0.0021, 0.00175 };
    double y = 0.04;
    for (int i = 0; i < 5; ++i)
    {
      y -= heights[i] * 2.2;
      vtkNew<vtkVectorText> vt;
      vt->SetText(lines[i]);
      vtkNew<vtkTransform> lt;
      lt->DeepCopy(t);
      lt->Translate(-0.065, y, 0.0005);
      lt->Scale(heights[i], heights[i], heights[i]);
      vtkNew<vtkTransformPolyDataFilter> ltf;
      ltf->SetInputConnection(vt->GetOutputPort());
      ltf->SetTransform(lt);
      vtkNew<vtkPolyDataMapper> lm;
      lm->SetInputConnection(ltf->GetOutputPort());
      vtkNew<vtkActor> la;
      la->SetMapper(lm);
      la->GetProperty()->SetColor(kBlack[0], kBlack[1], kBlack[2]);
      la->GetProperty()->SetAmbient(1.0);
      la->GetProperty()->SetDiffuse(0.0);
      ren->AddActor(la);
    }
  }
  // A table under the card and screen.
  {
    const double o[3] = { -0.6, -0.45, -0.25 }, p1[3] = { 0.6, -0.45, -0.25 }, p2[3] = { -0.6, -0.45, -0.95 };
    const double woodA[3] = { 0.55, 0.38, 0.22 }, woodB[3] = { 0.48, 0.32, 0.18 };
    ren->AddActor(planeActor(o, p1, p2, checkerTexture(16, woodA, woodB), 1));
  }
}

void buildCubes(vtkRenderer* ren, SceneInfo& info)
{
  info.description = "two textured cubes, one at 1 m and one at 5 m, on a checkered floor (the paper's figure 7)";
  const double a[3] = { 0.9, 0.85, 0.2 }, b[3] = { 0.15, 0.2, 0.6 };
  const double c[3] = { 0.9, 0.3, 0.2 }, d[3] = { 0.95, 0.95, 0.95 };
  ren->AddActor(boxActor(-0.18, -0.05, -1.0, 0.25, 0.25, 0.25, checkerTexture(6, a, b), kWhite));
  ren->AddActor(boxActor(0.9, 0.1, -5.0, 1.0, 1.0, 1.0, checkerTexture(6, c, d), kWhite));
  const double fa[3] = { 0.7, 0.7, 0.7 }, fb[3] = { 0.3, 0.3, 0.3 };
  const double o[3] = { -3, -0.6, -0.3 }, p1[3] = { 3, -0.6, -0.3 }, p2[3] = { -3, -0.6, -8 };
  ren->AddActor(planeActor(o, p1, p2, checkerTexture(2, fa, fb), 12));
}

void buildGrid(vtkRenderer* ren, SceneInfo& info)
{
  info.description = "a tiled wall 1.5 m ahead and a tiled floor 1.2 m below the eye, 10 cm tiles with dark "
                     "lines (straight lines make distortion and swim plain)";
  // Wall: 6 x 4 m at z = -1.5, tiles 0.1 m (the texture holds 4 x 4 tiles,
  // repeated 15 x 10 times).
  {
    const double o[3] = { -3, -1.2, -1.5 }, p1[3] = { 3, -1.2, -1.5 }, p2[3] = { -3, 2.8, -1.5 };
    auto a = planeActor(o, p1, p2, tileTexture(4, 6), 1);
    vtkNew<vtkTransform> tt;
    tt->Scale(15, 10, 1);
    a->GetTexture()->SetTransform(tt);
    ren->AddActor(a);
  }
  // Floor: 6 m wide from the wall to 0.2 m behind the eye.
  {
    const double o[3] = { -3, -1.2, 0.2 }, p1[3] = { 3, -1.2, 0.2 }, p2[3] = { -3, -1.2, -1.5 };
    auto a = planeActor(o, p1, p2, tileTexture(4, 6), 1);
    vtkNew<vtkTransform> tt;
    tt->Scale(15, 4.25, 1);
    a->GetTexture()->SetTransform(tt);
    ren->AddActor(a);
  }
  info.look[1] = -0.25;
}

// Smallest distance of any vertex from the origin (the default eye), with
// every actor's transform applied.
double nearestVertexDistance(vtkRenderer* ren)
{
  double best = std::numeric_limits<double>::infinity();
  vtkActorCollection* actors = ren->GetActors();
  actors->InitTraversal();
  for (vtkActor* a = actors->GetNextActor(); a; a = actors->GetNextActor())
  {
    auto* pd = a->GetMapper() ? vtkPolyData::SafeDownCast(a->GetMapper()->GetInputAsDataSet()) : nullptr;
    if (!pd || !pd->GetPoints())
      continue;
    vtkNew<vtkMatrix4x4> m;
    a->GetMatrix(m);
    for (vtkIdType i = 0; i < pd->GetNumberOfPoints(); ++i)
    {
      double p[4] = { 0, 0, 0, 1 };
      pd->GetPoint(i, p);
      double q[4];
      m->MultiplyPoint(p, q);
      best = std::min(best, std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]));
    }
  }
  return best;
}

std::string lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char ch) { return std::tolower(ch); });
  return s;
}

void importFile(const SceneOptions& o, vtkRenderer* ren, vtkRenderWindow* win, SceneInfo& info)
{
  namespace fs = std::filesystem;
  const std::string path = o.scene;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw LensError("--scene " + path + ": no such file (expected builtin:NAME or a model file)");
  const std::string ext = lower(fs::path(path).extension().string());
  info.name = fs::path(path).filename().string();
  info.description = "imported model " + path;
  vtkSmartPointer<vtkPolyData> poly;
  if (ext == ".gltf" || ext == ".glb" || ext == ".obj" || ext == ".3ds")
  {
    vtkSmartPointer<vtkImporter> importer;
    if (ext == ".obj")
    {
      auto obj = vtkSmartPointer<vtkOBJImporter>::New();
      obj->SetFileName(path.c_str());
      const fs::path mtl = fs::path(path).replace_extension(".mtl");
      if (fs::exists(mtl, ec))
        obj->SetFileNameMTL(mtl.string().c_str());
      // A trailing separator: vtkOBJImporter appends texture names to it.
      obj->SetTexturePath((fs::absolute(path).parent_path().string() + "/").c_str());
      importer = obj;
    }
    else if (ext == ".3ds")
    {
      auto i3 = vtkSmartPointer<vtk3DSImporter>::New();
      i3->SetFileName(path.c_str());
      i3->ComputeNormalsOn();
      importer = i3;
    }
    else
    {
      auto gl = vtkSmartPointer<vtkGLTFImporter>::New();
      gl->SetFileName(path.c_str());
      importer = gl;
    }
    importer->SetRenderWindow(win);
    // The importer fills the window's first renderer: ours.
    try
    {
      importer->Update();
    }
    catch (const std::exception& e)
    {
      throw LensError("--scene " + path + ": the importer failed (" + e.what() + ")");
    }
    // Importers may add lights and cameras of their own; lenssim sets the camera.
  }
  else
  {
    vtkSmartPointer<vtkAlgorithm> reader;
    if (ext == ".ply")
    {
      auto r = vtkSmartPointer<vtkPLYReader>::New();
      r->SetFileName(path.c_str());
      reader = r;
    }
    else if (ext == ".stl")
    {
      auto r = vtkSmartPointer<vtkSTLReader>::New();
      r->SetFileName(path.c_str());
      reader = r;
    }
    else if (ext == ".vtp")
    {
      auto r = vtkSmartPointer<vtkXMLPolyDataReader>::New();
      r->SetFileName(path.c_str());
      reader = r;
    }
    else
      throw LensError("--scene " + path + ": unsupported format '" + ext +
        "' (glTF/GLB, OBJ with MTL, PLY, STL, 3DS, VTP)");
    reader->Update();
    poly = vtkPolyData::SafeDownCast(reader->GetOutputDataObject(0));
    if (!poly || poly->GetNumberOfPoints() == 0)
      throw LensError("--scene " + path + ": could not be read, or holds no geometry");
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputData(poly);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    a->GetProperty()->SetColor(0.8, 0.75, 0.65);
    ren->AddActor(a);
  }
  if (ren->GetActors()->GetNumberOfItems() == 0)
    throw LensError("--scene " + path + ": could not be read, or holds nothing to render");

  // Units and up axis, then placement: nearest point at --distance-m ahead,
  // centred on the view axis.
  double scale = o.scale > 0 ? o.scale : 1.0;
  if (o.scale <= 0)
  {
    if (o.units == "cm")
      scale = 0.01;
    else if (o.units == "mm")
      scale = 0.001;
    else if (o.units == "in")
      scale = 0.0254;
    else if (o.units != "m")
      throw LensError("--units '" + o.units + "': expected m, cm, mm or in");
  }
  vtkNew<vtkTransform> t;
  t->PostMultiply();
  t->Scale(scale, scale, scale);
  if (o.up == "z")
    t->RotateX(-90);
  else if (o.up == "-z")
    t->RotateX(90);
  else if (o.up == "x")
    t->RotateZ(90);
  else if (o.up == "-x")
    t->RotateZ(-90);
  else if (o.up == "-y")
    t->RotateX(180);
  else if (o.up != "y")
    throw LensError("--up '" + o.up + "': expected x, y, z, -x, -y or -z");
  // Importers place the parts of a model with each actor's own matrix (glTF
  // nodes): keep it, and apply units, up axis and placement after it.
  vtkActorCollection* actors = ren->GetActors();
  actors->InitTraversal();
  for (vtkActor* a = actors->GetNextActor(); a; a = actors->GetNextActor())
  {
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
  }
  double b[6];
  ren->ComputeVisiblePropBounds(b);
  if (!vtkMath::AreBoundsInitialized(b))
    throw LensError("--scene " + path + ": nothing visible");
  t->Translate(-(b[0] + b[1]) / 2, -(b[2] + b[3]) / 2, -o.distanceM - b[5]);
  // The bounding box's front face is nearer than the model's nearest point
  // unless the model is a box: move it until its nearest vertex is at the
  // distance asked (a few steps converge: the shift acts along the view axis).
  for (int step = 0; step < 6; ++step)
  {
    const double nearest = nearestVertexDistance(ren);
    if (!std::isfinite(nearest) || std::abs(nearest - o.distanceM) < 1e-4 * o.distanceM)
      break;
    t->Translate(0, 0, nearest - o.distanceM);
  }
  info.look[0] = 0;
  info.look[1] = 0;
  info.look[2] = -o.distanceM - (b[5] - b[4]) / 2;
}
} // namespace

const char* builtinSceneList()
{
  return "optometry, cubes, grid";
}

SceneInfo buildScene(const SceneOptions& o, vtkRenderer* ren, vtkRenderWindow* win)
{
  SceneInfo info;
  const std::string prefix = "builtin:";
  if (o.scene.compare(0, prefix.size(), prefix) == 0)
  {
    info.name = o.scene.substr(prefix.size());
    if (info.name == "optometry")
    {
      buildOptometry(ren, info);
      info.look[1] = -0.05;
    }
    else if (info.name == "cubes")
      buildCubes(ren, info);
    else if (info.name == "grid")
      buildGrid(ren, info);
    else
      throw LensError("--scene '" + o.scene + "': no built-in scene of that name (built-in scenes: " +
        builtinSceneList() + ")");
  }
  else
  {
    importFile(o, ren, win, info);
  }
  ren->SetBackground(0.05, 0.05, 0.08);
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
