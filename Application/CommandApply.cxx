#include "CommandApply.h"

#include "DisplayGeometry.h"

#include "ColorImage.h"
#include "DepthDependentConvolution.h"
#include "DistortionWarp.h"
#include "LensError.h"
#include "LensSimVersion.h"
#include "LensSource.h"
#include "Progress.h"

#include <chrono>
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

std::string runApply(const ApplyRequest& req, const std::string& commandLine)
{
  const auto t0 = std::chrono::steady_clock::now();
  refuseOverwritingInput(req.out, { req.color, req.depth });
  std::vector<std::string> warnings;
  auto lens = std::make_shared<LensModel>(loadLens(req.lens, &warnings));
  const double tLens = seconds(t0);
  ColorImageInfo ci;
  const auto t1 = std::chrono::steady_clock::now();
  PlanarImage color = readColorImage(req.color, &ci);
  PlanarImage depth = readDepthImage(req.depth);
  const double tRead = seconds(t1);
  DisplayGeometry display{ color.width, color.height, req.fovH };
  // Checked once, naming the file; z -> distance along the ray multiplies by
  // sqrt(1 + xt^2 + yt^2) >= 1, so a valid z map stays valid.
  validateDepth(depth, color.width, color.height, req.depth);
  if (req.depthKind == "z")
    zDepthToDistance(depth, display);
  for (const auto& w : warnings)
    std::cerr << "warning: " << w << "\n";

  // Through the lens first: the input is over object directions (seen from
  // the eye's centre of rotation), the output over eye directions with the
  // same geometry; what the lens shows from beyond the input's border clamps
  // to it and is reported.
  WarpStats warp;
  double tWarp = 0;
  const StoredDeviation deviation = storedDeviation(*lens, color.channels);
  const bool distort = req.distortion && !deviation.perChannel.empty();
  if (distort)
  {
    const auto tw = std::chrono::steady_clock::now();
    PlanarImage c2, d2;
    warpToEyeDirections(color, depth, display, deviation.perChannel, display, c2, d2, &warp);
    color = std::move(c2);
    depth = std::move(d2);
    tWarp = seconds(tw);
  }

  const auto t2 = std::chrono::steady_clock::now();
  PixelPSFOptions po;
  po.eps = req.eps;
  po.scale = req.psfScale == "uniform" ? PSFScale::Uniform : PSFScale::Local;
  auto grid = std::make_shared<PixelPSFGrid>(makePixelPSFs(*lens, display, po));
  BlurOptions bo;
  bo.method = parseBlurMethod(req.method);
  bo.mode = parseBlurMode(req.mode);
  bo.rank = req.rank;
  DepthDependentConvolution engine(grid, display, bo);
  const double tPrepare = seconds(t2);

  BlurStats stats;
  PlanarImage out;
  {
    Progress bar(std::string("apply ") + blurMethodName(engine.resolvedMethod()));
    engine.setProgressCallback([&bar](double f) {
      bar.update(static_cast<size_t>(f * 1000), 1000);
      return true;
    });
    out = engine.apply(color, depth, &stats, req.threads);
  }
  const auto t3 = std::chrono::steady_clock::now();
  writeColorImage(req.out, out,
    { { "Software", "lenssim " LENSSIM_VERSION }, { "ImageDescription", commandLine },
      { "lenssim:command_line", commandLine }, { "lenssim:version", LENSSIM_VERSION } });
  const double tWrite = seconds(t3);

  std::ostringstream s;
  s << std::fixed << std::setprecision(3);
  s << "apply: " << req.out << " (" << out.width << " x " << out.height << ", " << out.channels << " ch) "
    << "method " << blurMethodName(stats.method) << ", mode " << req.mode;
  if (stats.method == BlurMethod::LowRank)
    s << ", rank " << stats.rank << ", error bound " << std::setprecision(6) << stats.lowRankErrorBound
      << " x max colour" << std::setprecision(3);
  s << "; PSF support " << grid->width << " x " << grid->height << " px, windows used " << supportRangeText(stats) << " px"
    << " (eps " << std::defaultfloat << req.eps << ": error <= " << psfCropErrorBound(req.eps) << " x max colour)"
    << std::fixed << "; nodes used " << stats.nodesUsed << "/"
    << grid->nodeCount() << ", planes " << stats.planesUsed.size() << "/" << grid->nd();
  s << "; clamped: angle " << std::setprecision(1) << 100 * stats.clampedAngleShare << "%, depth "
    << 100 * stats.clampedDepthShare << "%" << std::setprecision(3);
  if (distort)
    s << "; distortion: " << std::setprecision(1) << 100 * warp.outsideShare
      << "% of pixels look beyond the input (clamped to its edge)" << std::setprecision(3) << ", warp " << tWarp << " s";
  else
    s << "; no distortion (" << (req.distortion ? "the lens has no deviation map" : "--no-distortion") << ")";
  s << "; time: lens " << tLens << " s, read " << tRead << " s, prepare " << tPrepare << " s, weights "
    << stats.weightsSeconds << " s, convolve " << stats.convolveSeconds << " s, write " << tWrite << " s";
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
    "light), float images linear.");
  cmd->add_option("--lens", c->lens, "LENS: builtin:NAME, a lens.json or its folder (default builtin:progressive)");
  cmd->add_option("--color", c->color, "colour image (any OpenImageIO format; alpha is ignored)")
    ->required()
    ->check(CLI::ExistingFile);
  cmd->add_option("--depth", c->depth,
       "depth map of the same size, one channel, linear metres (distance along the ray; inf allowed)")
    ->required()
    ->check(CLI::ExistingFile);
  cmd->add_option("--fov-h", c->fovH, "horizontal field of view of the image in degrees (0 < F < 180)")
    ->required()
    ->check(CLI::Range(1e-6, 179.999999));
  cmd->add_option("--out", c->out, "output image: .exr/.tif float32 linear, .png 8-bit sRGB")->required();
  cmd->add_option("--method", c->method,
       "auto (fastest exact, default) | direct (the paper's algorithm, the reference) | fft (exact, tiled FFT)\n"
       "| lowrank (K-term PSF basis, approximate, reports its error bound)")
    ->check(CLI::IsMember({ "auto", "direct", "fft", "lowrank" }));
  cmd->add_option("--rank", c->rank, "lowrank: basis terms K (default 8)")->check(CLI::Range(1, 100000));
  cmd->add_option("--mode", c->mode,
       "gather (the paper's: the receiving pixel's PSF, default) | scatter (each source spreads by its own PSF)\n"
       "| layered (depth bands blurred with their coverage, composited back to front)")
    ->check(CLI::IsMember({ "gather", "scatter", "layered" }));
  cmd->add_option("--psf-scale", c->psfScale, "local (exact per node, default) | uniform (the paper's)")
    ->check(CLI::IsMember({ "local", "uniform" }));
  cmd->add_option("--psf-eps", c->eps, "fraction of PSF energy the pixel support may drop (default 1e-4)")
    ->check(CLI::Range(0.0, 0.999999));
  cmd->add_option("--depth-kind", c->depthKind, "distance (along the ray, default) | z (along the view axis)")
    ->check(CLI::IsMember({ "distance", "z" }));
  cmd->add_flag("--no-distortion{false}", c->distortion,
    "blur only: do not warp through the lens's deviation map (lens format version 2) first");
  cmd->add_option("--display-width-mm", c->displayWidthMm,
       "the output's shown width in mm: apply says where to sit so that it subtends the input's field of view")
    ->check(CLI::Range(1.0, 100000.0));
  cmd->add_option("--threads", c->threads, "threads (default all cores); the output is the same bits for any")
    ->check(CLI::Range(0, 256));
  cmd->callback([c, &exitCode, commandLine]() {
    std::cout << runApply(*c, commandLine) << "\n";
    exitCode = 0;
  });
}
} // namespace lenssim
