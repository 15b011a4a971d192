#include "vtkAssimpImporter.h"

#include "LensError.h"
#include "ModelImport.h"

#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/scene.h>

#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkTexture.h>
#include <vtkUnsignedCharArray.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <map>
#include <set>

vtkStandardNewMacro(vtkAssimpImporter);

struct vtkAssimpImporter::Internals
{
  lenssim::ImportedModel model;
  std::map<std::string, vtkSmartPointer<vtkTexture>> textures; // by resolved path or "*N"
  std::set<std::string> failedTextures;
  std::vector<vtkSmartPointer<vtkProperty>> properties; // by material index
  std::vector<vtkSmartPointer<vtkTexture>> colorTextures; // Phong: the actor's texture, by material
};

namespace
{
void toVtk(const aiMatrix4x4& m, vtkMatrix4x4* out)
{
  const ai_real* r[4] = { m[0], m[1], m[2], m[3] };
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      out->SetElement(i, j, r[i][j]);
}

double srgbEncode(double linear)
{
  linear = std::min(1.0, std::max(0.0, linear));
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1 / 2.4) - 0.055;
}

// Per-vertex 3-vectors (normals, tangents) as a float array; a non-finite
// one becomes (fx, fy, fz).
vtkSmartPointer<vtkFloatArray> vectorArray(
  const aiVector3D* v, unsigned n, const char* name, float fx, float fy, float fz)
{
  auto a = vtkSmartPointer<vtkFloatArray>::New();
  a->SetNumberOfComponents(3);
  a->SetNumberOfTuples(n);
  for (unsigned i = 0; i < n; ++i)
  {
    const bool fin = std::isfinite(v[i].x) && std::isfinite(v[i].y) && std::isfinite(v[i].z);
    const float t[3] = { fin ? v[i].x : fx, fin ? v[i].y : fy, fin ? v[i].z : fz };
    a->SetTypedTuple(i, t);
  }
  a->SetName(name);
  return a;
}
} // namespace

vtkSmartPointer<vtkTexture> vtkAssimpImporter::MakeTexture(const lenssim::TextureImage& t, bool srgb)
{
  vtkNew<vtkImageData> img;
  img->SetDimensions(t.width, t.height, 1);
  img->AllocateScalars(VTK_UNSIGNED_CHAR, 4);
  auto* p = static_cast<unsigned char*>(img->GetScalarPointer());
  // Files are top-down; VTK's texture rows start at t = 0, the bottom.
  const size_t row = static_cast<size_t>(t.width) * 4;
  for (int r = 0; r < t.height; ++r)
    std::memcpy(p + static_cast<size_t>(r) * row, t.rgba.data() + static_cast<size_t>(t.height - 1 - r) * row, row);
  auto tex = vtkSmartPointer<vtkTexture>::New();
  tex->SetInputData(img);
  tex->InterpolateOn();
  tex->MipmapOn();
  tex->RepeatOn();
  tex->SetColorModeToDirectScalars();
  tex->SetUseSRGBColorSpace(srgb);
  return tex;
}

vtkAssimpImporter::vtkAssimpImporter()
  : Internal(new Internals)
{
}

vtkAssimpImporter::~vtkAssimpImporter()
{
  this->SetFileName(nullptr);
  delete this->Internal;
}

void vtkAssimpImporter::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << (this->FileName ? this->FileName : "(none)") << "\n";
  os << indent << "MaxMemoryMB: " << this->MaxMemoryMB << "\n";
  os << indent << "TimeLimit: " << this->TimeLimit << "\n";
  os << indent << "Format: " << this->Format << "\n";
  os << indent << "MetresPerUnit: " << this->MetresPerUnit << "\n";
  os << indent << "Cameras: " << this->Cameras.size() << "\n";
  os << indent << "Error: " << this->Error << "\n";
}

