#include "LensManifest.h"

#include "AtomicFile.h"
#include "ImageFile.h"
#include "LensError.h"
#include "ZemaxPSF.h"

#include <cmath>
#include <algorithm>
#include <atomic>
#include <exception>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>

namespace lenssim
{
namespace fs = std::filesystem;

namespace
{
const std::set<std::string>& knownKeys()
{
  static const std::set<std::string> keys = { "format", "version", "name", "description",
    "horizontal_angles_deg", "vertical_angles_deg", "depth_axis", "depths", "psf_pitch_arcmin",
    "psf_extent_mm", "projection_distance_mm", "psfs", "wavelengths_nm", "pupil_mm", "provenance", "deviation" };
  return keys;
}

std::string lineColumn(const std::string& text, size_t byte)
{
  size_t line = 1, col = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i)
  {
    if (text[i] == '\n')
    {
      ++line;
      col = 1;
    }
    else
    {
      ++col;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

class FieldReader
{
public:
  // `prefix` names a nested object's fields ("deviation." + field).
  FieldReader(const Json& j, std::string label, std::string prefix = "")
    : mJ(j), mLabel(std::move(label)), mPrefix(std::move(prefix))
  {
  }

  [[noreturn]] void fail(const std::string& field, const std::string& what) const
  {
    throw LensError(mLabel + ": field '" + mPrefix + field + "': " + what);
  }

  double number(const std::string& field) const
  {
    const Json& v = require(field);
    if (!v.is_number() || !std::isfinite(v.get<double>()))
    {
      fail(field, std::string("expected a finite number, found ") + v.dump());
    }
    return v.get<double>();
  }

  const Json* find(const std::string& field) const
  {
    auto it = mJ.find(field);
    return it == mJ.end() ? nullptr : &*it;
  }

  const Json& require(const std::string& field) const
  {
    const Json* v = find(field);
    if (!v)
    {
      fail(field, "missing (required)");
    }
    return *v;
  }

  std::string string(const std::string& field) const
  {
    const Json& v = require(field);
    if (!v.is_string())
    {
      fail(field, std::string("expected a string, found ") + v.type_name());
    }
    return v.get<std::string>();
  }

  double positive(const std::string& field, const Json& v) const
  {
    if (!v.is_number())
    {
      fail(field, std::string("expected a number, found ") + v.type_name());
    }
    const double x = v.get<double>();
    if (!std::isfinite(x) || x <= 0.0)
    {
      fail(field, "expected a positive number, found " + v.dump());
    }
    return x;
  }

  std::vector<double> increasingAxis(const std::string& field) const
  {
    const Json& v = require(field);
    if (!v.is_array())
    {
      fail(field, std::string("expected an array of numbers, found ") + v.type_name());
    }
    if (v.empty())
    {
      fail(field, "expected at least one value, found an empty array");
    }
    if (v.size() > 100000)
    {
      fail(field, "declares " + std::to_string(v.size()) + " values; the limit is 100000");
    }
    std::vector<double> out;
    for (size_t i = 0; i < v.size(); ++i)
    {
      if (!v[i].is_number())
      {
        fail(field, "element " + std::to_string(i) + ": expected a number, found " + v[i].dump());
      }
      const double x = v[i].get<double>();
      if (!std::isfinite(x))
      {
        fail(field, "element " + std::to_string(i) + ": expected a finite number");
      }
      if (!out.empty() && !(x > out.back()))
      {
        std::ostringstream s;
        s.precision(17);
        s << "must be strictly increasing, but element " << i << " (" << x << ") follows "
          << out.back();
        fail(field, s.str());
      }
      out.push_back(x);
    }
    return out;
  }

private:
  const Json& mJ;
  std::string mLabel;
  std::string mPrefix;
};

// The deviation file's channel names: dx_610, dy_610, ... in the order of
// wavelengths_nm.
std::vector<std::string> deviationChannelNames(const DeviationMap& d)
{
  std::vector<std::string> names;
  for (double wl : d.wavelengthsNm)
  {
    std::ostringstream n;
    n << wl;
    names.push_back("dx_" + n.str());
    names.push_back("dy_" + n.str());
  }
  return names;
}

// Version 2's "deviation" object (Documentation/LensFormat.md).
DeviationMap parseDeviation(const Json& j, const std::string& label)
{
  FieldReader d(j, label, "deviation.");
  DeviationMap map;
  map.file = d.string("file");
  if (map.file.empty())
  {
    d.fail("file", "empty file name");
  }
  const std::string unit = d.string("unit");
  if (unit != "tangent")
  {
    d.fail("unit", "expected \"tangent\" (exit tangents minus eye tangents), found \"" + unit + "\"");
  }
  map.leverMm = d.positive("lever_mm", d.require("lever_mm"));
  map.fittingCrossYMm = d.number("fitting_cross_y_mm");
  for (const char* name : { "horizontal_angles_deg", "vertical_angles_deg" })
  {
    std::vector<double> axis = d.increasingAxis(name);
    if (axis.size() < 2)
    {
      d.fail(name, "expected at least 2 values (the map's Jacobian needs neighbours)");
    }
    if (axis.front() <= -90 || axis.back() >= 90)
    {
      d.fail(name, "angles must lie strictly between -90 and 90 degrees");
    }
    const double step = (axis.back() - axis.front()) / (axis.size() - 1);
    for (size_t i = 0; i < axis.size(); ++i)
    {
      if (std::abs(axis[i] - (axis.front() + step * i)) > 1e-6 * std::max(1.0, std::abs(step)) + 1e-9)
      {
        d.fail(name, "must be evenly spaced; element " + std::to_string(i) + " is off");
      }
    }
    (std::string(name)[0] == 'h' ? map.hAnglesDeg : map.vAnglesDeg) = std::move(axis);
  }
  const Json& wl = d.require("wavelengths_nm");
  if (!wl.is_array() || wl.empty() || wl.size() > 16)
  {
    d.fail("wavelengths_nm", "expected an array of 1 to 16 wavelengths");
  }
  for (size_t i = 0; i < wl.size(); ++i)
  {
    map.wavelengthsNm.push_back(d.positive("wavelengths_nm", wl[i]));
  }
  if (map.hAnglesDeg.size() * map.vAnglesDeg.size() > 4000000)
  {
    d.fail("horizontal_angles_deg", "the map declares more than 4,000,000 directions");
  }
  for (auto it = j.begin(); it != j.end(); ++it)
  {
    static const std::set<std::string> known = { "file", "unit", "lever_mm", "fitting_cross_y_mm",
      "horizontal_angles_deg", "vertical_angles_deg", "wavelengths_nm" };
    if (!known.count(it.key()))
    {
      d.fail(it.key(), "unknown in a deviation map");
    }
  }
  return map;
}

// A node's file must stay inside the model's folder: no absolute paths, no
// "..", and no symbolic link that leads out. canonFolder: the folder,
// weakly_canonical.
fs::path nodeFilePath(
  const fs::path& folder, const fs::path& canonFolder, const std::string& file, const std::string& where)
{
  fs::path rel(file);
  if (file.empty())
  {
    throw LensError(where + ": field 'file': empty file name");
  }
  if (rel.is_absolute() || rel.has_root_name() || rel.has_root_directory())
  {
    throw LensError(where + ": field 'file': '" + file +
      "' is absolute; PSF paths are relative to the manifest and may not leave its folder");
  }
  for (const auto& part : rel.lexically_normal())
  {
    if (part == "..")
    {
      throw LensError(where + ": field 'file': '" + file +
        "' leaves the model's folder; PSF paths may not contain '..'");
    }
  }
  fs::path full = folder / rel;
  // Only the part below the folder can lead out of it (the caller resolved
  // the folder itself once, canonFolder), and only through a symbolic link:
  // its components are looked at one by one, an lstat each, and a link is
  // resolved whole and must stay inside. (Both whole paths resolved for
  // every node, each a walk over every component from the root, had been a
  // quarter of loading the built-in progressive lens's 567 nodes.)
  std::error_code ec;
  fs::path at = canonFolder;
  for (const auto& part : rel.lexically_normal())
  {
    if (part.empty() || part == ".")
      continue;
    at /= part;
    if (!fs::is_symlink(at, ec))
      continue;
    at = fs::weakly_canonical(at, ec);
    auto f = at.begin();
    for (auto it = canonFolder.begin(); it != canonFolder.end(); ++it, ++f)
    {
      if (f == at.end() || *f != *it)
      {
        throw LensError(where + ": field 'file': '" + file +
          "' resolves (through a symbolic link) outside the model's folder");
      }
    }
  }
  return full;
}

std::string readWholeFile(const fs::path& path, const std::string& where, size_t maxBytes)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
  {
    throw LensError(where + ": cannot open '" + path.string() + "' for reading");
  }
  in.seekg(0, std::ios::end);
  const auto size = static_cast<size_t>(in.tellg());
  if (size > maxBytes)
  {
    throw LensError(where + ": '" + path.string() + "' is " + std::to_string(size) +
      " bytes; the limit is " + std::to_string(maxBytes));
  }
  in.seekg(0);
  std::string bytes(size, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  return bytes;
}

PSFImage readNodePSF(const fs::path& file, const std::string& where)
{
  // Zemax listings are text; everything else goes through OpenImageIO.
  std::error_code ec;
  if (!fs::exists(file, ec))
  {
    throw LensError(where + ": field 'file': '" + file.string() + "' not found");
  }
  {
    std::ifstream probe(file, std::ios::binary);
    if (!probe)
    {
      throw LensError(where + ": field 'file': cannot open '" + file.string() + "'");
    }
    std::string head(2048, '\0');
    probe.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(probe.gcount()));
    if (looksLikeZemaxListing(head))
    {
      return parseZemaxListing(readWholeFile(file, where, size_t(1) << 30), where + " '" + file.string() + "'");
    }
  }
  ImageFileInfo info;
  PlanarImage img;
  try
  {
    img = readImageFile(file.string(), &info);
  }
  catch (const LensError& e)
  {
    throw LensError(where + ": field 'file': " + e.what());
  }
  if (img.channels != 1 && img.channels != 3)
  {
    throw LensError(where + ": field 'file': '" + file.string() + "' has " +
      std::to_string(img.channels) + " channels; a PSF has 1 (every colour) or 3 (R, G, B)");
  }
  return PSFImage(std::move(img));
}
} // namespace

std::string manifestPathFor(const std::string& path)
{
  std::error_code ec;
  if (fs::is_directory(path, ec))
  {
    return (fs::path(path) / "lens.json").string();
  }
  return path;
}

LensModel parseLensManifest(const std::string& text, const std::string& label,
  std::vector<std::string>* warnings)
{
  Json j;
  try
  {
    j = Json::parse(text);
  }
  catch (const nlohmann::json::parse_error& e)
  {
    throw LensError(label + ": not valid JSON at " + lineColumn(text, e.byte ? e.byte - 1 : 0) +
      " (" + e.what() + ")");
  }
  catch (const nlohmann::json::exception& e)
  {
    // Valid syntax the parser still refuses, such as a number beyond the
    // range of a double (found by FuzzManifest).
    throw LensError(label + ": not usable JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object())
  {
    throw LensError(label + ": expected a JSON object at the top level, found " + j.type_name());
  }
  FieldReader f(j, label);

  const std::string format = f.string("format");
  if (format != kLensFormatName)
  {
    f.fail("format", "expected \"" + std::string(kLensFormatName) + "\", found \"" + format + "\"");
  }
  const Json& version = f.require("version");
  if (!version.is_number_integer())
  {
    f.fail("version", std::string("expected an integer, found ") + version.dump());
  }
  const long long versionNumber = version.get<long long>();
  if (versionNumber < 1 || versionNumber > kLensFormatVersion)
  {
    f.fail("version", "unsupported version " + version.dump() + " (this build of lenssim reads versions 1 to " +
      std::to_string(kLensFormatVersion) + ")");
  }

  LensModel m;
  m.name = f.string("name");
  if (f.find("description"))
  {
    m.description = f.string("description");
  }
  m.hAnglesDeg = f.increasingAxis("horizontal_angles_deg");
  m.vAnglesDeg = f.increasingAxis("vertical_angles_deg");
  for (const char* axis : { "horizontal_angles_deg", "vertical_angles_deg" })
  {
    const auto& a = std::string(axis) == "horizontal_angles_deg" ? m.hAnglesDeg : m.vAnglesDeg;
    if (a.front() <= -90.0 || a.back() >= 90.0)
    {
      f.fail(axis, "angles must lie strictly between -90 and 90 degrees");
    }
  }
  const std::string depthAxis = f.string("depth_axis");
  if (depthAxis == "distance_m")
  {
    m.depthAxis = DepthAxis::DistanceM;
  }
  else if (depthAxis == "vergence_D")
  {
    m.depthAxis = DepthAxis::VergenceD;
  }
  else
  {
    f.fail("depth_axis", "expected \"distance_m\" or \"vergence_D\", found \"" + depthAxis + "\"");
  }
  m.depths = f.increasingAxis("depths");
  if (m.depthAxis == DepthAxis::DistanceM && m.depths.front() <= 0.0)
  {
    f.fail("depths", "distances (depth_axis \"distance_m\") must be positive metres");
  }
  if (m.depthAxis == DepthAxis::VergenceD && m.depths.front() < 0.0)
  {
    f.fail("depths", "vergences (depth_axis \"vergence_D\") must be >= 0 diopters (0 = infinity)");
  }

  if (const Json* v = f.find("psf_pitch_arcmin"))
  {
    m.psfPitchArcmin = f.positive("psf_pitch_arcmin", *v);
  }
  if (const Json* v = f.find("psf_extent_mm"))
  {
    m.psfExtentMm = f.positive("psf_extent_mm", *v);
  }
  if (const Json* v = f.find("projection_distance_mm"))
  {
    m.projectionDistanceMm = f.positive("projection_distance_mm", *v);
  }
  if (m.psfPitchArcmin && (m.psfExtentMm || m.projectionDistanceMm))
  {
    f.fail("psf_pitch_arcmin", "give either psf_pitch_arcmin or psf_extent_mm with "
                               "projection_distance_mm, not both");
  }
  if (m.psfExtentMm && !m.projectionDistanceMm)
  {
    f.fail("projection_distance_mm", "missing; psf_extent_mm needs the projection distance");
  }
  if (!m.psfPitchArcmin && !m.projectionDistanceMm)
  {
    f.fail("psf_pitch_arcmin", "missing; give psf_pitch_arcmin, or psf_extent_mm with "
                               "projection_distance_mm");
  }

  if (const Json* v = f.find("wavelengths_nm"))
  {
    if (!v->is_array() || v->empty())
    {
      f.fail("wavelengths_nm", "expected a non-empty array of wavelengths in nm");
    }
    std::vector<double> wl;
    for (const auto& x : *v)
    {
      wl.push_back(f.positive("wavelengths_nm", x));
    }
    m.wavelengthsNm = wl;
  }
  if (const Json* v = f.find("pupil_mm"))
  {
    m.pupilMm = f.positive("pupil_mm", *v);
  }
  if (const Json* v = f.find("provenance"))
  {
    if (!v->is_object())
    {
      f.fail("provenance", std::string("expected a JSON object, found ") + v->type_name());
    }
    m.provenance = *v;
  }

  const size_t nodes = m.nodeCount();
  if (nodes > kMaxNodes)
  {
    f.fail("psfs", "the axes declare " + std::to_string(nodes) + " nodes; the limit is " +
      std::to_string(kMaxNodes));
  }
  const Json& psfs = f.require("psfs");
  if (!psfs.is_array())
  {
    f.fail("psfs", std::string("expected an array of nodes, found ") + psfs.type_name());
  }
  m.files.assign(nodes, std::string());
  m.nodeExtentMm.assign(nodes, 0.0);
  const size_t dims[3] = { m.nh(), m.nv(), m.nd() };
  const char* keys[3] = { "h", "v", "d" };
  for (size_t i = 0; i < psfs.size(); ++i)
  {
    const Json& e = psfs[i];
    const std::string at = "psfs[" + std::to_string(i) + "]";
    if (!e.is_object())
    {
      f.fail(at, std::string("expected an object {h, v, d, file}, found ") + e.type_name());
    }
    size_t idx[3];
    for (int k = 0; k < 3; ++k)
    {
      auto it = e.find(keys[k]);
      if (it == e.end())
      {
        f.fail(at + "." + keys[k], "missing (required)");
      }
      if (!it->is_number_integer() || it->get<long long>() < 0 ||
        it->get<long long>() >= static_cast<long long>(dims[k]))
      {
        f.fail(at + "." + keys[k], "expected an integer index from 0 to " + std::to_string(dims[k] - 1) +
          ", found " + it->dump());
      }
      idx[k] = it->get<size_t>();
    }
    auto file = e.find("file");
    if (file == e.end() || !file->is_string())
    {
      f.fail(at + ".file", "missing or not a string");
    }
    const size_t node = m.nodeIndex(idx[0], idx[1], idx[2]);
    if (!m.files[node].empty())
    {
      f.fail(at, "duplicate node h=" + std::to_string(idx[0]) + " v=" + std::to_string(idx[1]) +
        " d=" + std::to_string(idx[2]) + " (already given as '" + m.files[node] + "')");
    }
    if (file->get<std::string>().empty())
    {
      f.fail(at + ".file", "empty file name");
    }
    m.files[node] = file->get<std::string>();
    auto extent = e.find("psf_extent_mm");
    if (extent != e.end())
    {
      if (!m.projectionDistanceMm)
      {
        f.fail(at + ".psf_extent_mm", "needs projection_distance_mm at the top level");
      }
      m.nodeExtentMm[node] = f.positive(at + ".psf_extent_mm", *extent);
    }
  }
  for (size_t node = 0; node < nodes; ++node)
  {
    if (m.files[node].empty())
    {
      size_t h, v, d;
      m.nodeCoords(node, h, v, d);
      f.fail("psfs", "no PSF for node h=" + std::to_string(h) + " v=" + std::to_string(v) +
        " d=" + std::to_string(d) + "; every grid node needs exactly one");
    }
  }

  std::string unknown;
  Json extra = Json::object();
  for (auto it = j.begin(); it != j.end(); ++it)
  {
    if (!knownKeys().count(it.key()))
    {
      extra[it.key()] = it.value();
      unknown += (unknown.empty() ? "" : ", ") + ("'" + it.key() + "'");
    }
  }
  m.unknownKeys = extra;
  if (const Json* dv = f.find("deviation"))
  {
    if (versionNumber < 2)
    {
      f.fail("deviation", "a deviation map needs version 2 (this manifest says version 1)");
    }
    if (!dv->is_object())
    {
      f.fail("deviation", std::string("expected an object, found ") + dv->type_name());
    }
    m.deviation = parseDeviation(*dv, label);
  }
  else if (versionNumber == 2)
  {
    f.fail("deviation", "missing (required in version 2; a model without one is version 1)");
  }
  if (!unknown.empty() && warnings)
  {
    warnings->push_back(label + ": unknown keys " + unknown +
      " (not used by this version; kept and written back on save)");
  }
  return m;
}

LensModel loadLensModel(const std::string& path, std::vector<std::string>* warnings)
{
  const std::string manifest = manifestPathFor(path);
  std::error_code ec;
  if (!fs::exists(manifest, ec))
  {
    throw LensError(manifest + ": lens manifest not found (LENS is builtin:NAME, a lens.json, or "
                               "the folder that holds one)");
  }
  const std::string text = readWholeFile(manifest, manifest, 64u << 20);
  LensModel m = parseLensManifest(text, manifest, warnings);
  const fs::path folder = fs::path(manifest).parent_path().empty() ? fs::path(".") : fs::path(manifest).parent_path();

  const fs::path canonFolder = fs::weakly_canonical(folder, ec);
  const size_t n = m.nodeCount();
  m.psfs.resize(n);
  auto loadNode = [&](size_t node) {
    const std::string where = manifest + ": " + m.describeNode(node);
    const fs::path file = nodeFilePath(folder, canonFolder, m.files[node], where);
    PSFImage psf = readNodePSF(file, where);
    checkAndNormalisePSF(psf, where);
    if (m.nodeExtentMm[node] > 0.0)
    {
      psf.spacingMm = m.nodeExtentMm[node] / psf.width;
    }
    if (!m.psfPitchArcmin && !m.psfExtentMm && !psf.spacingMm)
    {
      throw LensError(where + ": field 'psf_extent_mm': missing; the model gives no pitch and this "
                              "file states no sample spacing");
    }
    m.psfs[node] = std::move(psf);
  };
  // The nodes' files on every core (at most four threads): one after the
  // other, the 567 small files of the built-in progressive lens were most of
  // its loading. Nodes are taken in order and the first failing node (in
  // that order) is the one reported, as a loop would: a thread stops at a
  // node past one that failed.
  std::atomic<size_t> next{ 0 }, firstFailed{ n };
  std::vector<std::exception_ptr> failure(n);
  auto work = [&] {
    for (size_t node; (node = next++) < n && node < firstFailed;)
    {
      try
      {
        loadNode(node);
      }
      catch (...)
      {
        failure[node] = std::current_exception();
        for (size_t seen = firstFailed; node < seen && !firstFailed.compare_exchange_weak(seen, node);)
        {
        }
      }
    }
  };
  const unsigned threads = n < 16 ? 1u : std::clamp(std::thread::hardware_concurrency(), 1u, 4u);
  std::vector<std::thread> helpers;
  for (unsigned k = 1; k < threads; ++k)
  {
    try
    {
      helpers.emplace_back(work);
    }
    catch (const std::system_error&)
    {
      break; // no thread to be had: fewer do the work
    }
  }
  work();
  for (auto& t : helpers)
    t.join();
  if (firstFailed < n)
    std::rethrow_exception(failure[firstFailed]);
  if (m.deviation)
  {
    DeviationMap& d = *m.deviation;
    const std::string where = manifest + ": deviation map (" + d.file + ")";
    const fs::path file = nodeFilePath(folder, canonFolder, d.file, where);
    ImageFileInfo info;
    try
    {
      d.data = readImageFile(file.string(), &info);
    }
    catch (const LensError& e)
    {
      throw LensError(where + ": " + e.what());
    }
    // OpenEXR keeps channels sorted by name; put them back in the order of
    // `wavelengths_nm` by their names (dx_610, dy_610, ...) when they have them.
    const std::vector<std::string> wanted = deviationChannelNames(d);
    if (info.channelNames.size() == wanted.size() && d.data.channels == static_cast<int>(wanted.size()))
    {
      PlanarImage ordered(d.data.width, d.data.height, d.data.channels);
      bool all = true;
      for (size_t c = 0; c < wanted.size() && all; ++c)
      {
        auto it = std::find(info.channelNames.begin(), info.channelNames.end(), wanted[c]);
        all = it != info.channelNames.end();
        if (all)
          std::copy(d.data.channel(static_cast<int>(it - info.channelNames.begin())),
            d.data.channel(static_cast<int>(it - info.channelNames.begin())) + d.data.planeSize(),
            ordered.channel(static_cast<int>(c)));
      }
      if (all)
        d.data = std::move(ordered);
    }
    if (d.data.width != static_cast<int>(d.hAnglesDeg.size()) || d.data.height != static_cast<int>(d.vAnglesDeg.size()))
    {
      throw LensError(where + ": the image is " + std::to_string(d.data.width) + " x " + std::to_string(d.data.height) +
        "; fields 'deviation.horizontal_angles_deg' and 'vertical_angles_deg' declare " +
        std::to_string(d.hAnglesDeg.size()) + " x " + std::to_string(d.vAnglesDeg.size()));
    }
    if (d.data.channels != static_cast<int>(2 * d.channels()))
    {
      throw LensError(where + ": the image has " + std::to_string(d.data.channels) + " channels; field "
        "'deviation.wavelengths_nm' needs 2 per wavelength (dx, dy): " + std::to_string(2 * d.channels()));
    }
    for (size_t i = 0; i < d.data.data.size(); ++i)
    {
      if (!std::isfinite(d.data.data[i]) || std::abs(d.data.data[i]) > 10)
      {
        const size_t plane = d.data.planeSize();
        throw LensError(where + ": sample at row " + std::to_string((i % plane) / d.data.width) + ", column " +
          std::to_string(i % d.data.width) + ", channel " + std::to_string(i / plane) +
          " is not a finite deviation of at most 10 (tangent units)");
      }
    }
  }
  return m;
}

Json lensManifestJson(const LensModel& m)
{
  Json j = Json::object();
  j["format"] = kLensFormatName;
  j["version"] = m.deviation ? 2 : 1;
  j["name"] = m.name;
  if (!m.description.empty())
  {
    j["description"] = m.description;
  }
  j["horizontal_angles_deg"] = m.hAnglesDeg;
  j["vertical_angles_deg"] = m.vAnglesDeg;
  j["depth_axis"] = depthAxisName(m.depthAxis);
  j["depths"] = m.depths;
  if (m.psfPitchArcmin)
  {
    j["psf_pitch_arcmin"] = *m.psfPitchArcmin;
  }
  if (m.psfExtentMm)
  {
    j["psf_extent_mm"] = *m.psfExtentMm;
  }
  if (m.projectionDistanceMm)
  {
    j["projection_distance_mm"] = *m.projectionDistanceMm;
  }
  if (m.wavelengthsNm)
  {
    j["wavelengths_nm"] = *m.wavelengthsNm;
  }
  if (m.pupilMm)
  {
    j["pupil_mm"] = *m.pupilMm;
  }
  if (!m.provenance.is_null())
  {
    j["provenance"] = m.provenance;
  }
  Json nodes = Json::array();
  for (size_t node = 0; node < m.nodeCount(); ++node)
  {
    size_t h, v, d;
    m.nodeCoords(node, h, v, d);
    Json e = Json::object();
    e["h"] = h;
    e["v"] = v;
    e["d"] = d;
    e["file"] = "psf_h" + std::to_string(h) + "_v" + std::to_string(v) + "_d" + std::to_string(d) + ".exr";
    if (!m.psfPitchArcmin && node < m.psfs.size() && m.psfs[node].spacingMm)
    {
      e["psf_extent_mm"] = *m.psfs[node].spacingMm * m.psfs[node].width;
    }
    nodes.push_back(e);
  }
  j["psfs"] = nodes;
  if (m.deviation)
  {
    const DeviationMap& d = *m.deviation;
    Json dv = Json::object();
    dv["file"] = "deviation.exr"; // what saveLensModel writes, whatever the loaded name

    dv["unit"] = "tangent";
    dv["lever_mm"] = d.leverMm;
    dv["fitting_cross_y_mm"] = d.fittingCrossYMm;
    dv["horizontal_angles_deg"] = d.hAnglesDeg;
    dv["vertical_angles_deg"] = d.vAnglesDeg;
    dv["wavelengths_nm"] = d.wavelengthsNm;
    j["deviation"] = dv;
  }
  if (m.unknownKeys.is_object())
  {
    for (auto it = m.unknownKeys.begin(); it != m.unknownKeys.end(); ++it)
    {
      j[it.key()] = it.value();
    }
  }
  return j;
}

void saveLensModel(const LensModel& m, const std::string& dir)
{
  if (m.psfs.size() != m.nodeCount())
  {
    throw LensError(dir + ": the model has " + std::to_string(m.psfs.size()) + " PSFs for " +
      std::to_string(m.nodeCount()) + " grid nodes");
  }
  const std::string staged = stagingFolderFor(dir);
  std::error_code ec;
  fs::create_directories(staged, ec);
  if (ec)
  {
    throw LensError(dir + ": cannot create the output folder (" + ec.message() + ")");
  }
  try
  {
    const Json j = lensManifestJson(m);
    for (size_t node = 0; node < m.nodeCount(); ++node)
    {
      const PSFImage& psf = m.psfs[node];
      const std::vector<std::string> names =
        psf.channels == 3 ? std::vector<std::string>{ "R", "G", "B" } : std::vector<std::string>{ "Y" };
      writeImageFile((fs::path(staged) / j["psfs"][node]["file"].get<std::string>()).string(), psf, names,
        { { "lenssim:node", m.describeNode(node) } });
    }
    if (m.deviation)
    {
      const DeviationMap& d = *m.deviation;
      writeImageFile((fs::path(staged) / "deviation.exr").string(), d.data, deviationChannelNames(d),
        { { "lenssim:deviation", "exit tangents minus eye tangents" } });
    }
    {
      std::ofstream out(fs::path(staged) / "lens.json");
      out << j.dump(2) << "\n";
      if (!out)
      {
        throw LensError(dir + "/lens.json: writing failed");
      }
    }
    replaceFolder(staged, dir);
  }
  catch (...)
  {
    fs::remove_all(staged, ec);
    throw;
  }
}

} // namespace lenssim
