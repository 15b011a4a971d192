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
} // namespace lenssim
