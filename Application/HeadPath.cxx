#include "HeadPath.h"

#include "LensSimVersion.h"

#include <vtkCamera.h>
#include <vtkMath.h>
#include <vtkNew.h>

#include <filesystem>
#include <random>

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
  while (readTextLine(in, line, lineNo))
  {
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
    const std::vector<std::string> cells = splitCsvLine(line, where);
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
    throw LensError(path + ": the path lasts " + messageNumber(p.duration()) + " s; the limit is one hour");
  return p;
}

CameraPose cameraPoseOf(vtkCamera* cam)
{
  CameraPose p;
  cam->GetPosition(p.position);
  cam->GetFocalPoint(p.focal);
  cam->GetViewUp(p.up);
  return p;
}

void applyHeadPose(vtkCamera* cam, const CameraPose& start, const HeadPose& pose)
{
  double pos[3] = { start.position[0], start.position[1], start.position[2] };
  if (pose.hasEye)
    for (int k = 0; k < 3; ++k)
      pos[k] = pose.eye[k];
  // Yaw about the world's vertical (+y) through the eye's centre of
  // rotation, whatever the starting view's pitch; then pitch and roll
  // about the head's own axes.
  const double th = pose.yawDeg * M_PI / 180, c = std::cos(th), s = std::sin(th);
  const double dir[3] = { start.focal[0] - start.position[0], start.focal[1] - start.position[1],
    start.focal[2] - start.position[2] };
  cam->SetPosition(pos);
  cam->SetFocalPoint(pos[0] + c * dir[0] + s * dir[2], pos[1] + dir[1], pos[2] - s * dir[0] + c * dir[2]);
  cam->SetViewUp(c * start.up[0] + s * start.up[2], start.up[1], -s * start.up[0] + c * start.up[2]);
  cam->Pitch(pose.pitchDeg);
  cam->Roll(pose.rollDeg);
  cam->OrthogonalizeViewUp();
}

void shiftSideways(vtkCamera* cam, double metres)
{
  double d[3], up[3], x[3], p[3], fp[3];
  cam->GetDirectionOfProjection(d);
  cam->GetViewUp(up);
  vtkMath::Cross(d, up, x);
  vtkMath::Normalize(x);
  cam->GetPosition(p);
  cam->GetFocalPoint(fp);
  for (int k = 0; k < 3; ++k)
  {
    p[k] += metres * x[k];
    fp[k] += metres * x[k];
  }
  cam->SetPosition(p);
  cam->SetFocalPoint(fp);
}

HeadPose headPoseOf(const CameraPose& start, vtkCamera* cam, double timeS)
{
  auto unit = [](const double a[3], const double b[3], double out[3]) {
    for (int k = 0; k < 3; ++k)
      out[k] = b[k] - a[k];
    vtkMath::Normalize(out);
  };
  double d0[3], d[3], pos[3], focal[3], up[3];
  unit(start.position, start.focal, d0);
  cam->GetPosition(pos);
  cam->GetFocalPoint(focal);
  cam->GetViewUp(up);
  unit(pos, focal, d);
  HeadPose p;
  p.timeS = timeS;
  auto azimuth = [](const double v[3]) { return std::atan2(-v[0], -v[2]) * 180 / M_PI; };
  auto elevation = [](const double v[3]) { return std::asin(std::clamp(v[1], -1.0, 1.0)) * 180 / M_PI; };
  p.yawDeg = std::remainder(azimuth(d) - azimuth(d0), 360.0);
  p.pitchDeg = elevation(d) - elevation(d0);
  p.hasEye = true;
  std::copy(pos, pos + 3, p.eye);
  // Roll: the signed angle, about the line of sight, from the view-up that
  // yaw and pitch alone give to the camera's.
  vtkNew<vtkCamera> probe;
  applyHeadPose(probe, start, p);
  double u0[3];
  probe->GetViewUp(u0);
  double cr[3];
  vtkMath::Cross(u0, up, cr);
  const double r = std::atan2(vtkMath::Dot(cr, d), vtkMath::Dot(u0, up)) * 180 / M_PI;
  // vtkCamera's Roll turns the other way round for some conventions: keep
  // the sign that reproduces the camera.
  for (double sign : { 1.0, -1.0 })
  {
    p.rollDeg = sign * r;
    applyHeadPose(probe, start, p);
    double u1[3];
    probe->GetViewUp(u1);
    if (vtkMath::Distance2BetweenPoints(u1, up) < 1e-12)
      break;
  }
  return p;
}

SessionRecorder::SessionRecorder(const std::string& path, const std::string& commandLine, const std::string& notes)
  : mPath(path), mPartial(path + ".partial"), mOut(std::make_unique<std::ofstream>(mPartial))
{
  if (!*mOut)
    throw LensError(path + ": cannot write the session (" + mPartial + ")");
  *mOut << "# lenssim-path 1\n# session recorded by lenssim " LENSSIM_VERSION "\n# command: " << commandLine << "\n";
  if (!notes.empty())
    *mOut << notes;
  *mOut << "time_s,yaw_deg,pitch_deg,roll_deg,eye_x_m,eye_y_m,eye_z_m,lens,method,event\n";
  mOut->flush();
}

SessionRecorder::~SessionRecorder()
{
  try
  {
    close();
  }
  catch (...)
  {
  }
}

void SessionRecorder::row(const HeadPose& pose, const std::string& lens, const std::string& method, const std::string& event)
{
  if (!mOut)
    return;
  // Times strictly increase, as the path format requires.
  const double t = std::max(pose.timeS, mLastTime + 1e-6);
  mLastTime = t;
  auto cell = [](std::string s) {
    std::replace(s.begin(), s.end(), ',', ';');
    return s;
  };
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,", t, pose.yawDeg, pose.pitchDeg, pose.rollDeg,
    pose.eye[0], pose.eye[1], pose.eye[2]);
  *mOut << buf << cell(lens) << "," << cell(method) << "," << cell(event) << "\n";
  mOut->flush();
}

void SessionRecorder::close()
{
  if (!mOut)
    return;
  mOut->close();
  mOut.reset();
  std::error_code ec;
  std::filesystem::rename(mPartial, mPath, ec);
  if (ec)
    throw LensError(mPath + ": the session could not be moved into place (" + ec.message() + "); it is in " + mPartial);
}

bool blindLensAIsFirst(unsigned long long seed)
{
  std::mt19937_64 rng(seed);
  return (rng() >> 63) == 0;
}
} // namespace lenssim
