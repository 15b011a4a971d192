#include "ModelImport.h"

#include "OIIOModule.h"

#include "LensError.h"
#include "MemoryLimit.h"
#include "ImageFile.h"

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/importerdesc.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/version.h>


#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#if defined(__SANITIZE_ADDRESS__)
#define LENSSIM_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define LENSSIM_ASAN 1
#endif
#endif

namespace lenssim
{
namespace fs = std::filesystem;

namespace
{
// Exit codes of the import child.
constexpr int kChildOk = 0;
constexpr int kChildRefused = 3;   // assimp's error message follows on the pipe
constexpr int kChildMemory = 4;    // the watchdog saw the memory limit passed
constexpr int kChildTime = 5;      // the watchdog saw the time limit passed
constexpr int kChildInternal = 6;  // export to assbin failed

// What assimp does to every model: triangles (VTK draws polygons, but
// concave ones wrongly), normals where the file has none (smooth, so curved
// surfaces shade as such), tangents for normal maps, one primitive type per
// mesh, UV transforms baked in, and assimp's own structural validation so
// that no index out of range reaches lenssim's converter.
constexpr unsigned kPostProcess = aiProcess_Triangulate | aiProcess_GenSmoothNormals | aiProcess_CalcTangentSpace |
  aiProcess_SortByPType | aiProcess_TransformUVCoords | aiProcess_FindInvalidData | aiProcess_ValidateDataStructure;

std::string lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Pages of the process: total mapped and resident.
bool readStatm(size_t& vm, size_t& rss)
{
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f)
    return false;
  unsigned long a = 0, b = 0;
  const bool ok = std::fscanf(f, "%lu %lu", &a, &b) == 2;
  std::fclose(f);
  const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  vm = a * page;
  rss = b * page;
  return ok;
}

void writeAll(int fd, const void* data, size_t n)
{
  const char* p = static_cast<const char*>(data);
  while (n > 0)
  {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR)
      continue;
    if (w <= 0)
      _exit(kChildInternal);
    p += w;
    n -= static_cast<size_t>(w);
  }
}

std::string metaString(const aiScene* s, const char* key)
{
  aiString v;
  if (s->mMetaData && s->mMetaData->Get(key, v))
    return v.C_Str();
  return {};
}

// In the child: import, then send "OK\n<header lines>\n\n<assbin>" or an
// error line, and leave with _exit (no atexit handlers, no destructors of
// the parent's state such as its X connection or leak checks).
[[noreturn]] void childImport(const std::string& path, size_t budget, double timeLimitS, int fd)
{
  size_t vm0 = 0, rss0 = 0;
  readStatm(vm0, rss0);
#ifndef LENSSIM_ASAN
  // Address space: what the forked image already maps plus the budget. Under
  // AddressSanitizer the shadow memory reserves terabytes of address space,
  // so only the watchdog below applies there.
  rlimit r{};
  r.rlim_cur = r.rlim_max = static_cast<rlim_t>(vm0 + budget);
  setrlimit(RLIMIT_AS, &r);
#endif
  // The watchdog: resident memory and wall time. It ends the child from its
  // own thread, whatever the importer is doing.
  const auto t0 = std::chrono::steady_clock::now();
  std::thread([=] {
    for (;;)
    {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      size_t vm = 0, rss = 0;
      if (readStatm(vm, rss) && rss > rss0 + budget)
        _exit(kChildMemory);
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeLimitS)
        _exit(kChildTime);
    }
  }).detach();

  std::string header;
  std::string error;
  const aiExportDataBlob* blob = nullptr;
  try
  {
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(path, kPostProcess);
    if (!scene)
    {
      error = importer.GetErrorString();
      if (error.find("bad_alloc") != std::string::npos)
        _exit(kChildMemory); // an importer that caught its own allocation failure
      if (error.empty())
        error = "assimp could not import it";
    }
    else
    {
      std::ostringstream h;
      h.precision(17);
      h << "format\t" << metaString(scene, "SourceAsset_Format") << "\n";
      // FBX stores it as a float; other importers may use a double.
      float unitScaleF = 0;
      double unitScale = 0;
      if (scene->mMetaData && scene->mMetaData->Get("UnitScaleFactor", unitScaleF))
        unitScale = unitScaleF;
      else if (scene->mMetaData)
        scene->mMetaData->Get("UnitScaleFactor", unitScale);
      if (unitScale > 0)
        h << "unitscale\t" << unitScale << "\n";
      int upAxis = -1, upSign = 1;
      if (scene->mMetaData && scene->mMetaData->Get("UpAxis", upAxis))
      {
        scene->mMetaData->Get("UpAxisSign", upSign);
        h << "upaxis\t" << upAxis << "\t" << upSign << "\n";
      }
      // assbin keeps no orthographic width: send it alongside.
      for (unsigned i = 0; i < scene->mNumCameras; ++i)
        if (scene->mCameras[i]->mOrthographicWidth > 0)
          h << "ortho\t" << i << "\t" << scene->mCameras[i]->mOrthographicWidth << "\n";
      header = h.str();
      static Assimp::Exporter exporter; // lives past `importer`'s scene for the blob
      blob = exporter.ExportToBlob(scene, "assbin");
      if (!blob)
        error = std::string("could not pass the imported scene on (") + exporter.GetErrorString() + ")";
    }
  }
  catch (const std::bad_alloc&)
  {
    _exit(kChildMemory);
  }
  catch (const std::exception& e)
  {
    error = e.what();
  }
  if (!error.empty() || !blob)
  {
    for (char& c : error)
      if (c == '\n' || c == '\r')
        c = ' ';
    const std::string line = "ERR\t" + error + "\n";
    writeAll(fd, line.data(), line.size());
    _exit(kChildRefused);
  }
  const std::string head = "OK\n" + header + "size\t" + std::to_string(blob->size) + "\n\n";
  writeAll(fd, head.data(), head.size());
  writeAll(fd, blob->data, blob->size);
  ::close(fd);
  _exit(kChildOk);
}

