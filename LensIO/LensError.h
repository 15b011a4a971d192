#pragma once
// One exception type for every user-facing failure of the lens model and its
// files. The message is complete: it names the file, the node or field, and
// what was expected, so the command line prints it as it is and exits non-zero.
#include <stdexcept>
#include <string>

namespace lenssim
{
class LensError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

// A number as a message shows it: up to 12 significant digits, no trailing
// zeros (1e-05, 64, 0.5, 179.999999; std::to_string wrote 0.000010 and
// 64.000000).
std::string messageNumber(double v);
} // namespace lenssim
