// Numbers on the command line (Application/CommandLine.h): NaN and
// infinities refused on every floating-point option at any depth of
// subcommands, ranges that name their bounds as written, whole numbers
// worded alike; what is in range still parses to its value.
#include "CommandLine.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace lenssim;

namespace
{
// An app shaped as lenssim's: options on the app, a subcommand, and one
// below that; every option's value kept for the checks.
struct Parsed
{
  double ranged = -1, free = -1, deep = -1;
  std::vector<double> list;
  int count = -1;
};

// Parses `args` (after the program's name); the CLI11 error text, or ""
// where it parsed.
std::string parse(const std::vector<std::string>& args, Parsed& p)
{
  CLI::App app{ "test" };
  app.add_option("--ranged", p.ranged)->check(numberIn(1e-9, 1.0));
  app.add_option("--count", p.count)->check(wholeNumberIn(1, 1024));
  CLI::App* sub = app.add_subcommand("sub");
  sub->add_option("--free", p.free);
  sub->add_option("--list", p.list)->delimiter(',');
  CLI::App* deeper = sub->add_subcommand("deeper");
  deeper->add_option_function<double>("--deep", [&p](double v) { p.deep = v; });
  refuseNonFiniteNumbers(app);
  std::vector<std::string> argv{ "test" };
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c;
  for (std::string& a : argv)
    c.push_back(a.data());
  try
  {
    app.parse(static_cast<int>(c.size()), c.data());
  }
  catch (const CLI::ParseError& e)
  {
    return e.what();
  }
  return "";
}

std::string errorOf(const std::vector<std::string>& args)
{
  Parsed p;
  return parse(args, p);
}
} // namespace

TEST(CommandLine, NonFiniteNumbersAreRefusedOnEveryFloatOption)
{
  EXPECT_EQ(errorOf({ "--ranged", "nan" }), "--ranged: nan is not a finite number");
  EXPECT_EQ(errorOf({ "--ranged", "inf" }), "--ranged: inf is not a finite number");
  // No range of its own: refused all the same.
  EXPECT_EQ(errorOf({ "sub", "--free", "NaN" }), "--free: NaN is not a finite number");
  EXPECT_EQ(errorOf({ "sub", "--free", "-inf" }), "--free: -inf is not a finite number");
  // Each element of a list; a subcommand's subcommand; an option function.
  EXPECT_EQ(errorOf({ "sub", "--list", "1,nan" }), "--list: nan is not a finite number");
  EXPECT_EQ(errorOf({ "sub", "deeper", "--deep", "infinity" }), "--deep: infinity is not a finite number");
}

TEST(CommandLine, RangesNameTheirBoundsAsWritten)
{
  // CLI11's Range said "Value 0 not in range 0.000000 to 1.000000" here.
  EXPECT_EQ(errorOf({ "--ranged", "0" }), "--ranged: 0 is not in [1e-09, 1]");
  EXPECT_EQ(errorOf({ "--ranged", "1.5" }), "--ranged: 1.5 is not in [1e-09, 1]");
  EXPECT_EQ(errorOf({ "--ranged", "abc" }), "--ranged: abc is not a number");
  EXPECT_EQ(errorOf({ "--count", "0" }), "--count: 0 is not in [1, 1024]");
  EXPECT_EQ(errorOf({ "--count", "2.5" }), "--count: 2.5 is not a whole number");
  EXPECT_EQ(errorOf({ "--count", "99999999999999999999" }), "--count: 99999999999999999999 is not a whole number");
  // The help's form stays CLI11's, with the bounds' digits.
  EXPECT_EQ(numberIn(1e-6, 179.999999).get_description(), "FLOAT in [1e-06 - 179.999999]");
  EXPECT_EQ(wholeNumberIn(0, 256).get_description(), "INT in [0 - 256]");
}

TEST(CommandLine, NumbersInRangeParseToTheirValues)
{
  Parsed p;
  ASSERT_EQ(parse({ "--ranged", "1e-9", "--count", "1024" }, p), "");
  EXPECT_EQ(p.ranged, 1e-9);
  EXPECT_EQ(p.count, 1024);
  ASSERT_EQ(parse({ "--ranged", "1", "sub", "--free", "-2.5e3", "--list", "0,-1.25", "deeper", "--deep", "7" }, p),
    "");
  EXPECT_EQ(p.ranged, 1.0);
  EXPECT_EQ(p.free, -2500.0);
  EXPECT_EQ(p.list, (std::vector<double>{ 0.0, -1.25 }));
  EXPECT_EQ(p.deep, 7.0);
}
