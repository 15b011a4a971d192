#pragma once
// Numbers on the command line. CLI11's Range tests `val < min || val > max`,
// which NaN passes, and names its bounds with std::to_string (--tolerance's
// 1e-9 read "0.000000"): numberIn refuses what is not a finite number and
// names the bounds as written. refuseNonFiniteNumbers puts that refusal on
// every floating-point option of an app and its subcommands, ranged or not
// (`make-lens --sphere nan` had failed far from its cause: "no light lands
// inside the PSF window").
#include <CLI/CLI.hpp>

namespace lenssim
{
// A finite number in [lo, hi]; the help shows "FLOAT in [lo - hi]" as CLI11's
// Range does.
CLI::Validator numberIn(double lo, double hi);
// A whole number in [lo, hi] ("INT in [lo - hi]"), its errors worded as
// numberIn's.
CLI::Validator wholeNumberIn(long long lo, long long hi);
// Every option of `app` and of its subcommands (at any depth) whose type is
// CLI11's FLOAT refuses NaN and infinities, naming the option.
void refuseNonFiniteNumbers(CLI::App& app);
} // namespace lenssim
