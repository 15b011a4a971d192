#pragma once
// The text files lenssim reads line by line (apply's --list, power maps, head
// paths, Zemax PSF exports) and the CSV cells of the first three:
// one record a line, comma-separated cells with the blanks around each cell
// trimmed. A cell may be quoted as spreadsheets write it ("a, b" holds a
// comma, "" a quote), and a file may start with the UTF-8 byte order mark
// that spreadsheets put before a CSV file; lines may end in \r\n.
#include <istream>
#include <string>
#include <vector>

namespace lenssim
{
// The next line of `in` into `line`, without its \r of a Windows line end
// and, on the first line, without a UTF-8 byte order mark; `lineNumber`
// counts the lines read. False at the end of the file.
bool readTextLine(std::istream& in, std::string& line, int& lineNumber);

// The cells of one line. A quote that is not closed, or text between a
// closing quote and the next comma, is an error (LensError naming `where`,
// e.g. "frames.txt: line 3").
std::vector<std::string> splitCsvLine(const std::string& line, const std::string& where);
} // namespace lenssim
