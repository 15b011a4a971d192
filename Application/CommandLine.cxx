#include "CommandLine.h"

#include "LensError.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace lenssim
{
namespace
{
// The number `text` spells as a whole (strtod's syntax, as CLI11 reads
// floats), or false where it is not one: CLI11's own conversion then says so.
bool readNumber(const std::string& text, double& value)
{
  if (text.empty())
    return false;
  char* end = nullptr;
  value = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

std::string bounds(double lo, double hi)
{
  return "[" + messageNumber(lo) + ", " + messageNumber(hi) + "]";
}
} // namespace

CLI::Validator numberIn(double lo, double hi)
{
  // Twelve digits: the bounds as written (179.999999, not 180).
  const std::string description = "FLOAT in [" + messageNumber(lo) + " - " + messageNumber(hi) + "]";
  return CLI::Validator(
    [lo, hi](std::string& input) -> std::string {
      double v = 0;
      if (!readNumber(input, v))
        return input + " is not a number";
      if (!std::isfinite(v))
        return input + " is not a finite number";
      if (v < lo || v > hi)
        return input + " is not in " + bounds(lo, hi);
      return {};
    },
    description);
}

CLI::Validator wholeNumberIn(long long lo, long long hi)
{
  std::ostringstream description;
  description << "INT in [" << lo << " - " << hi << "]";
  return CLI::Validator(
    [lo, hi](std::string& input) -> std::string {
      char* end = nullptr;
      errno = 0;
      const long long v = input.empty() ? 0 : std::strtoll(input.c_str(), &end, 10);
      if (input.empty() || end != input.c_str() + input.size() || errno == ERANGE)
        return input + " is not a whole number";
      if (v < lo || v > hi)
        return input + " is not in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
      return {};
    },
    description.str());
}

void refuseNonFiniteNumbers(CLI::App& app)
{
  const CLI::Validator finite(
    [](std::string& input) -> std::string {
      double v = 0;
      if (readNumber(input, v) && !std::isfinite(v))
        return input + " is not a finite number";
      return {};
    },
    "", "finite");
  for (CLI::Option* o : app.get_options())
    if (o->get_type_name().rfind("FLOAT", 0) == 0)
      o->check(finite);
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    refuseNonFiniteNumbers(*sub);
}
} // namespace lenssim