int vtkAssimpImporter::ImportBegin()
{
  this->Error.clear();
  this->Cameras.clear();
  this->TexturesFound.clear();
  this->TexturesMissing.clear();
  this->Warnings.clear();
  this->Triangles = 0;
  this->MeshActors = 0;
  if (!this->FileName)
  {
    this->Error = "vtkAssimpImporter: no file name";
    return 0;
  }
  lenssim::ModelImportLimits limits;
  limits.maxMemoryBytes = static_cast<size_t>(this->MaxMemoryMB * 1048576.0);
  limits.timeLimitS = this->TimeLimit;
  try
  {
    this->Internal->model = lenssim::importModel(this->FileName, limits);
  }
  catch (const std::exception& e)
  {
    this->Error = e.what();
    return 0;
  }
  const lenssim::ImportedModel& m = this->Internal->model;
  this->Format = m.format;
  this->FormatDescription = m.formatDescription;
  this->MetresPerUnit = m.metresPerUnit;
  this->UnitsSource = m.unitsSource;
  this->UpAxis = m.upAxis;
  this->ImportSeconds = m.importSeconds;

  // Cameras: the node of the same name places each one.
  const aiScene* s = m.scene;
  for (unsigned i = 0; i < s->mNumCameras; ++i)
  {
    const aiCamera* c = s->mCameras[i];
    aiMatrix4x4 global;
    if (const aiNode* n = s->mRootNode ? s->mRootNode->FindNode(c->mName) : nullptr)
      for (const aiNode* p = n; p; p = p->mParent)
        global = p->mTransformation * global;
    aiMatrix3x3 rot(global);
    // assimp 5.2's glTF 2 importer copies the camera node's own translation
    // into mPosition as well as keeping it in the node: the camera sits at
    // its node's origin (tested with a translated, rotated, parented node).
    const aiVector3D local = m.format == "glTF2" ? aiVector3D(0, 0, 0) : c->mPosition;
    const aiVector3D pos = global * local;
    const aiVector3D look = rot * c->mLookAt;
    const aiVector3D up = rot * c->mUp;
    Camera cam;
    cam.name = c->mName.length ? c->mName.C_Str() : "camera " + std::to_string(i);
    for (int k = 0; k < 3; ++k)
    {
      cam.position[k] = pos[k];
      cam.focalPoint[k] = pos[k] + look[k];
      cam.viewUp[k] = up[k];
    }
    cam.aspect = c->mAspect;
    cam.orthographic = c->mOrthographicWidth > 0;
    // assimp 5.2.5 reports mHorizontalFOV differently per importer
    // (Documentation/Application.md, "File cameras"); each is turned into
    // the full horizontal angle lenssim's --fov-h means.
    const double raw = c->mHorizontalFOV;
    const double aspect = c->mAspect > 0 ? c->mAspect : 1.0;
    double h = 0;
    if (m.format == "glTF2")
    {
      // yfov x aspect: the full vertical angle times the aspect ratio.
      const double yfov = raw / aspect;
      h = 2 * std::atan(std::tan(yfov / 2) * aspect);
      cam.convention = "glTF 2: yfov x aspect";
    }
    else if (m.format == "glTF")
    {
      h = 2 * std::atan(std::tan(raw / 2) * aspect);
      cam.convention = "glTF 1: yfov";
    }
    else if (m.format == "FBX" || m.format == "Collada")
    {
      h = raw;
      cam.convention = m.format + ": full horizontal angle";
    }
    else
    {
      h = 2 * raw;
      cam.convention = "assimp's documented half horizontal angle";
    }
    cam.fovHDeg = h * 180.0 / M_PI;
    this->Cameras.push_back(cam);
  }
  return 1;
}

void vtkAssimpImporter::ImportEnd()
{
  // The VTK objects hold their own copies; the assimp scene can go.
  this->Internal->model = {};
  this->Internal->textures.clear();
  this->Internal->properties.clear();
  this->Internal->colorTextures.clear();
}

