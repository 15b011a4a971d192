#pragma once
// A head path (Documentation/Application.md, "Head paths"): key poses of the
// head over time, interpolated linearly. The head turns about the eye's
// centre of rotation (the camera); the lens turns with it. The same file
// format serves `render --path` and, later, recorded sessions.
//
//   # lenssim-path 1
//   time_s,yaw_deg,pitch_deg,roll_deg[,eye_x_m,eye_y_m,eye_z_m]
//   0,0,0,0
//   1,8,0,0
//
// Angles are relative to the starting view (the scene's, or --eye/--look):
// yaw about the vertical, positive to the left; pitch about the head's
// horizontal axis, positive up; roll about the line of sight, positive
// counter-clockwise as the wearer sees it. The eye columns, when present,
// place the centre of rotation in the scene (metres).
#include <string>
#include <vector>

namespace lenssim
{
struct HeadPose
{
  double timeS = 0;
  double yawDeg = 0, pitchDeg = 0, rollDeg = 0;
  bool hasEye = false;
  double eye[3] = { 0, 0, 0 };
};

struct HeadPath
{
  std::vector<HeadPose> keys; // strictly increasing times
  double duration() const { return keys.back().timeS - keys.front().timeS; }
  // The pose at time t (clamped to the path), interpolated linearly.
  HeadPose at(double timeS) const;
};

// Reads and checks a path file; errors name the file, line and column.
HeadPath readHeadPath(const std::string& path);
} // namespace lenssim
