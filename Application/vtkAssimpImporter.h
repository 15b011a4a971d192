#pragma once
// vtkAssimpImporter: a vtkImporter over the Open Asset Import Library, after
// F3D's vtkF3DAssimpImporter. The import itself runs guarded in a child
// process (LensIO/ModelImport.h); this class turns the scene it returns into
// actors: one per mesh instance, its node's accumulated transform as the
// actor's user matrix, with normals, tangents, texture coordinates, vertex
// colours, and a property from the mesh's material (colour, opacity,
// textures; for glTF 2 the PBR base colour, metallic, roughness and normal
// map). The file's cameras are listed, not applied: lenssim sets the camera
// (Scenes.cxx picks one by --camera). Lights of the file are not imported:
// lenssim lights every scene with its headlight unless a scene file says
// otherwise.
//
// Errors do not throw through VTK: after Update(), GetError() is empty or
// the complete message (file and reason).
#include "ModelImport.h"

#include <vtkImporter.h>
#include <vtkSmartPointer.h>

#include <string>
#include <vector>

class vtkTexture;

class vtkAssimpImporter : public vtkImporter
{
public:
  static vtkAssimpImporter* New();
  vtkTypeMacro(vtkAssimpImporter, vtkImporter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  // A repeated, mipmapped texture of RGBA8 texels (rows top-down, as in
  // files); `srgb` for colour textures that PBR shading must linearise.
  static vtkSmartPointer<vtkTexture> MakeTexture(const lenssim::TextureImage& image, bool srgb);

  vtkSetStringMacro(FileName);
  vtkGetStringMacro(FileName);
  // Limits of the guarded import: megabytes (0: --max-memory's) and seconds.
  vtkSetMacro(MaxMemoryMB, double);
  vtkGetMacro(MaxMemoryMB, double);
  vtkSetMacro(TimeLimit, double);
  vtkGetMacro(TimeLimit, double);

  // One camera of the file, in file units and axes (before lenssim's units
  // and placement), its node's transform applied.
  struct Camera
  {
    std::string name;
    double position[3] = { 0, 0, 0 };
    double focalPoint[3] = { 0, 0, -1 };
    double viewUp[3] = { 0, 1, 0 };
    double fovHDeg = 0;     // full horizontal angle
    double aspect = 0;      // width / height as the file states it (0: unknown)
    bool orthographic = false;
    std::string convention; // how the file's field of view was read
  };

  const std::string& GetError() const { return this->Error; }
  const std::vector<Camera>& GetCameras() const { return this->Cameras; }
  const std::vector<std::string>& GetTexturesFound() const { return this->TexturesFound; }
  const std::vector<std::string>& GetTexturesMissing() const { return this->TexturesMissing; }
  const std::vector<std::string>& GetWarnings() const { return this->Warnings; }
  // glTF2, glTF, FBX, Collada, OBJ, 3DS, ... (the importer assimp used).
  const std::string& GetFormat() const { return this->Format; }
  const std::string& GetFormatDescription() const { return this->FormatDescription; }
  // Metres per file unit as the file states it (0: it states none), and where that came from.
  double GetMetresPerUnit() const { return this->MetresPerUnit; }
  const std::string& GetUnitsSource() const { return this->UnitsSource; }
  // The file's up axis after assimp's own conversions ("y", "z", "-z", ...).
  const std::string& GetUpAxis() const { return this->UpAxis; }
  double GetImportSeconds() const { return this->ImportSeconds; }
  vtkIdType GetNumberOfTriangles() const { return this->Triangles; }
  int GetNumberOfMeshActors() const { return this->MeshActors; }

protected:
  vtkAssimpImporter();
  ~vtkAssimpImporter() override;

  int ImportBegin() override;
  void ImportEnd() override;
  void ImportActors(vtkRenderer* renderer) override;
  void ImportCameras(vtkRenderer*) override {}
  void ImportLights(vtkRenderer*) override {}

private:
  vtkAssimpImporter(const vtkAssimpImporter&) = delete;
  void operator=(const vtkAssimpImporter&) = delete;

  struct Internals;
  Internals* Internal;
  char* FileName = nullptr;
  double MaxMemoryMB = 0;
  double TimeLimit = 120;
  std::string Error;
  std::vector<Camera> Cameras;
  std::vector<std::string> TexturesFound, TexturesMissing, Warnings;
  std::string Format, FormatDescription, UnitsSource, UpAxis = "y";
  double MetresPerUnit = 0;
  double ImportSeconds = 0;
  vtkIdType Triangles = 0;
  int MeshActors = 0;
};
