#pragma once
// One line of the simple CSV files lenssim reads (power maps, head paths):
// comma-separated cells, blanks around each cell trimmed, no quoting.
#include <sstream>
#include <string>
#include <vector>

namespace lenssim
{
inline std::vector<std::string> splitCsvLine(const std::string& line)
{
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ','))
  {
    cell.erase(0, cell.find_first_not_of(" \t"));
    cell.erase(cell.find_last_not_of(" \t") + 1);
    cells.push_back(cell);
  }
  return cells;
}
} // namespace lenssim