std::string signalName(int sig)
{
  const char* d = strsignal(sig);
  return std::string("signal ") + std::to_string(sig) + (d ? std::string(", ") + d : std::string());
}

// The short name of the importer that read the file.
std::string formatKey(const std::string& description, const std::string& ext)
{
  const std::string d = lower(description);
  if (d.find("gltf2") != std::string::npos)
    return "glTF2";
  if (d.find("gltf") != std::string::npos)
    return "glTF";
  if (d.find("fbx") != std::string::npos)
    return "FBX";
  if (d.find("collada") != std::string::npos)
    return "Collada";
  if (d.find("wavefront") != std::string::npos)
    return "OBJ";
  if (d.find("3ds") != std::string::npos)
    return "3DS";
  if (!description.empty())
    return description.substr(0, description.find(' '));
  std::string e = ext;
  if (!e.empty() && e[0] == '.')
    e.erase(0, 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::toupper(c); });
  return e;
}

// The module's image `in` as 8-bit RGBA; closes it.
TextureImage toRGBA(const OIIOApi& oiio, void* in, const std::string& what)
{
  const OIIOInput closer{ oiio, in };
  OIIOSpec spec;
  oiio.spec(in, &spec);
  if (spec.width <= 0 || spec.height <= 0 || spec.width > kMaxImageDimension || spec.height > kMaxImageDimension ||
    spec.channels <= 0 || spec.channels > 64)
    throw LensError(what + ": " + std::to_string(spec.width) + " x " + std::to_string(spec.height) + " x " +
      std::to_string(spec.channels) + " is not a texture size lenssim accepts");
  checkMemory(double(spec.width) * spec.height * (spec.channels + 4), what);
  std::vector<unsigned char> raw(size_t(spec.width) * spec.height * spec.channels);
  std::string why;
  if (!oiio.read(in, true, raw.data(), &why))
    throw LensError(what + ": " + why);
  TextureImage t;
  t.width = spec.width;
  t.height = spec.height;
  t.rgba.resize(size_t(t.width) * t.height * 4);
  const int n = spec.channels;
  for (size_t i = 0, npx = size_t(t.width) * t.height; i < npx; ++i)
  {
    const unsigned char* s = &raw[i * n];
    unsigned char* d = &t.rgba[i * 4];
    if (n >= 3)
    {
      d[0] = s[0];
      d[1] = s[1];
      d[2] = s[2];
      d[3] = n >= 4 ? s[3] : 255;
    }
    else
    {
      d[0] = d[1] = d[2] = s[0];
      d[3] = n == 2 ? s[1] : 255;
    }
  }
  return t;
}

