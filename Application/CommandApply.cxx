#include "CommandApply.h"
#include "CommandLine.h"

#include "AtomicFile.h"

#include "DisplayGeometry.h"

#include "ColorImage.h"
#include "DepthDependentConvolution.h"
#include "DistortionWarp.h"
#include "LensError.h"
#include "LensSimVersion.h"
#include "LensSource.h"
#include "Progress.h"

#include "CsvLine.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <future>
#include <map>
#include <set>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>

namespace lenssim
{
namespace
{

double seconds(std::chrono::steady_clock::time_point t0)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void refuseOverwritingInput(const std::string& out, const std::vector<std::string>& inputs)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path o = fs::weakly_canonical(out, ec);
  for (const auto& in : inputs)
    if (fs::weakly_canonical(in, ec) == o)
      throw LensError("--out " + out + ": is also an input; lenssim never overwrites its inputs");
}
} // namespace

namespace
{
// A printf pattern with exactly one frame number: %d or %0Nd (N up to 9).
struct FramePattern
{
  std::string prefix, suffix;
  int width = 0; // zero-padded to this many digits (0: not padded)
  bool valid = false;
  std::string format(long long n) const
  {
    char buf[32];
    std::snprintf(buf, sizeof buf, width ? "%0*lld" : "%*lld", width, n);
    return prefix + buf + suffix;
  }
};

FramePattern parsePattern(const std::string& s)
{
  FramePattern p;
  const size_t at = s.find('%');
  if (at == std::string::npos)
    return p;
  size_t i = at + 1;
  if (i < s.size() && s[i] == '0')
    ++i;
  size_t digits = i;
  while (digits < s.size() && std::isdigit(static_cast<unsigned char>(s[digits])))
    ++digits;
  if (digits >= s.size() || s[digits] != 'd' || digits - i > 1 || s.find('%', digits) != std::string::npos)
    throw LensError("'" + s + "': a frame pattern holds one %d or %0Nd (N a digit) and no other %");
  p.width = digits > i ? s[i] - '0' : 0;
  p.prefix = s.substr(0, at);
  p.suffix = s.substr(digits + 1);
  p.valid = true;
  return p;
}

bool isPattern(const std::string& s) { return s.find('%') != std::string::npos; }
} // namespace

