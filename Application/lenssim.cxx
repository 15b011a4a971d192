// lenssim: how a 3D scene looks through a spectacle lens. One executable,
// one subcommand per job; `lenssim --help` lists them.
#include "CommandApply.h"
#include "CommandBench.h"
#include "CommandInfo.h"
#include "CommandLine.h"
#include "CommandMakeLens.h"
#include "CommandRender.h"
#include "CommandSweep.h"
#include "CommandView.h"
#include "FFTWPlans.h"
#include "LensError.h"
#include "LensSource.h"
#include "LensSimVersion.h"
#include "MemoryLimit.h"

#include <CLI/CLI.hpp>

#include <iostream>

// Sanitizer builds only (see the header): libraries stay loaded so that
// leak reports can name them.
#include "SanitizerDlcloseShim.h"

int main(int argc, char** argv)
{
  lenssim::setUpAllocator();
  CLI::App app{ "lenssim " LENSSIM_VERSION
                " - how a scene looks through a spectacle lens (PSF-grid lens models, "
                "depth-dependent blur).\nLENS is builtin:NAME, or the path of a lens.json or of "
                "the folder that holds it.\nBuilt-in lenses: builtin:progressive (default), builtin:paper, builtin:single-vision, builtin:eye.\nWithout a subcommand, lenssim renders the built-in optometry scene through builtin:progressive into ./lenssim-out/." };
  app.set_version_flag("--version", "lenssim " LENSSIM_VERSION);
  app.require_subcommand(0, 1);
  int exitCode = 0;
  // A memory limit for every subcommand, given before or after its name.
  app.fallthrough();
  app.add_option_function<double>("--max-memory",
       [](double mb) { lenssim::setMemoryLimitBytes(static_cast<size_t>(mb * 1048576.0)); },
       "memory a run may use, MB (default 80% of physical memory); larger jobs are refused up front")
    ->check(lenssim::numberIn(1.0, 1e9));
  // The command line as typed, for the metadata of every output.
  std::string commandLine;
  for (int i = 0; i < argc; ++i)
    commandLine += (i ? " " : "") + std::string(argv[i]);
  // The convolution engine's FFT plans are measured once per machine and
  // kept beside the built-in lenses.
  lenssim::useFFTWWisdomFile(lenssim::lensCacheFolder() + "/fftw-wisdom-single.txt");
  lenssim::addApplyCommand(app, exitCode, commandLine);
  lenssim::addBenchCommand(app, exitCode, commandLine);
  lenssim::addInfoCommand(app, exitCode);
  lenssim::addMakeLensCommand(app, exitCode, commandLine);
  lenssim::addRenderCommand(app, exitCode, commandLine);
  lenssim::addSweepCommand(app, exitCode, commandLine);
  lenssim::addViewCommand(app, exitCode, commandLine);
  lenssim::refuseNonFiniteNumbers(app);
  try
  {
    app.parse(argc, argv);
  }
  catch (const CLI::CallForHelp& e)
  {
    return app.exit(e);
  }
  catch (const CLI::CallForAllHelp& e)
  {
    return app.exit(e);
  }
  catch (const CLI::CallForVersion& e)
  {
    return app.exit(e);
  }
  catch (const CLI::ParseError& e)
  {
    app.exit(e);
    return 2; // usage error
  }
  catch (const lenssim::LensError& e)
  {
    std::cerr << "lenssim: error: " << e.what() << "\n";
    return 1;
  }
  catch (const std::exception& e)
  {
    std::cerr << "lenssim: internal error: " << e.what() << "\n";
    return 3;
  }
  if (app.get_subcommands().empty())
  {
    // The main job: the built-in default scene through the built-in default
    // lens, into ./lenssim-out/.
    try
    {
      std::cout << lenssim::runRender(lenssim::RenderRequest{}, commandLine) << "\n";
      std::cout << "lenssim: see lenssim-out/ (and `lenssim --help` for everything else)\n";
    }
    catch (const lenssim::LensError& e)
    {
      std::cerr << "lenssim: error: " << e.what() << "\n";
      return 1;
    }
    return 0;
  }
  return exitCode;
}