// Case-insensitive match of `name` among the entries of `dir`.
std::string findInsensitive(const fs::path& dir, const std::string& name)
{
  std::error_code ec;
  const std::string want = lower(name);
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (lower(it->path().filename().string()) == want)
      return it->path().filename().string();
  return {};
}

std::string percentDecoded(const std::string& s)
{
  std::string out;
  for (size_t i = 0; i < s.size(); ++i)
  {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
      std::isxdigit(static_cast<unsigned char>(s[i + 2])))
    {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    }
    else
      out += s[i];
  }
  return out;
}
} // namespace

bool modelExtensionSupported(const std::string& path)
{
  std::string ext = fs::path(path).extension().string();
  if (ext.empty())
    return false;
  Assimp::Importer importer;
  return importer.IsExtensionSupported(lower(ext));
}

std::string modelExtensionList()
{
  Assimp::Importer importer;
  std::string s;
  importer.GetExtensionList(s);
  return s;
}

std::string assimpVersion()
{
  return std::to_string(aiGetVersionMajor()) + "." + std::to_string(aiGetVersionMinor()) + "." +
    std::to_string(aiGetVersionPatch());
}

ImportedModel importModel(const std::string& path, const ModelImportLimits& limits)
{
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw LensError(path + ": no such file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe)
      throw LensError(path + ": cannot be opened for reading");
  }
  const std::string ext = lower(fs::path(path).extension().string());
  if (!modelExtensionSupported(path))
    throw LensError(path + ": no importer for '" + ext + "' files (assimp " + assimpVersion() + " reads " +
      modelExtensionList() + ")");
  const size_t budget = limits.maxMemoryBytes ? limits.maxMemoryBytes : memoryLimitBytes();
  const double timeLimit = limits.timeLimitS > 0 ? limits.timeLimitS : 120;
  const auto t0 = std::chrono::steady_clock::now();

  int fds[2];
  if (pipe(fds) != 0)
    throw LensError(path + ": cannot start the import (pipe: " + std::strerror(errno) + ")");
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0)
  {
    ::close(fds[0]);
    ::close(fds[1]);
    throw LensError(path + ": cannot start the import (fork: " + std::strerror(errno) + ")");
  }
  if (pid == 0)
  {
    ::close(fds[0]);
    childImport(path, budget, timeLimit, fds[1]);
  }
  ::close(fds[1]);
  // Read everything the child sends; the parent keeps its own deadline (a
  // little after the child's) in case the child cannot end itself.
  std::string data;
  bool killed = false;
  {
    char buf[1 << 16];
    for (;;)
    {
      const double left = timeLimit + 5 - std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (left <= 0)
      {
        kill(pid, SIGKILL);
        killed = true;
        break;
      }
      pollfd p{ fds[0], POLLIN, 0 };
      const int pr = poll(&p, 1, static_cast<int>(std::min(left, 1.0) * 1000) + 1);
      if (pr < 0 && errno == EINTR)
        continue;
      if (pr <= 0)
        continue;
      const ssize_t n = ::read(fds[0], buf, sizeof buf);
      if (n < 0 && errno == EINTR)
        continue;
      if (n <= 0)
        break;
      data.append(buf, static_cast<size_t>(n));
    }
  }
  ::close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
  {
  }
  const std::string limitsText = " (limits: " + std::to_string(budget >> 20) + " MB, --max-memory; " +
    std::to_string(static_cast<long>(timeLimit)) + " s, --import-timeout)";
  if (killed || (WIFEXITED(status) && WEXITSTATUS(status) == kChildTime))
    throw LensError(path + ": the import did not finish within " + std::to_string(static_cast<long>(timeLimit)) +
      " s and was stopped" + limitsText);
  if (WIFEXITED(status) && WEXITSTATUS(status) == kChildMemory)
    throw LensError(path + ": the import needed more memory than the limit and was stopped" + limitsText);
  if (WIFSIGNALED(status))
    throw LensError(path + ": assimp's importer crashed on this file (" + signalName(WTERMSIG(status)) +
      "; a damaged file, or one past the memory limit" + limitsText + ")");
  if (WIFEXITED(status) && WEXITSTATUS(status) == kChildRefused)
  {
    std::string msg = data.rfind("ERR\t", 0) == 0 ? data.substr(4) : std::string("no reason given");
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' '))
      msg.pop_back();
    throw LensError(path + ": assimp " + assimpVersion() + " cannot import it: " + msg);
  }
