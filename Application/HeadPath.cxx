#include "HeadPath.h"

#include "CsvLine.h"
#include "LensError.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace lenssim
{
HeadPose HeadPath::at(double t) const
{
  if (t <= keys.front().timeS)
    return keys.front();
  if (t >= keys.back().timeS)
    return keys.back();
  const auto it = std::upper_bound(keys.begin(), keys.end(), t, [](double v, const HeadPose& k) { return v < k.timeS; });
  const HeadPose& b = *it;
  const HeadPose& a = *(it - 1);
  const double f = (t - a.timeS) / (b.timeS - a.timeS);
  HeadPose p;
  p.timeS = t;
  p.yawDeg = a.yawDeg + f * (b.yawDeg - a.yawDeg);
  p.pitchDeg = a.pitchDeg + f * (b.pitchDeg - a.pitchDeg);
  p.rollDeg = a.rollDeg + f * (b.rollDeg - a.rollDeg);
  p.hasEye = a.hasEye;
  for (int k = 0; k < 3; ++k)
    p.eye[k] = a.eye[k] + f * (b.eye[k] - a.eye[k]);
  return p;
}

HeadPath readHeadPath(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
    throw LensError(path + ": cannot open the head path");
  HeadPath p;
  std::string line;
  int lineNo = 0;
  std::vector<std::string> header;
  bool versioned = false;
  static const std::vector<std::string> required = { "time_s", "yaw_deg", "pitch_deg", "roll_deg" };
  static const std::vector<std::string> eyeCols = { "eye_x_m", "eye_y_m", "eye_z_m" };
  std::vector<int> col(7, -1);
  while (std::getline(in, line))
  {
    ++lineNo;
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    const std::string where = path + ": line " + std::to_string(lineNo);
    if (line.rfind("# lenssim-path", 0) == 0)
    {
      if (line != "# lenssim-path 1")
        throw LensError(where + ": unsupported path format '" + line.substr(2) + "' (this build reads lenssim-path 1)");
      versioned = true;
      continue;
    }
    if (line.empty() || line[0] == '#')
      continue;
    const std::vector<std::string> cells = splitCsvLine(line);
    if (header.empty())
    {
      if (!versioned)
        throw LensError(where + ": expected the first line '# lenssim-path 1'");
      header = cells;
      for (size_t k = 0; k < required.size(); ++k)
      {
        auto it = std::find(header.begin(), header.end(), required[k]);
        if (it == header.end())
          throw LensError(where + ": the header lacks column '" + required[k] +
            "' (expected time_s, yaw_deg, pitch_deg, roll_deg and optionally eye_x_m, eye_y_m, eye_z_m)");
        col[k] = static_cast<int>(it - header.begin());
      }
      int eyes = 0;
      for (size_t k = 0; k < eyeCols.size(); ++k)
      {
        auto it = std::find(header.begin(), header.end(), eyeCols[k]);
        if (it != header.end())
        {
          col[4 + k] = static_cast<int>(it - header.begin());
          ++eyes;
        }
      }
      if (eyes != 0 && eyes != 3)
        throw LensError(where + ": give all three of eye_x_m, eye_y_m, eye_z_m or none");
      continue;
    }
    HeadPose k;
    double v[7] = { 0, 0, 0, 0, 0, 0, 0 };
    for (int c = 0; c < 7; ++c)
    {
      if (col[c] < 0)
        continue;
      const std::string name = c < 4 ? required[c] : eyeCols[c - 4];
      if (col[c] >= static_cast<int>(cells.size()))
        throw LensError(where + ": missing column '" + name + "'");
      char* end = nullptr;
      v[c] = std::strtod(cells[col[c]].c_str(), &end);
      if (cells[col[c]].empty() || *end != '\0' || !std::isfinite(v[c]))
        throw LensError(where + ": column '" + name + "': expected a number, found '" + cells[col[c]] + "'");
    }
    k.timeS = v[0];
    k.yawDeg = v[1];
    k.pitchDeg = v[2];
    k.rollDeg = v[3];
    k.hasEye = col[4] >= 0;
    for (int e = 0; e < 3; ++e)
      k.eye[e] = v[4 + e];
    if (std::abs(k.pitchDeg) >= 89)
      throw LensError(where + ": column 'pitch_deg': expected -89 to 89 degrees, found " + cells[col[2]]);
    if (!p.keys.empty() && !(k.timeS > p.keys.back().timeS))
      throw LensError(where + ": column 'time_s': times must increase (" + cells[col[0]] + " follows " +
        std::to_string(p.keys.back().timeS) + ")");
    p.keys.push_back(k);
  }
  if (p.keys.size() < 2)
    throw LensError(path + ": a head path needs at least two poses, found " + std::to_string(p.keys.size()));
  if (p.duration() > 3600)
    throw LensError(path + ": the path lasts " + std::to_string(p.duration()) + " s; the limit is one hour");
  return p;
}
} // namespace lenssim
