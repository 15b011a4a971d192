#include "LensGenerator.h"

#include "Distortion.h"

#include "LensError.h"
#include "LensSimVersion.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <sstream>

namespace lenssim
{
namespace
{
constexpr double kArcmin = M_PI / (180.0 * 60.0);

std::vector<double> range(double a, double b, double step)
{
  std::vector<double> v;
  const int n = static_cast<int>(std::floor((b - a) / step + 1e-9));
  for (int i = 0; i <= n; ++i)
    v.push_back(a + i * step);
  return v;
}

struct PresetDefaults
{
  std::vector<double> h, v, depths;
  DepthAxis axis;
  int psfSize; // 0 = smallest that holds the blur
};

PresetDefaults presetDefaults(const LensGeneratorOptions& o)
{
  switch (o.preset)
  {
    case LensPreset::Paper:
      return { { -20, 0, 20 }, { -20, 0, 20 }, { o.paperNearM, o.paperFarM }, DepthAxis::DistanceM, 80 };
    case LensPreset::Eye:
      return { { 0 }, { 0 }, range(0, 3, 0.5), DepthAxis::VergenceD, 0 };
    default:
      return { range(-30, 30, 7.5), range(-35, 25, 7.5), range(0, 3, 0.5), DepthAxis::VergenceD, 0 };
  }
}

double objectVergence(DepthAxis axis, double depth)
{
  return axis == DepthAxis::VergenceD ? depth : 1.0 / depth;
}

SphereCylinder toWearer(SphereCylinder rx)
{
  rx.axisDeg = taboToWearerAxis(rx.axisDeg);
  return rx;
}

// The lens's distance prescription as entered (TABO): --lens-rx, else the
// eye's refraction (a corrected wearer).
SphereCylinder lensPrescription(const LensGeneratorOptions& o)
{
  return o.lensRx ? *o.lensRx : o.eyeRx;
}

} // namespace

const char* lensPresetName(LensPreset p)
{
  switch (p)
  {
    case LensPreset::Paper:
      return "paper";
    case LensPreset::SingleVision:
      return "single-vision";
    case LensPreset::Progressive:
      return "progressive";
    case LensPreset::Eye:
      return "eye";
    case LensPreset::PowerMap:
      return "power-map";
  }
  return "?";
}

LensPreset parseLensPreset(const std::string& name)
{
  for (LensPreset p : { LensPreset::Paper, LensPreset::SingleVision, LensPreset::Progressive, LensPreset::Eye,
         LensPreset::PowerMap })
    if (name == lensPresetName(p))
      return p;
  throw LensError("unknown lens preset '" + name + "' (expected paper, single-vision, progressive, eye)");
}

std::unique_ptr<LensDesign> makeDesign(const LensGeneratorOptions& o)
{
  const double lever = o.vertexMm + o.rotationCentreMm;
  switch (o.preset)
  {
    case LensPreset::SingleVision:
    {
      SingleVisionParams p;
      p.extra = toWearer(o.singleVision);
      p.prescriptionSphere = lensPrescription(o).sphere + lensPrescription(o).cylinder / 2;
      p.index = o.index;
      p.baseCurveD = o.baseCurveD;
      p.leverMm = lever;
      return makeSingleVision(p);
    }
    case LensPreset::Progressive:
    {
      ProgressiveParams p;
      p.addD = o.addD;
      p.corridorMm = o.corridorMm;
      p.insetMm = o.insetMm;
      p.style = o.design;
      p.rightEye = o.rightEye;
      p.leverMm = lever;
      return std::make_unique<ProgressiveDesign>(p);
    }
    case LensPreset::PowerMap:
      return std::make_unique<PowerMapDesign>(o.powerMapPath, lever, 4.0);
    default:
      return makeNoLens();
  }
}

NodeOptics nodeOptics(const LensGeneratorOptions& o, const LensDesign& design, double hDeg, double vDeg,
  double V)
{
  NodeOptics n;
  const double tx = std::tan(hDeg * M_PI / 180), ty = std::tan(vDeg * M_PI / 180);
  const SphereCylinder lensRx = toWearer(lensPrescription(o));
  // A lens prescription that differs from the eye's refraction leaves the
  // difference as a focus error (more plus than needed = myopic blur).
  const glm::dmat2 mismatch = powerMatrix(lensRx) - powerMatrix(toWearer(o.eyeRx));
  n.zonePower = design.zonePower(tx, ty) + mismatch;
  n.covered = design.covers(tx, ty);
  const double s = (o.vertexMm + o.rotationCentreMm) * 1e-3;
  auto demand = [s](double v) { return v / (1 - v * s); }; // 1 / (d - s) with v = 1 / d
  double A;
  if (o.fixationM)
  {
    const glm::dmat2 centre = design.zonePower(0, 0) + mismatch;
    A = demand(1.0 / *o.fixationM) - sphericalEquivalent(centre);
  }
  else
  {
    A = demand(V) - sphericalEquivalent(n.zonePower);
  }
  n.accommodationD = std::clamp(A, 0.0, o.accommodationD);
  n.focusError = n.zonePower + glm::dmat2(n.accommodationD - demand(V));
  return n;
}

LensModel generateLens(const LensGeneratorOptions& o, std::vector<std::string>* warnings,
  const std::function<void(size_t, size_t)>& progress, const LensDesign* given)
{
  if (!(o.pupilMm > 0.5 && o.pupilMm <= 10))
    throw LensError("--pupil-mm " + messageNumber(o.pupilMm) + ": expected 0.5 to 10 mm");
  if (!(o.pitchArcmin > 0.01 && o.pitchArcmin <= 60))
    throw LensError("--pitch-arcmin " + messageNumber(o.pitchArcmin) + ": expected 0.01 to 60 arcmin");
  if (o.psfSize < 0 || o.psfSize > 1024)
    throw LensError("--psf-size " + std::to_string(o.psfSize) + ": expected 1 to 1024 samples");
  if (o.wavelengthsNm.size() != 1 && o.wavelengthsNm.size() != 3)
    throw LensError("wavelengths: one, or three (R, G, B)");
  for (double wl : o.wavelengthsNm)
    if (!(wl >= 380 && wl <= 780))
      throw LensError("--wavelength-nm " + messageNumber(wl) + ": expected 380 to 780 nm");
  if (!(o.accommodationD >= 0 && o.accommodationD <= 20))
    throw LensError("--accommodation-D " + messageNumber(o.accommodationD) + ": expected 0 to 20 D");
  if (o.fixationM && !(*o.fixationM > (o.vertexMm + o.rotationCentreMm) * 1e-3))
    throw LensError("--focus fixed:" + messageNumber(*o.fixationM) + ": the fixation point must lie beyond the lens");
  if (!(o.vertexMm >= 0 && o.vertexMm <= 40) || !(o.rotationCentreMm >= 0 && o.rotationCentreMm <= 25))
    throw LensError("--vertex-mm expects 0 to 40 mm, --rotation-centre-mm 0 to 25 mm");

  const PresetDefaults def = presetDefaults(o);
  LensModel m;
  m.name = std::string(lensPresetName(o.preset));
  m.hAnglesDeg = o.hAnglesDeg.empty() ? def.h : o.hAnglesDeg;
  m.vAnglesDeg = o.vAnglesDeg.empty() ? def.v : o.vAnglesDeg;
  m.depthAxis = o.depthAxis.value_or(def.axis);
  m.depths = o.depths.empty() ? def.depths : o.depths;
  std::sort(m.depths.begin(), m.depths.end());
  for (auto* axis : { &m.hAnglesDeg, &m.vAnglesDeg, &m.depths })
  {
    for (size_t i = 1; i < axis->size(); ++i)
      if (!((*axis)[i] > (*axis)[i - 1]))
        throw LensError("grid axes must be strictly increasing");
  }
  for (double a : m.hAnglesDeg)
    if (!(std::abs(a) < 89))
      throw LensError("--h-angles: angles must lie within +-89 degrees");
  for (double a : m.vAnglesDeg)
    if (!(std::abs(a) < 89))
      throw LensError("--v-angles: angles must lie within +-89 degrees");
  for (double d : m.depths)
    if (m.depthAxis == DepthAxis::DistanceM ? !(d > 0) : !(d >= 0))
      throw LensError("--depths: distances must be positive metres, vergences >= 0 D");
  if (m.nodeCount() > 20000)
    throw LensError("the grid has " + std::to_string(m.nodeCount()) + " nodes; the generator's limit is 20000");
  m.psfPitchArcmin = o.pitchArcmin;
  m.wavelengthsNm = o.wavelengthsNm;
  m.pupilMm = o.pupilMm;

  std::unique_ptr<LensDesign> made = given ? nullptr : makeDesign(o);
  const LensDesign* design = given ? given : made.get();
  ZernikeCoefficients zw;
  for (const auto& [j, c] : o.zernikeExaminerUm)
    zw[j] = c * examinerToWearerSign(j);
  const double pitch = o.pitchArcmin * kArcmin;

  // Per node and channel: the wavefront, or none for a perfect-vision delta.
  struct Job
  {
    std::vector<Wavefront> waves; // empty = delta
    double blur = 0;              // rad, the largest over channels
  };
  // The whole lens's power matrix, for its chromatic aberration per wavelength.
  const glm::dmat2 lensPower = powerMatrix(toWearer(lensPrescription(o)));
  std::vector<Job> jobs(m.nodeCount());
  std::vector<std::string> uncovered;
  for (size_t node = 0; node < m.nodeCount(); ++node)
  {
    size_t h, v, d;
    m.nodeCoords(node, h, v, d);
    Job& job = jobs[node];
    glm::dmat2 E(0.0), zone(0.0);
    if (o.preset == LensPreset::Paper)
    {
      if (d + 1 < m.nd() && m.depths[d] < o.paperFarM)
        continue; // the near plane: perfect vision
      E = glm::dmat2(o.paperErrorD);
    }
    else
    {
      const NodeOptics n = nodeOptics(o, *design, m.hAnglesDeg[h], m.vAnglesDeg[v],
        objectVergence(m.depthAxis, m.depths[d]));
      E = n.focusError;
      zone = n.zonePower;
      if (!n.covered && d == 0)
        uncovered.push_back("(" + messageNumber(m.hAnglesDeg[h]) + ", " + messageNumber(m.vAnglesDeg[v]) + ")");
    }
    for (double wl : o.wavelengthsNm)
    {
      Wavefront w;
      w.pupilDiameterMm = o.pupilMm;
      w.focusError = E + glm::dmat2(o.preset == LensPreset::Paper ? 0.0 : chromaticFocusShift(wl));
      // The lens's own longitudinal chromatic aberration: its power (the
      // prescription and the zone) scales with the material's dispersion.
      if (hasSpectacleLens(o.preset))
        w.focusError += (dispersionScale(o.index, o.abbe, wl) - 1) *
          (lensPower + zone);
      w.zernikeUm = zw;
      job.blur = std::max(job.blur, geometricBlurDiameterRad(w));
      job.waves.push_back(w);
    }
  }
  if (!uncovered.empty() && warnings)
  {
    std::string list;
    for (size_t i = 0; i < uncovered.size(); ++i)
      list += (i ? ", " : "") + uncovered[i];
    warnings->push_back("power map " + o.powerMapPath + ": gaze directions (h, v deg) outside the measured area, "
      "given the nearest measured power: " + list);
  }

  // The window must hold the blur plus the diffraction spread on both sides.
  const double lambdaMax = *std::max_element(o.wavelengthsNm.begin(), o.wavelengthsNm.end()) * 1e-9;
  const double margin = 2 * 2.44 * lambdaMax / (o.pupilMm * 1e-3) + 4 * pitch;
  auto needed = [&](const Job& j) { return static_cast<int>(std::ceil((j.blur + margin) / pitch)); };
  int size = o.psfSize ? o.psfSize : def.psfSize;
  if (size == 0)
  {
    for (const Job& j : jobs)
      if (!j.waves.empty())
        size = std::max(size, needed(j));
    size = std::max(size, 9) | 1; // odd, so that deltas and centres sit on samples
  }
  for (size_t node = 0; node < jobs.size(); ++node)
  {
    if (jobs[node].waves.empty() || needed(jobs[node]) <= size)
      continue;
    const double pitchNeeded = (jobs[node].blur + 2 * 2.44 * lambdaMax / (o.pupilMm * 1e-3)) / (size - 4) / kArcmin;
    throw LensError(m.describeNode(node) + ": its blur (" + messageNumber(jobs[node].blur / kArcmin) +
      " arcmin across) does not fit a " + std::to_string(size) + "-sample PSF at " + messageNumber(o.pitchArcmin) +
      " arcmin; use --psf-size " + std::to_string(needed(jobs[node])) + " or more, or --pitch-arcmin " +
      messageNumber(std::ceil(pitchNeeded * 100) / 100) + " or more");
  }

  m.psfs.resize(m.nodeCount());
  m.files.resize(m.nodeCount());
  m.nodeExtentMm.assign(m.nodeCount(), 0.0);
  std::atomic<size_t> done{ 0 };
  std::mutex progressMutex;
  std::unique_ptr<tbb::global_control> limit;
  if (o.threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, o.threads);
  std::exception_ptr failure;
  std::mutex failureMutex;
  tbb::parallel_for(size_t(0), m.nodeCount(), [&](size_t node) {
    try
    {
      const Job& job = jobs[node];
      if (job.waves.empty())
      {
        PSFImage delta(1, 1, 1);
        delta.data[0] = 1.0f;
        m.psfs[node] = delta;
      }
      else
      {
        PSFImage psf(size, size, static_cast<int>(job.waves.size()));
        for (size_t c = 0; c < job.waves.size(); ++c)
        {
          PlanarImage one = computePSF(job.waves[c], o.wavelengthsNm[c], { pitch, size, size }, o.model);
          std::copy(one.data.begin(), one.data.end(), psf.channel(static_cast<int>(c)));
        }
        m.psfs[node] = std::move(psf);
      }
    }
    catch (...)
    {
      std::lock_guard<std::mutex> lock(failureMutex);
      if (!failure)
        failure = std::current_exception();
    }
    const size_t k = ++done;
    if (progress)
    {
      std::lock_guard<std::mutex> lock(progressMutex);
      progress(k, m.nodeCount());
    }
  });
  if (failure)
    std::rethrow_exception(failure);
  for (size_t node = 0; node < m.nodeCount(); ++node)
  {
    checkAndNormalisePSF(m.psfs[node], m.describeNode(node));
    size_t h, v, d;
    m.nodeCoords(node, h, v, d);
    m.files[node] = "psf_h" + std::to_string(h) + "_v" + std::to_string(v) + "_d" + std::to_string(d) + ".exr";
  }

  std::ostringstream desc;
  if (o.preset == LensPreset::Paper)
    desc << "the paper's test lens: a " << o.paperErrorD << " D focus error at " << o.paperFarM
         << " m (taken as optical infinity), perfect vision at " << o.paperNearM << " m";
  else
    desc << design->describe();
  desc << "; pupil " << o.pupilMm << " mm, " << (o.model == PSFModel::Geometric ? "geometric" : "diffraction")
       << " PSFs";
  m.description = desc.str();
  Json prov = Json::object();
  prov["generator"] = "lenssim make-lens";
  prov["generator_version"] = LENSSIM_VERSION;
  prov["preset"] = lensPresetName(o.preset);
  prov["eye"] = o.rightEye ? "right" : "left";
  prov["eye_rx"] = { o.eyeRx.sphere, o.eyeRx.cylinder, o.eyeRx.axisDeg };
  const SphereCylinder lrx = lensPrescription(o);
  prov["lens_rx"] = { lrx.sphere, lrx.cylinder, lrx.axisDeg };
  prov["accommodation_D"] = o.accommodationD;
  prov["focus"] = o.fixationM ? "fixed:" + messageNumber(*o.fixationM) : std::string("best");
  prov["vertex_mm"] = o.vertexMm;
  prov["rotation_centre_mm"] = o.rotationCentreMm;
  prov["psf_model"] = o.model == PSFModel::Geometric ? "geometric" : "diffraction";
  if (!o.zernikeExaminerUm.empty())
  {
    Json z = Json::object();
    for (const auto& [j, c] : o.zernikeExaminerUm)
      z[std::to_string(j)] = c;
    prov["zernike_um_examiner_view"] = z;
  }
  switch (o.preset)
  {
    case LensPreset::Paper:
      prov["focus_error_D"] = o.paperErrorD;
      prov["near_m"] = o.paperNearM;
      break;
    case LensPreset::SingleVision:
      prov["sphere_D"] = o.singleVision.sphere;
      prov["cylinder_D"] = o.singleVision.cylinder;
      prov["axis_deg"] = o.singleVision.axisDeg;
      prov["index"] = o.index;
      break;
    case LensPreset::Progressive:
      prov["add_D"] = o.addD;
      prov["corridor_mm"] = o.corridorMm;
      prov["inset_mm"] = o.insetMm;
      prov["design"] = progressiveStyleName(o.design);
      break;
    case LensPreset::PowerMap:
      prov["power_map"] = o.powerMapPath;
      break;
    default:
      break;
  }
  if (hasSpectacleLens(o.preset) && o.deviationMap)
  {
    // The whole lens (the distance prescription's quadric plus the design)
    // with its prism, per wavelength scaled by the material's dispersion.
    const double reach = std::min(80.0, std::max(50.0, 15.0 + std::max(std::max(std::abs(m.hAnglesDeg.front()),
      std::abs(m.hAnglesDeg.back())), std::max(std::abs(m.vAnglesDeg.front()), std::abs(m.vAnglesDeg.back())))));
    std::vector<LensDeviation> devs;
    devs.reserve(o.wavelengthsNm.size());
    for (double wl : o.wavelengthsNm)
      devs.emplace_back(deviationOptions(o, *design, wl));
    std::vector<const DeviationModel*> ptrs;
    for (const auto& d : devs)
      ptrs.push_back(&d);
    m.deviation = sampleDeviationMap(ptrs, o.wavelengthsNm, reach, 0.5);
    prov["index"] = o.index;
    prov["abbe"] = o.abbe;
    prov["prism"] = { o.prismD, o.prismBaseDeg };
    prov["thinning_prism_D"] = o.thinningPrismD;
  }
  m.provenance = prov;
  return m;
}

bool hasSpectacleLens(LensPreset p)
{
  return p == LensPreset::SingleVision || p == LensPreset::Progressive || p == LensPreset::PowerMap;
}

LensDeviation::Options deviationOptions(const LensGeneratorOptions& o, const LensDesign& design, double wavelengthNm)
{
  LensDeviation::Options d;
  d.leverMm = o.vertexMm + o.rotationCentreMm;
  d.fittingCrossYMm = o.preset == LensPreset::SingleVision ? 0.0 : 4.0;
  d.prescription = powerMatrix(toWearer(lensPrescription(o)));
  d.design = &design;
  // Prescribed and thinning prism add as vectors (thinning is base down).
  const glm::dvec2 sum = Prism{ o.prismD, o.prismBaseDeg }.tangentOffset() + Prism{ o.thinningPrismD, 270 }.tangentOffset();
  d.prism = { 100 * glm::length(sum), std::atan2(sum.y, sum.x) * 180 / M_PI };
  d.scale = dispersionScale(o.index, o.abbe, wavelengthNm);
  return d;
}

std::vector<double> parseAxisList(const std::string& text, const std::string& option)
{
  auto number = [&](const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v))
      throw LensError(option + " '" + text + "': '" + s + "' is not a number");
    return v;
  };
  if (text.find(':') != std::string::npos)
  {
    std::vector<std::string> parts;
    std::stringstream ss(text);
    std::string p;
    while (std::getline(ss, p, ':'))
      parts.push_back(p);
    if (parts.size() != 3)
      throw LensError(option + " '" + text + "': expected start:stop:step");
    const double a = number(parts[0]), b = number(parts[1]), st = number(parts[2]);
    if (!(st > 0) || b < a || (b - a) / st > 10000)
      throw LensError(option + " '" + text + "': expected start <= stop and a positive step");
    return range(a, b, st);
  }
  std::vector<double> v;
  std::stringstream ss(text);
  std::string p;
  while (std::getline(ss, p, ','))
    v.push_back(number(p));
  if (v.empty())
    throw LensError(option + ": empty list");
  return v;
}

ZernikeCoefficients parseZernikeList(const std::string& text)
{
  ZernikeCoefficients z;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
  {
    const auto eq = item.find('=');
    char* end = nullptr;
    const std::string index = eq == std::string::npos ? std::string() : item.substr(0, eq); // outlives `end`
    const long j = index.empty() ? -1 : std::strtol(index.c_str(), &end, 10);
    if (eq == std::string::npos || j < 0 || j > 65 || *end != '\0')
      throw LensError("--zernike '" + text + "': expected j=um pairs with OSA indices 0 to 65, e.g. 7=0.2,12=0.1");
    const std::string v = item.substr(eq + 1);
    const double c = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !std::isfinite(c) || std::abs(c) > 50)
      throw LensError("--zernike '" + item + "': coefficient must be a number of micrometres within +-50");
    z[static_cast<int>(j)] = c;
  }
  return z;
}
} // namespace lenssim