#ifdef LENSSIM_ASAN
  // AddressSanitizer ends a process whose allocation fails with a report
  // and exit code 1 (operator new reports even with allocator_may_return_null).
  if (WIFEXITED(status) && WEXITSTATUS(status) == 1)
    throw LensError(path + ": the import ran out of memory (AddressSanitizer stopped it)" + limitsText);
#endif
  if (!WIFEXITED(status) || WEXITSTATUS(status) != kChildOk || data.rfind("OK\n", 0) != 0)
    throw LensError(path + ": the import ended without a result (exit status " +
      std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : status) + ")");

  // Header lines up to an empty line, then the assbin blob.
  const size_t end = data.find("\n\n");
  if (end == std::string::npos)
    throw LensError(path + ": the import ended without a complete result");
  ImportedModel m;
  m.path = path;
  size_t blobSize = 0;
  double unitScale = 0;
  int upAxis = -1, upSign = 1;
  std::vector<std::pair<unsigned, float>> ortho;
  {
    std::istringstream h(data.substr(3, end - 3));
    std::string line;
    while (std::getline(h, line))
    {
      const size_t tab = line.find('\t');
      const std::string key = line.substr(0, tab), value = tab == std::string::npos ? "" : line.substr(tab + 1);
      if (key == "format")
        m.formatDescription = value;
      else if (key == "unitscale")
        unitScale = std::strtod(value.c_str(), nullptr);
      else if (key == "size")
        blobSize = std::strtoull(value.c_str(), nullptr, 10);
      else if (key == "upaxis")
        std::sscanf(value.c_str(), "%d\t%d", &upAxis, &upSign);
      else if (key == "ortho")
      {
        unsigned index = 0;
        float width = 0;
        if (std::sscanf(value.c_str(), "%u\t%f", &index, &width) == 2)
          ortho.emplace_back(index, width);
      }
    }
  }
  if (blobSize != data.size() - end - 2)
    throw LensError(path + ": the import's result arrived incomplete");
  m.importer = std::make_shared<Assimp::Importer>();
  m.scene = m.importer->ReadFileFromMemory(data.data() + end + 2, blobSize, 0, "assbin");
  if (!m.scene)
    throw LensError(path + ": the imported scene could not be taken over (" +
      std::string(m.importer->GetErrorString()) + ")");
  for (const auto& [index, width] : ortho)
    if (index < m.scene->mNumCameras)
      m.scene->mCameras[index]->mOrthographicWidth = width;
  m.format = formatKey(m.formatDescription, ext);
  if (m.formatDescription.empty())
  {
    const size_t idx = m.importer->GetImporterIndex(ext.c_str());
    if (const aiImporterDesc* d = idx != size_t(-1) ? m.importer->GetImporterInfo(idx) : nullptr)
      m.formatDescription = d->mName;
  }
  // Units and up axis as each format states them (Documentation/Application.md).
  m.upAxis = "y";
  if (m.format == "glTF2" || m.format == "glTF")
  {
    m.metresPerUnit = 1;
    m.unitsSource = "glTF: metres by the specification";
  }
  else if (m.format == "FBX")
  {
    // FBX: UnitScaleFactor is centimetres per file unit; assimp leaves the
    // geometry in file units (AI_CONFIG_FBX_CONVERT_TO_M off).
    if (unitScale > 0)
    {
      m.metresPerUnit = unitScale * 0.01;
      std::ostringstream s;
      s << "FBX UnitScaleFactor " << unitScale << " cm";
      m.unitsSource = s.str();
    }
    if (upAxis >= 0 && upAxis <= 2)
      m.upAxis = std::string(upSign < 0 ? "-" : "") + "xyz"[upAxis];
  }
  else if (m.format == "Collada")
  {
    // assimp scales the root node by <unit meter> and turns Z_UP into Y up.
    m.metresPerUnit = 1;
    m.unitsSource = "COLLADA <unit meter>, applied by assimp";
  }
  m.importSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return m;
}

