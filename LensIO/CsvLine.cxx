#include "CsvLine.h"

#include "LensError.h"

namespace lenssim
{
bool readTextLine(std::istream& in, std::string& line, int& lineNumber)
{
  if (!std::getline(in, line))
    return false;
  ++lineNumber;
  if (!line.empty() && line.back() == '\r')
    line.pop_back();
  // Excel's "CSV UTF-8" and Notepad write it; without this the first cell
  // would start with three invisible bytes (a path "not found" as printed).
  if (lineNumber == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0)
    line.erase(0, 3);
  return true;
}

std::vector<std::string> splitCsvLine(const std::string& line, const std::string& where)
{
  auto blank = [](char c) { return c == ' ' || c == '\t'; };
  std::vector<std::string> cells;
  size_t i = 0;
  const size_t n = line.size();
  while (true)
  {
    while (i < n && blank(line[i]))
      ++i;
    std::string cell;
    if (i < n && line[i] == '"')
    {
      const size_t opened = i++;
      while (true)
      {
        if (i >= n)
          throw LensError(where + ": the quote opened at column " + std::to_string(opened + 1) + " is not closed");
        if (line[i] == '"')
        {
          if (i + 1 < n && line[i + 1] == '"')
          {
            cell += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        cell += line[i++];
      }
      while (i < n && blank(line[i]))
        ++i;
      if (i < n && line[i] != ',')
        throw LensError(where + ": text after the closing quote at column " + std::to_string(i + 1) +
          " (a quoted cell ends at its quote; write a quote inside it as \"\")");
    }
    else
    {
      const size_t end = line.find(',', i);
      cell = line.substr(i, end == std::string::npos ? std::string::npos : end - i);
      cell.erase(cell.find_last_not_of(" \t") + 1);
      i = end == std::string::npos ? n : end;
    }
    cells.push_back(cell);
    if (i >= n)
      break;
    if (++i >= n) // past the comma: a line that ends in one has no empty cell after it (as before quoting)
      break;
  }
  return cells;
}
} // namespace lenssim
