#pragma once
// Model files through the Open Asset Import Library (assimp), guarded. No VTK.
//
// assimp is run on the user's file in a child process under a memory limit
// (RLIMIT_AS, plus a resident-size watchdog that also works under
// AddressSanitizer) and a time limit, and hands the imported scene back in
// its own binary format ("assbin") through a pipe. A file that makes an
// importer crash, allocate without end or loop ends that child, not lenssim,
// and comes back as a LensError naming the file and what happened; the
// parent only ever parses assbin it was just given by its own child.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

struct aiScene;
namespace Assimp
{
class Importer;
}

namespace lenssim
{
struct ModelImportLimits
{
  size_t maxMemoryBytes = 0; // 0: memoryLimitBytes() (--max-memory)
  double timeLimitS = 120;   // wall-clock seconds for the import
};

struct ImportedModel
{
  std::shared_ptr<Assimp::Importer> importer; // owns `scene`
  const aiScene* scene = nullptr;
  std::string path;
  // The importer that read the file ("glTF2", "glTF", "FBX", "Collada",
  // "OBJ", "3DS", ...): decides the conventions of units, cameras, colours.
  std::string format;
  std::string formatDescription; // assimp's own name for it
  // Metres per file unit when the format states it (glTF: 1; FBX:
  // UnitScaleFactor cm; COLLADA's <unit meter> is applied by assimp to the
  // root node, so 1), else 0.
  double metresPerUnit = 0;
  std::string unitsSource;  // where metresPerUnit came from, for the summary
  std::string upAxis;       // "y", "z", ...: the file's up axis after assimp's own conversion
  double importSeconds = 0; // child import, transfer and parse
};

// True when assimp has an importer for the file's extension.
bool modelExtensionSupported(const std::string& path);
// "*.3ds;*.fbx;..." as assimp lists them.
std::string modelExtensionList();
// Debian's libassimp version, e.g. "5.2.5".
std::string assimpVersion();

// Imports a model file (see above). Throws LensError naming the file:
// missing or unreadable, no importer for it, assimp's reason for refusing it,
// memory or time limit exceeded, the importer crashed (signal).
ImportedModel importModel(const std::string& path, const ModelImportLimits& limits = {});

// Raw RGBA8 texels, rows top-down (as in image files).
struct TextureImage
{
  int width = 0, height = 0;
  std::vector<unsigned char> rgba;
};

// A texture from an image file (OpenImageIO: PNG, JPEG, TGA, BMP, TIFF, DDS,
// ...), or from bytes held in memory (embedded textures; `formatHint` is
// assimp's achFormatHint such as "png" or "jpg"). Throws LensError with the
// reason; callers turn it into a warning.
TextureImage readTextureFile(const std::string& path);
TextureImage decodeTexture(const unsigned char* data, size_t size, const std::string& formatHint);

// Finds a texture a model names: `\` or `/` separators, relative to the
// model's folder or absolute, case-insensitively where the file system
// disagrees, and finally by its bare file name in the model's folder.
// Returns "" when nothing matches; `tried` gets the first path looked at.
std::string resolveTexturePath(const std::string& modelPath, const std::string& named, std::string* tried = nullptr);
} // namespace lenssim