TextureImage readTextureFile(const std::string& path)
{
  const OIIOApi& oiio = oiioModule(path + ": a texture");
  std::string why;
  void* in = oiio.open(path.c_str(), nullptr, 0, &why);
  if (!in)
    throw LensError(why.empty() ? std::string("not an image OpenImageIO reads") : why);
  return toRGBA(oiio, in, path);
}

TextureImage decodeTexture(const unsigned char* data, size_t size, const std::string& formatHint)
{
  std::string ext = lower(formatHint);
  // The bytes decide where they can: hints are often missing or wrong.
  if (size >= 8 && std::memcmp(data, "\x89PNG", 4) == 0)
    ext = "png";
  else if (size >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF)
    ext = "jpg";
  else if (size >= 2 && data[0] == 'B' && data[1] == 'M')
    ext = "bmp";
  if (ext.empty() || ext.size() > 8 || !std::all_of(ext.begin(), ext.end(), ::isalnum))
    throw LensError("an embedded texture of unknown format ('" + formatHint + "')");
  const OIIOApi& oiio = oiioModule("an embedded " + ext + " texture");
  const std::string name = "embedded." + ext;
  std::string why;
  if (void* in = oiio.open(name.c_str(), data, size, &why))
    return toRGBA(oiio, in, "embedded " + ext + " texture");
  // Readers without memory input: through a private temporary file.
  char tmpl[] = "/tmp/lenssim-texture-XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd < 0)
    throw LensError("an embedded " + ext + " texture could not be decoded");
  const std::string tmp = std::string(tmpl) + "." + ext;
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  ::close(fd);
  std::error_code ec;
  fs::remove(tmpl, ec);
  try
  {
    TextureImage t = readTextureFile(tmp);
    fs::remove(tmp, ec);
    return t;
  }
  catch (...)
  {
    fs::remove(tmp, ec);
    throw;
  }
}

std::string resolveTexturePath(const std::string& modelPath, const std::string& named, std::string* tried)
{
  std::string n = named;
  std::replace(n.begin(), n.end(), '\\', '/');
  if (n.rfind("file://", 0) == 0)
    n.erase(0, 7);
  std::error_code ec;
  const fs::path dir = fs::absolute(modelPath, ec).parent_path();
  // A Windows drive ("D:/projects/...") is absolute on the author's machine
  // and means nothing here: only the bare file name below can match.
  const bool drive = n.size() >= 2 && std::isalpha(static_cast<unsigned char>(n[0])) && n[1] == ':';
  const fs::path p(drive ? n.substr(2) : n);
  const fs::path first = drive ? dir / p.filename() : p.is_absolute() ? p : (dir / p).lexically_normal();
  if (tried)
    *tried = first.string();
  std::vector<fs::path> candidates{ first };
  const std::string decoded = percentDecoded(n);
  if (decoded != n && !drive)
    candidates.push_back(fs::path(decoded).is_absolute() ? fs::path(decoded) : (dir / decoded).lexically_normal());
  for (const fs::path& c : candidates)
  {
    if (fs::is_regular_file(c, ec))
      return c.string();
    // Component by component, case-insensitively (files made on Windows).
    fs::path at = c.root_path();
    bool ok = true;
    for (const fs::path& part : c.relative_path())
    {
      const std::string s = part.string();
      if (s.empty() || s == ".")
        continue;
      if (s == "..")
      {
        at = at.parent_path();
        continue;
      }
      if (fs::exists(at / part, ec))
      {
        at /= part;
        continue;
      }
      const std::string found = findInsensitive(at, s);
      if (found.empty())
      {
        ok = false;
        break;
      }
      at /= found;
    }
    if (ok && fs::is_regular_file(at, ec))
      return at.string();
  }
  // Last: the bare file name beside the model.
  const std::string base = fs::path(n).filename().string();
  if (!base.empty())
  {
    if (fs::is_regular_file(dir / base, ec))
      return (dir / base).string();
    const std::string found = findInsensitive(dir, base);
    if (!found.empty())
      return (dir / found).string();
  }
  return {};
}
} // namespace lenssim
