#include "LensError.h"

#include <iomanip>
#include <sstream>

namespace lenssim
{
std::string messageNumber(double v)
{
  std::ostringstream s;
  s << std::setprecision(12) << v;
  return s.str();
}
} // namespace lenssim