std::vector<ApplyFrame> applyFrames(const ApplyRequest& req)
{
  namespace fs = std::filesystem;
  std::vector<ApplyFrame> frames;
  if (!req.list.empty())
  {
    if (!req.color.empty() || !req.depth.empty() || !req.out.empty())
      throw LensError("--list names every frame's colour, depth and output; give it instead of --color, --depth and --out");
    std::ifstream in(req.list);
    if (!in)
      throw LensError(req.list + ": cannot be opened for reading");
    const fs::path base = fs::path(req.list).parent_path();
    auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base / p).string(); };
    std::string line;
    int n = 0;
    while (readTextLine(in, line, n))
    {
      if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#')
        continue;
      const std::string where = req.list + ": line " + std::to_string(n);
      const auto cells = splitCsvLine(line, where);
      if (cells.size() != 3 || cells[0].empty() || cells[1].empty() || cells[2].empty())
        throw LensError(where + ": expected color,depth,out");
      frames.push_back({ n, resolve(cells[0]), resolve(cells[1]), resolve(cells[2]) });
    }
    if (frames.empty())
      throw LensError(req.list + ": no frames (expected lines of color,depth,out)");
  }
  else if (isPattern(req.color) || isPattern(req.depth) || isPattern(req.out))
  {
    const FramePattern c = parsePattern(req.color), d = parsePattern(req.depth), o = parsePattern(req.out);
    if (!c.valid || !d.valid || !o.valid)
      throw LensError("a sequence needs a frame pattern (%04d) in each of --color, --depth and --out");
    // Every number whose colour file the folder holds, in order.
    const fs::path dir = fs::path(c.prefix).parent_path();
    const std::string head = fs::path(c.prefix).filename().string();
    std::error_code ec;
    std::vector<long long> numbers;
    std::string otherSpelling; // a name that is the pattern's but for its digits' padding
    size_t otherSpellings = 0;
    for (const auto& e : fs::directory_iterator(dir.empty() ? fs::path(".") : dir, ec))
    {
      const std::string name = e.path().filename().string();
      if (name.size() <= head.size() + c.suffix.size() || name.compare(0, head.size(), head) != 0 ||
        name.compare(name.size() - c.suffix.size(), c.suffix.size(), c.suffix) != 0)
        continue;
      const std::string mid = name.substr(head.size(), name.size() - head.size() - c.suffix.size());
      if (mid.empty() || mid.size() > 15 || !std::all_of(mid.begin(), mid.end(), [](char ch) { return std::isdigit(static_cast<unsigned char>(ch)); }))
        continue;
      const long long number = std::stoll(mid);
      if (fs::path(c.format(number)).filename().string() == name) // the pattern's own spelling
        numbers.push_back(number);
      else if (otherSpellings++ == 0 || name < otherSpelling)
        otherSpelling = name;
    }
    if (ec)
      throw LensError("--color " + req.color + ": cannot list the folder " + dir.string() + " (" + ec.message() + ")");
    std::sort(numbers.begin(), numbers.end());
    if (numbers.empty() && otherSpellings)
    {
      // c_%d.png finds c_0001.png as ffmpeg does, not at all: say which
      // pattern would (the digits of the first such name, zero-padded or not).
      const std::string digits = otherSpelling.substr(head.size(), otherSpelling.size() - head.size() - c.suffix.size());
      const std::string spec = digits.size() > 1 && digits[0] == '0' ? "%0" + std::to_string(digits.size()) + "d" : "%d";
      throw LensError("--color " + req.color + ": no file matches the pattern; " + otherSpelling +
        (otherSpellings > 1 ? " and " + std::to_string(otherSpellings - 1) + " more" : std::string()) + " would match " +
        c.prefix + spec + c.suffix);
    }
    if (numbers.empty())
      throw LensError("--color " + req.color + ": no file matches the pattern");
    for (long long n : numbers)
    {
      ApplyFrame f{ n, c.format(n), d.format(n), o.format(n) };
      if (!fs::exists(f.depth, ec))
        throw LensError("frame " + std::to_string(n) + ": " + f.depth + " does not exist (the depth of " + f.color + ")");
      frames.push_back(f);
    }
  }
  else
    frames.push_back({ 0, req.color, req.depth, req.out });
  // No output twice, none over an input.
  std::set<std::string> outs;
  std::vector<std::string> inputs;
  for (const auto& f : frames)
  {
    inputs.push_back(f.color);
    inputs.push_back(f.depth);
  }
  for (const auto& f : frames)
  {
    std::error_code ec;
    if (!outs.insert(fs::weakly_canonical(f.out, ec).string()).second)
      throw LensError("--out " + f.out + ": two frames would write it");
    refuseOverwritingInput(f.out, inputs);
  }
  return frames;
}

