#include "ZemaxPSF.h"

#include "CsvLine.h"
#include "LensError.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <regex>
#include <sstream>

namespace lenssim
{
namespace
{
// UTF-16 (either byte order, with or without BOM) to 8-bit text; characters
// beyond ASCII (the micro sign) become '?', enough for this header.
std::string toNarrow(const std::string& bytes)
{
  const bool le = bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0xFF &&
    static_cast<unsigned char>(bytes[1]) == 0xFE;
  const bool be = bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0xFE &&
    static_cast<unsigned char>(bytes[1]) == 0xFF;
  // Without a BOM, many NUL bytes at odd positions mean UTF-16LE.
  size_t nulOdd = 0;
  for (size_t i = 1; i < std::min<size_t>(bytes.size(), 400); i += 2)
  {
    nulOdd += bytes[i] == '\0';
  }
  const bool le16 = le || (!be && nulOdd > 50);
  if (!le16 && !be)
  {
    return bytes;
  }
  std::string out;
  out.reserve(bytes.size() / 2);
  for (size_t i = (le || be) ? 2 : 0; i + 1 < bytes.size(); i += 2)
  {
    unsigned lo = static_cast<unsigned char>(bytes[i]);
    unsigned hi = static_cast<unsigned char>(bytes[i + 1]);
    unsigned cp = le16 ? (lo | (hi << 8)) : (hi | (lo << 8));
    out.push_back(cp < 128 ? static_cast<char>(cp) : '?');
  }
  return out;
}

double unitToMm(const std::string& unit)
{
  std::string u;
  for (char ch : unit)
  {
    u.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(ch))));
  }
  if (u == "mm" || u == "millimeters")
    return 1.0;
  if (u == "cm" || u == "centimeters")
    return 10.0;
  if (u == "m" || u == "meters")
    return 1000.0;
  if (u == "in" || u == "inches")
    return 25.4;
  // "um", "µm" (micro sign mangled to "?m" or its UTF-8 bytes), "microns"
  return 1e-3;
}
} // namespace

bool looksLikeZemaxListing(const std::string& bytes)
{
  const std::string text = toNarrow(bytes.substr(0, 2048));
  return text.find("FFT PSF") != std::string::npos || text.find("Data spacing is") != std::string::npos;
}

PSFImage parseZemaxListing(const std::string& bytes, const std::string& label)
{
  const std::string text = toNarrow(bytes);
  std::istringstream in(text);
  std::string line;
  double spacing = -1.0;
  int gridW = -1, gridH = -1, centreRow = -1, centreCol = -1;
  std::vector<std::vector<double>> rows;
  const std::regex spacingRe(R"(Data spacing is\s+([0-9.eE+-]+)\s*(\S+?)\.?\s*$)");
  const std::regex gridRe(R"(Image grid size\s*:\s*(\d+)\s*by\s*(\d+))");
  const std::regex centreRe(R"(Center point is\s*:\s*row\s*(\d+)\s*,\s*column\s*(\d+))");
  bool headerDone = false;
  int lineNo = 0;
  while (readTextLine(in, line, lineNo))
  {
    std::smatch m;
    if (!headerDone)
    {
      if (std::regex_search(line, m, spacingRe))
      {
        spacing = std::atof(m[1].str().c_str()) * unitToMm(m[2].str());
        continue;
      }
      if (std::regex_search(line, m, gridRe))
      {
        gridW = std::atoi(m[1].str().c_str());
        gridH = std::atoi(m[2].str().c_str());
        continue;
      }
      if (std::regex_search(line, m, centreRe))
      {
        centreRow = std::atoi(m[1].str().c_str());
        centreCol = std::atoi(m[2].str().c_str());
        continue;
      }
    }
    // A data row: only numbers. Header lines hold words.
    std::istringstream ls(line);
    std::vector<double> values;
    std::string tok;
    bool numeric = true;
    while (ls >> tok)
    {
      char* end = nullptr;
      double v = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0')
      {
        numeric = false;
        break;
      }
      values.push_back(v);
    }
    if (numeric && !values.empty() && gridW > 0 && static_cast<int>(values.size()) == gridW)
    {
      headerDone = true;
      rows.push_back(std::move(values));
    }
    else if (headerDone && numeric && !values.empty())
    {
      throw LensError(label + ": Zemax listing line " + std::to_string(lineNo) + " has " +
        std::to_string(values.size()) + " values, expected " + std::to_string(gridW) +
        " (the header's image grid size)");
    }
  }
  if (spacing <= 0.0 || !std::isfinite(spacing))
  {
    throw LensError(label + ": Zemax listing has no 'Data spacing is ...' line with a positive spacing");
  }
  if (gridW <= 0 || gridH <= 0 || gridW > kMaxImageDimension || gridH > kMaxImageDimension)
  {
    throw LensError(label + ": Zemax listing has no valid 'Image grid size: W by H' line");
  }
  if (static_cast<int>(rows.size()) != gridH)
  {
    throw LensError(label + ": Zemax listing has " + std::to_string(rows.size()) +
      " data rows, expected " + std::to_string(gridH) + " (the header's image grid size)");
  }
  // Zemax puts the centre at row N/2+1, column N/2+1 (1-based) when absent.
  if (centreRow < 0)
    centreRow = gridH / 2 + 1;
  if (centreCol < 0)
    centreCol = gridW / 2 + 1;
  if (centreRow < 1 || centreRow > gridH || centreCol < 1 || centreCol > gridW)
  {
    throw LensError(label + ": Zemax listing's centre point (row " + std::to_string(centreRow) +
      ", column " + std::to_string(centreCol) + ") lies outside its grid");
  }
  const int cr = centreRow - 1, cc = centreCol - 1;
  const int halfH = std::max(cr, gridH - 1 - cr);
  const int halfW = std::max(cc, gridW - 1 - cc);
  PSFImage psf(2 * halfW + 1, 2 * halfH + 1, 1);
  for (int r = 0; r < gridH; ++r)
  {
    for (int c = 0; c < gridW; ++c)
    {
      psf.at(0, r - cr + halfH, c - cc + halfW) = static_cast<float>(rows[r][c]);
    }
  }
  psf.spacingMm = spacing;
  return psf;
}

} // namespace lenssim
