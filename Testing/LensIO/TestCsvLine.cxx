// The CSV lines of apply's --list, power maps and head paths (CsvLine.h):
// cells trimmed, quoted cells as spreadsheets write them, a byte order mark
// and \r\n line ends as their exports have them.
#include "CsvLine.h"
#include "LensError.h"

#include <gtest/gtest.h>

#include <sstream>

using namespace lenssim;

namespace
{
using Cells = std::vector<std::string>;

std::string errorOf(const std::string& line)
{
  try
  {
    splitCsvLine(line, "f.txt: line 7");
  }
  catch (const LensError& e)
  {
    return e.what();
  }
  return "";
}
} // namespace

TEST(CsvLine, PlainCellsAreTrimmed)
{
  EXPECT_EQ(splitCsvLine("a,b,c", "w"), (Cells{ "a", "b", "c" }));
  EXPECT_EQ(splitCsvLine(" a ,\tb b\t, c", "w"), (Cells{ "a", "b b", "c" })); // blanks inside stay
  EXPECT_EQ(splitCsvLine("a,,c", "w"), (Cells{ "a", "", "c" }));
  EXPECT_EQ(splitCsvLine("1.5,-2", "w"), (Cells{ "1.5", "-2" }));
  // As before quoting: a line ending in a comma has no empty cell after it,
  // one ending in a comma and blanks has.
  EXPECT_EQ(splitCsvLine("a,b,", "w"), (Cells{ "a", "b" }));
  EXPECT_EQ(splitCsvLine("a,b, ", "w"), (Cells{ "a", "b", "" }));
  EXPECT_EQ(splitCsvLine("", "w"), (Cells{ "" }));
}

TEST(CsvLine, QuotedCellsHoldCommasAndQuotes)
{
  EXPECT_EQ(splitCsvLine("\"a, b.png\",d.exr,o.png", "w"), (Cells{ "a, b.png", "d.exr", "o.png" }));
  EXPECT_EQ(splitCsvLine(" \"x\" , \"y\" ,z", "w"), (Cells{ "x", "y", "z" })); // blanks outside the quotes go
  EXPECT_EQ(splitCsvLine("\" kept \"", "w"), (Cells{ " kept " }));             // inside they stay
  EXPECT_EQ(splitCsvLine("\"say \"\"hi\"\"\",2", "w"), (Cells{ "say \"hi\"", "2" }));
  EXPECT_EQ(splitCsvLine("\"\",\"\"", "w"), (Cells{ "", "" }));
  EXPECT_EQ(splitCsvLine("a\"b,c", "w"), (Cells{ "a\"b", "c" })); // a quote inside a plain cell is text
}

TEST(CsvLine, BadQuotingIsRefusedWithItsPlace)
{
  EXPECT_EQ(errorOf("a,\"open,c"), "f.txt: line 7: the quote opened at column 3 is not closed");
  EXPECT_EQ(errorOf("\"a\"b,c"), "f.txt: line 7: text after the closing quote at column 4 (a quoted cell ends "
                                  "at its quote; write a quote inside it as \"\")");
  EXPECT_EQ(errorOf("\"a\",b"), "");
}

TEST(CsvLine, LinesLoseTheirByteOrderMarkAndCarriageReturn)
{
  std::istringstream in("\xEF\xBB\xBF# lenssim-path 1\r\nx,y\r\n\xEF\xBB\xBFz\nlast");
  std::string line;
  int n = 0;
  ASSERT_TRUE(readTextLine(in, line, n));
  EXPECT_EQ(line, "# lenssim-path 1");
  EXPECT_EQ(n, 1);
  ASSERT_TRUE(readTextLine(in, line, n));
  EXPECT_EQ(line, "x,y");
  ASSERT_TRUE(readTextLine(in, line, n));
  EXPECT_EQ(line, "\xEF\xBB\xBFz") << "only a file's first line starts with its byte order mark";
  ASSERT_TRUE(readTextLine(in, line, n));
  EXPECT_EQ(line, "last");
  EXPECT_EQ(n, 4);
  EXPECT_FALSE(readTextLine(in, line, n));
  EXPECT_EQ(n, 4);
}