std::string runApply(const ApplyRequest& req, const std::string& commandLine)
{
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<ApplyFrame> frames = applyFrames(req);
  const bool sequence = frames.size() > 1 || !req.list.empty() || isPattern(req.color);
  std::vector<std::string> warnings;
  auto lens = std::make_shared<LensModel>(loadLens(req.lens, &warnings));
  const double tLens = seconds(t0);
  for (const auto& w : warnings)
    std::cerr << "warning: " << w << "\n";
  std::map<std::string, std::string> metadata = { { "Software", "lenssim " LENSSIM_VERSION },
    { "ImageDescription", commandLine }, { "lenssim:command_line", commandLine }, { "lenssim:version", LENSSIM_VERSION } };
  if (!req.exrCompression.empty())
    metadata["compression"] = req.exrCompression;

  // Made for the first frame, kept for the others: the pixel PSFs, the
  // engine with its plans and kernel spectra.
  std::unique_ptr<DepthDependentConvolution> engine;
  std::shared_ptr<PixelPSFGrid> grid;
  DisplayGeometry display;
  StoredDeviation deviation;
  bool distort = false;
  double tPrepare = 0;
  std::vector<double> tRead, tWarp, tWeights, tConvolve, tWrite, tFrame;
  // Writing overlaps the next frame's work: one write in flight at a time.
  // The writer gives its image back when done, for the engine to blur a
  // later frame into (DepthDependentConvolution::recycle).
  struct Written
  {
    double seconds = 0;
    PlanarImage image;
  };
  std::future<Written> pendingWrite;
  auto collectWrite = [&] {
    Written w = pendingWrite.get(); // a failed write stops the run here
    tWrite.push_back(w.seconds);
    engine->recycle(std::move(w.image));
  };
  size_t skipped = 0, done = 0;
  BlurStats stats;
  WarpStats warp;
  std::unique_ptr<WarpPlan> warpPlan;
  PlanarImage warpedColor, warpedDepth;
  ColorImageInfo ci;
  int outWidth = 0, outHeight = 0, outChannels = 0; // the last output's shape, for the summary
  Progress bar(std::string("apply") + (sequence ? " (" + std::to_string(frames.size()) + " frames)" : std::string()));
  for (size_t i = 0; i < frames.size(); ++i)
  {
    const ApplyFrame& f = frames[i];
    std::error_code ec;
    if (req.skipExisting && std::filesystem::exists(f.out, ec))
    {
      ++skipped;
      continue;
    }
    const auto tf = std::chrono::steady_clock::now();
    const auto t1 = std::chrono::steady_clock::now();
    PlanarImage color = readColorImage(f.color, &ci);
    PlanarImage depth = readDepthImage(f.depth);
    tRead.push_back(seconds(t1));
    if (!engine)
    {
      display = DisplayGeometry{ color.width, color.height, req.fovH };
    }
    else if (color.width != display.width || color.height != display.height)
      throw LensError(f.color + ": " + std::to_string(color.width) + " x " + std::to_string(color.height) +
        ", but the sequence's first frame is " + std::to_string(display.width) + " x " + std::to_string(display.height));
    // Checked once, naming the file; z -> distance along the ray multiplies by
    // sqrt(1 + xt^2 + yt^2) >= 1, so a valid z map stays valid.
    validateDepth(depth, color.width, color.height, f.depth);
    if (req.depthKind == "z")
      zDepthToDistance(depth, display);

    if (!engine)
    {
      // Through the lens first: the input is over object directions (seen
      // from the eye's centre of rotation), the output over eye directions
      // with the same geometry; what the lens shows from beyond the input's
      // border clamps to it and is reported.
      deviation = storedDeviation(*lens, color.channels);
      distort = req.distortion && !deviation.perChannel.empty();
      const auto t2 = std::chrono::steady_clock::now();
      PixelPSFOptions po;
      po.eps = req.eps;
      po.scale = req.psfScale == "uniform" ? PSFScale::Uniform : PSFScale::Local;
      grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(*lens, display, po));
      BlurOptions bo;
      bo.method = parseBlurMethod(req.method);
      bo.mode = parseBlurMode(req.mode);
      bo.rank = req.rank;
      bo.tolerance = req.tolerance;
      engine = std::make_unique<DepthDependentConvolution>(grid, display, bo);
      tPrepare = seconds(t2);
    }
    if (distort)
    {
      // The plan (each pixel's exit tangents and footprint) depends on the
      // lens and the geometry only: made at the first frame, it serves the
      // sequence (it was half of every frame's warp). The warped frames go
      // into buffers the loop keeps, the frame just read taking their place.
      const auto tw = std::chrono::steady_clock::now();
      if (!warpPlan)
        warpPlan = std::make_unique<WarpPlan>(makeWarpPlan(deviation.perChannel, display, display));
      warpToEyeDirections(*warpPlan, color, depth, warpedColor, warpedDepth, &warp);
      std::swap(color, warpedColor);
      std::swap(depth, warpedDepth);
      tWarp.push_back(seconds(tw));
    }
    if (!sequence)
      engine->setProgressCallback([&bar](double p) {
        bar.update(static_cast<size_t>(p * 1000), 1000);
        return true;
      });
    PlanarImage out = engine->apply(color, depth, &stats, req.threads);
    outWidth = out.width;
    outHeight = out.height;
    outChannels = out.channels;
    tWeights.push_back(stats.weightsSeconds);
    tConvolve.push_back(stats.convolveSeconds);
    if (pendingWrite.valid())
      collectWrite();
    // Each output is staged and renamed (writeImageFile): a killed run
    // leaves whole frames only, and --skip-existing resumes it.
    pendingWrite = std::async(std::launch::async, [image = std::move(out), path = f.out, &metadata]() mutable {
      const auto tw = std::chrono::steady_clock::now();
      const std::filesystem::path parent = std::filesystem::path(path).parent_path();
      std::error_code made;
      if (!parent.empty())
        std::filesystem::create_directories(parent, made); // a failure is the writer's to report
      removeStaleTemporaries(path); // a killed run's half-written frame
      writeColorImage(path, image, metadata);
      return Written{ seconds(tw), std::move(image) };
    });
    tFrame.push_back(seconds(tf));
    ++done;
    if (sequence)
      bar.update(i + 1, frames.size());
  }
  if (pendingWrite.valid())
    collectWrite();
  bar.finish();
  auto median = [](std::vector<double> v) {
    if (v.empty())
      return 0.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };

  std::ostringstream s;
  s << std::fixed << std::setprecision(3);
  if (sequence)
  {
    s << "apply: " << frames.size() << " frames (" << done << " blurred";
    if (req.skipExisting)
      s << ", " << skipped << " already there, left alone";
    s << ")";
    if (!engine)
    {
      s << "; nothing to do";
      return s.str();
    }
    s << ", " << display.width << " x " << display.height << ", method " << blurMethodName(stats.method) << ", mode "
      << req.mode << ", PSF support " << grid->width << " x " << grid->height << " px; per frame (median): "
      << median(tFrame) << " s (read " << median(tRead) << ", warp " << median(tWarp) << ", weights "
      << median(tWeights) << ", convolve " << median(tConvolve) << "; write " << median(tWrite)
      << " s beside the next frame); lens " << tLens << " s, prepare once " << tPrepare << " s; total "
      << seconds(t0) << " s; last: " << frames.back().out;
    return s.str();
  }
  if (!engine) // the one frame was there already
    return "apply: " + req.out + " is already there, left alone (--skip-existing)";
  const double tWarpOne = tWarp.empty() ? 0 : tWarp[0];
  s << "apply: " << req.out << " (" << outWidth << " x " << outHeight << ", " << outChannels << " ch) "
    << "method " << blurMethodName(stats.method) << ", mode " << req.mode;
  if (!approximationText(stats).empty())
    s << ", " << approximationText(stats);
  s << "; PSF support " << grid->width << " x " << grid->height << " px, windows used " << supportRangeText(stats) << " px"
    << " (eps " << std::defaultfloat << req.eps << ": error <= " << psfCropErrorBound(req.eps) << " x max colour)"
    << std::fixed << "; nodes used " << stats.nodesUsed << "/"
    << grid->nodeCount() << ", planes " << stats.planesUsed.size() << "/" << grid->nd();
  s << "; clamped: angle " << std::setprecision(1) << 100 * stats.clampedAngleShare << "%, depth "
    << 100 * stats.clampedDepthShare << "%" << std::setprecision(3);
  if (distort)
    s << "; distortion: " << std::setprecision(1) << 100 * warp.outsideShare
      << "% of pixels look beyond the input (clamped to its edge)" << std::setprecision(3) << ", warp " << tWarpOne << " s";
  else
    s << "; no distortion (" << (req.distortion ? "the lens has no deviation map" : "--no-distortion") << ")";
  s << "; time: lens " << tLens << " s, read " << (tRead.empty() ? 0 : tRead[0]) << " s, prepare " << tPrepare << " s, weights "
    << stats.weightsSeconds << " s, convolve " << stats.convolveSeconds << " s, write " << (tWrite.empty() ? 0 : tWrite[0]) << " s";
  if (ci.srgb)
    s << "; sRGB input decoded to linear light";
  if (ci.alphaDropped)
    s << "; alpha channel ignored";
  if (req.displayWidthMm > 0)
    s << "\nshown " << std::setprecision(1) << req.displayWidthMm << " mm wide: sit with your eye "
      << viewingDistanceMm(req.displayWidthMm, req.fovH) << " mm from the screen (the input's field of view, "
      << std::setprecision(2) << req.fovH << " deg, then subtends the wearer's angles)";
  return s.str();
}