void vtkAssimpImporter::ImportActors(vtkRenderer* renderer)
{
  const aiScene* s = this->Internal->model.scene;
  if (!s || !s->mRootNode)
    return;
  const std::string format = this->Format;
  const bool linearColours = format == "glTF2" || format == "glTF";
  const bool pbr = format == "glTF2";
  Internals& I = *this->Internal;

  // A texture named by a material: embedded ("*N" or by name) or a file.
  auto texture = [&](const aiMaterial* mat, const std::string& matName, aiTextureType type, bool srgb)
    -> vtkSmartPointer<vtkTexture> {
    aiString path;
    if (mat->GetTexture(type, 0, &path) != AI_SUCCESS || path.length == 0)
      return nullptr;
    const std::string named = path.C_Str();
    const std::string what = "material '" + matName + "'";
    const aiTexture* embedded = s->GetEmbeddedTexture(named.c_str());
    std::string file, tried;
    if (!embedded)
    {
      file = lenssim::resolveTexturePath(this->FileName, named, &tried);
      if (file.empty())
      {
        const std::string msg = what + ": texture '" + named + "' not found (tried " + tried + ")";
        if (I.failedTextures.insert(msg).second)
          this->TexturesMissing.push_back(msg);
        return nullptr;
      }
    }
    // One texture object per source and colour space.
    const std::string key = (embedded ? "embedded " + named : file) + (srgb ? " srgb" : "");
    auto it = I.textures.find(key);
    if (it != I.textures.end())
      return it->second;
    try
    {
      lenssim::TextureImage img;
      if (embedded && embedded->mHeight == 0)
        img = lenssim::decodeTexture(reinterpret_cast<const unsigned char*>(embedded->pcData), embedded->mWidth,
          embedded->achFormatHint);
      else if (embedded)
      {
        // Raw texels, aiTexel is B, G, R, A; rows top-down.
        if (embedded->mWidth > 32768 || embedded->mHeight > 32768)
          throw lenssim::LensError("an embedded texture of " + std::to_string(embedded->mWidth) + " x " +
            std::to_string(embedded->mHeight) + " texels");
        img.width = static_cast<int>(embedded->mWidth);
        img.height = static_cast<int>(embedded->mHeight);
        img.rgba.resize(static_cast<size_t>(img.width) * img.height * 4);
        for (size_t i = 0, n = static_cast<size_t>(img.width) * img.height; i < n; ++i)
        {
          const aiTexel& t = embedded->pcData[i];
          img.rgba[i * 4 + 0] = t.r;
          img.rgba[i * 4 + 1] = t.g;
          img.rgba[i * 4 + 2] = t.b;
          img.rgba[i * 4 + 3] = t.a;
        }
      }
      else
        img = lenssim::readTextureFile(file);
      auto tex = MakeTexture(img, srgb);
      I.textures[key] = tex;
      const std::string found = what + ": " + (embedded ? "embedded texture '" + named + "'" : file);
      if (std::find(this->TexturesFound.begin(), this->TexturesFound.end(), found) == this->TexturesFound.end())
        this->TexturesFound.push_back(found);
      return tex;
    }
    catch (const std::exception& e)
    {
      const std::string msg = what + ": texture '" + named + "' unreadable (" + e.what() + ")";
      if (I.failedTextures.insert(msg).second)
        this->TexturesMissing.push_back(msg);
      I.textures[key] = nullptr;
      return nullptr;
    }
  };

  I.properties.assign(s->mNumMaterials, nullptr);
  I.colorTextures.assign(s->mNumMaterials, nullptr);
  for (unsigned mi = 0; mi < s->mNumMaterials; ++mi)
  {
    const aiMaterial* mat = s->mMaterials[mi];
    aiString nameStr;
    const std::string matName = mat->Get(AI_MATKEY_NAME, nameStr) == AI_SUCCESS && nameStr.length
      ? nameStr.C_Str() : "#" + std::to_string(mi);
    auto prop = vtkSmartPointer<vtkProperty>::New();
    aiColor4D c(0.8f, 0.8f, 0.8f, 1.0f);
    const bool hasBase = mat->Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS;
    if (!hasBase)
      mat->Get(AI_MATKEY_COLOR_DIFFUSE, c);
    double rgb[3] = { c.r, c.g, c.b };
    for (double& v : rgb)
      v = linearColours ? srgbEncode(v) : std::min(1.0, std::max(0.0, v));
    prop->SetColor(rgb);
    float opacity = 1;
    if (mat->Get(AI_MATKEY_OPACITY, opacity) != AI_SUCCESS || !std::isfinite(opacity))
      opacity = 1;
    opacity = std::min(1.0f, std::max(0.0f, opacity)) * (hasBase ? std::min(1.0f, std::max(0.0f, c.a)) : 1.0f);
    if (opacity <= 0)
    {
      // A wholly invisible material is, in practice, a transparency
      // convention read the wrong way round (COLLADA's A_ONE and RGB_ZERO,
      // FBX's TransparencyFactor): shown opaque, and said so.
      this->Warnings.push_back("material '" + matName + "' has opacity 0; rendered opaque");
      opacity = 1;
    }
    prop->SetOpacity(opacity);
    if (pbr)
    {
      prop->SetInterpolationToPBR();
      float metallic = 1, roughness = 1;
      mat->Get(AI_MATKEY_METALLIC_FACTOR, metallic);
      mat->Get(AI_MATKEY_ROUGHNESS_FACTOR, roughness);
      prop->SetMetallic(std::min(1.0f, std::max(0.0f, metallic)));
      prop->SetRoughness(std::min(1.0f, std::max(0.0f, roughness)));
      auto base = texture(mat, matName, aiTextureType_BASE_COLOR, true);
      if (!base)
        base = texture(mat, matName, aiTextureType_DIFFUSE, true);
      if (base)
        prop->SetBaseColorTexture(base);
      if (auto normal = texture(mat, matName, aiTextureType_NORMALS, false))
        prop->SetNormalTexture(normal);
    }
    else
    {
      prop->SetInterpolationToGouraud();
      auto tex = texture(mat, matName, aiTextureType_DIFFUSE, false);
      if (!tex)
        tex = texture(mat, matName, aiTextureType_BASE_COLOR, false);
      I.colorTextures[mi] = tex;
    }
    I.properties[mi] = prop;
  }

  // Meshes, as often as nodes instance them.
  std::map<unsigned, vtkSmartPointer<vtkPolyData>> meshes;
  auto meshData = [&](unsigned index) -> vtkSmartPointer<vtkPolyData> {
    auto it = meshes.find(index);
    if (it != meshes.end())
      return it->second;
    const aiMesh* mesh = s->mMeshes[index];
    vtkSmartPointer<vtkPolyData> pd;
    if (mesh->mNumVertices > 0 && mesh->mNumFaces > 0 && mesh->mVertices)
    {
      pd = vtkSmartPointer<vtkPolyData>::New();
      vtkNew<vtkPoints> pts;
      pts->SetDataTypeToFloat();
      pts->SetNumberOfPoints(mesh->mNumVertices);
      std::vector<char> bad(mesh->mNumVertices, 0);
      size_t nBad = 0;
      for (unsigned v = 0; v < mesh->mNumVertices; ++v)
      {
        const aiVector3D& p = mesh->mVertices[v];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        {
          bad[v] = 1;
          ++nBad;
          pts->SetPoint(v, 0, 0, 0);
        }
        else
          pts->SetPoint(v, p.x, p.y, p.z);
      }
      pd->SetPoints(pts);
      vtkNew<vtkCellArray> verts, lines, polys;
      size_t dropped = 0;
      for (unsigned f = 0; f < mesh->mNumFaces; ++f)
      {
        const aiFace& face = mesh->mFaces[f];
        bool ok = face.mNumIndices > 0 && face.mIndices;
        for (unsigned k = 0; ok && k < face.mNumIndices; ++k)
          ok = face.mIndices[k] < mesh->mNumVertices && !bad[face.mIndices[k]];
        if (!ok)
        {
          ++dropped;
          continue;
        }
        vtkCellArray* target = face.mNumIndices == 1 ? verts.Get() : face.mNumIndices == 2 ? lines.Get() : polys.Get();
        target->InsertNextCell(static_cast<vtkIdType>(face.mNumIndices));
        for (unsigned k = 0; k < face.mNumIndices; ++k)
          target->InsertCellPoint(face.mIndices[k]);
        if (face.mNumIndices >= 3)
          this->Triangles += face.mNumIndices - 2;
      }
      if (nBad || dropped)
        this->Warnings.push_back("mesh '" + std::string(mesh->mName.C_Str()) + "': " + std::to_string(nBad) +
          " vertices with non-finite coordinates, " + std::to_string(dropped) + " faces dropped");
      pd->SetVerts(verts);
      pd->SetLines(lines);
      pd->SetPolys(polys);
      if (mesh->mNormals)
        pd->GetPointData()->SetNormals(vectorArray(mesh->mNormals, mesh->mNumVertices, "Normals", 0, 0, 1));
      if (mesh->mTangents && mesh->mNormals)
        pd->GetPointData()->SetTangents(vectorArray(mesh->mTangents, mesh->mNumVertices, "Tangents", 1, 0, 0));
      if (mesh->mTextureCoords[0] && mesh->mNumUVComponents[0] >= 2)
      {
        vtkNew<vtkFloatArray> tc;
        tc->SetNumberOfComponents(2);
        tc->SetNumberOfTuples(mesh->mNumVertices);
        for (unsigned v = 0; v < mesh->mNumVertices; ++v)
        {
          const aiVector3D& a = mesh->mTextureCoords[0][v];
          const float t[2] = { std::isfinite(a.x) ? a.x : 0.f, std::isfinite(a.y) ? a.y : 0.f };
          tc->SetTypedTuple(v, t);
        }
        tc->SetName("TCoords");
        pd->GetPointData()->SetTCoords(tc);
      }
      if (mesh->mColors[0])
      {
        vtkNew<vtkUnsignedCharArray> col;
        col->SetNumberOfComponents(4);
        col->SetNumberOfTuples(mesh->mNumVertices);
        for (unsigned v = 0; v < mesh->mNumVertices; ++v)
        {
          const aiColor4D& a = mesh->mColors[0][v];
          auto q = [&](float x, bool encode) {
            double d = std::isfinite(x) ? x : 1.0;
            d = encode ? srgbEncode(d) : std::min(1.0, std::max(0.0, d));
            return static_cast<unsigned char>(std::lround(d * 255));
          };
          const unsigned char t[4] = { q(a.r, linearColours), q(a.g, linearColours), q(a.b, linearColours),
            q(a.a, false) };
          col->SetTypedTuple(v, t);
        }
        col->SetName("Colors");
        pd->GetPointData()->SetScalars(col);
      }
    }
    meshes[index] = pd;
    return pd;
  };

  // Nodes, depth first, with a guard against cycles and absurd depth.
  std::set<const aiNode*> visited;
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack{ { s->mRootNode, s->mRootNode->mTransformation } };
  while (!stack.empty())
  {
    auto [node, global] = stack.back();
    stack.pop_back();
    if (!visited.insert(node).second || visited.size() > 1000000)
      continue;
    for (unsigned k = 0; k < node->mNumMeshes; ++k)
    {
      const unsigned mi = node->mMeshes[k];
      if (mi >= s->mNumMeshes)
        continue;
      vtkSmartPointer<vtkPolyData> pd = meshData(mi);
      if (!pd)
        continue;
      vtkNew<vtkPolyDataMapper> mapper;
      mapper->SetInputData(pd);
      vtkNew<vtkActor> actor;
      actor->SetMapper(mapper);
      const unsigned mat = s->mMeshes[mi]->mMaterialIndex;
      if (mat < I.properties.size() && I.properties[mat])
      {
        actor->SetProperty(I.properties[mat]);
        // One depth per pixel: a translucent surface is drawn in the opaque
        // pass, blended over what was drawn before it, and its depth is the
        // pixel's (VTK's translucent pass would leave no depth at all).
        if (I.properties[mat]->GetOpacity() < 1)
          actor->ForceOpaqueOn();
        if (I.colorTextures[mat] && pd->GetPointData()->GetTCoords())
          actor->SetTexture(I.colorTextures[mat]);
      }
      if (pd->GetPointData()->GetScalars())
      {
        mapper->ScalarVisibilityOn();
        mapper->SetColorModeToDirectScalars();
      }
      else
        mapper->ScalarVisibilityOff();
      vtkNew<vtkMatrix4x4> m;
      toVtk(global, m);
      actor->SetUserMatrix(m);
      renderer->AddActor(actor);
      ++this->MeshActors;
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c)
      if (node->mChildren[c])
        stack.emplace_back(node->mChildren[c], global * node->mChildren[c]->mTransformation);
  }
}