void addApplyCommand(CLI::App& app, int& exitCode, const std::string& commandLine)
{
  auto c = std::make_shared<ApplyRequest>();
  CLI::App* cmd = app.add_subcommand("apply",
    "Blur an RGB-D image through a lens: every pixel gets the PSF interpolated from the lens grid at its\n"
    "direction and depth (the paper's method, section 4). Integer colour images are sRGB (blurred in linear\n"
    "light), float images linear. A sequence: frame patterns in --color, --depth and --out (or --list),\n"
    "blurred in one process; --skip-existing resumes it.");
  cmd->add_option("--lens", c->lens, "LENS: builtin:NAME, a lens.json or its folder (default builtin:progressive)");
  // A file that exists, or a frame pattern (checked frame by frame).
  const CLI::Validator fileOrPattern(
    [](std::string& v) { return isPattern(v) || std::filesystem::exists(v) ? std::string() : "File does not exist: " + v; },
    "FILE or PATTERN");
  cmd->add_option("--color", c->color,
       "colour image (any OpenImageIO format; alpha is ignored), or a sequence's pattern: frames/color_%04d.png")
    ->check(fileOrPattern);
  cmd->add_option("--depth", c->depth,
       "depth map of the same size, one channel, linear metres (distance along the ray; inf allowed), or a\n"
       "pattern with the colour's frame numbers: frames/depth_%04d.exr")
    ->check(fileOrPattern);
  cmd->add_option("--fov-h", c->fovH, "horizontal field of view of the image in degrees (0 < F < 180)")
    ->required()
    ->check(numberIn(1e-6, 179.999999));
  cmd->add_option("--out", c->out, "output image: .exr/.tif float32 linear, .png 8-bit sRGB; or a pattern: out/blurred_%04d.png");
  cmd->add_option("--list", c->list,
       "a sequence as a file of color,depth,out lines (paths relative to the file; cells may be \"quoted\"; # comments), instead of\n"
       "--color, --depth and --out. A sequence is blurred in one process: PSFs, plans and spectra made once,\n"
       "each frame written while the next is blurred, each output staged and renamed")
    ->check(CLI::ExistingFile);
  cmd->add_flag("--skip-existing", c->skipExisting, "leave frames whose output exists (resumes a killed sequence)");
  cmd->add_option("--exr-compression", c->exrCompression,
       "OpenEXR outputs: zip (default), none, rle, zips, piz, pxr24, b44, dwaa, dwab (Documentation/Benchmarks.md)")
    ->check(CLI::IsMember({ "none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab" }));
  cmd->add_option("--method", c->method,
       "auto (fastest exact, default) | direct (the paper's algorithm, the reference) | fft (exact, tiled FFT)\n"
       "| lowrank (K-term PSF basis, approximate, reports its error bound) | adaptive (per tile the fewest terms\n"
       "of a basis of the PSFs its pixels mix whose proven error bound stays within --tolerance; auto with a tolerance)")
    ->check(CLI::IsMember({ "auto", "direct", "fft", "lowrank", "adaptive" }));
  cmd->add_option("--rank", c->rank, "lowrank: basis terms K (default 8)")->check(wholeNumberIn(1, 100000));
  CLI::Option* toleranceOpt = cmd->add_option("--tolerance", c->tolerance,
       "adaptive: the largest error allowed, relative to the brightest colour, the PSF crop included (e.g. 1e-3;\n"
       "with --method auto it selects adaptive; without --psf-eps the crop takes a twentieth: eps = T/60)")
    ->check(numberIn(1e-9, 1.0));
  cmd->add_option("--mode", c->mode,
       "gather (the paper's: the receiving pixel's PSF, default) | scatter (each source spreads by its own PSF)\n"
       "| layered (depth bands blurred with their coverage, composited back to front)")
    ->check(CLI::IsMember({ "gather", "scatter", "layered" }));
  cmd->add_option("--psf-scale", c->psfScale, "local (exact per node, default) | uniform (the paper's)")
    ->check(CLI::IsMember({ "local", "uniform" }));
  CLI::Option* epsOpt = cmd->add_option("--psf-eps", c->eps,
       "fraction of PSF energy the pixel support may drop (default 1e-4; with --tolerance T: T/60)")
    ->check(numberIn(0.0, 0.999999));
  cmd->add_option("--depth-kind", c->depthKind, "distance (along the ray, default) | z (along the view axis)")
    ->check(CLI::IsMember({ "distance", "z" }));
  cmd->add_flag("--no-distortion{false}", c->distortion,
    "blur only: do not warp through the lens's deviation map (lens format version 2) first");
  cmd->add_option("--display-width-mm", c->displayWidthMm,
       "the output's shown width in mm: apply says where to sit so that it subtends the input's field of view")
    ->check(numberIn(1.0, 100000.0));
  cmd->add_option("--threads", c->threads, "threads (default all cores); the output is the same bits for any")
    ->check(wholeNumberIn(0, 256));
  cmd->callback([c, &exitCode, commandLine, toleranceOpt, epsOpt]() {
    checkToleranceOptions(c->method, toleranceOpt->count() > 0);
    if (toleranceOpt->count() && !epsOpt->count())
      c->eps = psfEpsForTolerance(c->tolerance);
    if (c->list.empty() && (c->color.empty() || c->depth.empty() || c->out.empty()))
      throw CLI::RequiredError("--color, --depth and --out (or --list)");
    std::cout << runApply(*c, commandLine) << "\n";
    exitCode = 0;
  });
}
} // namespace lenssim
