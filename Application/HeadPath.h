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
#include <fstream>
#include <memory>
#include <string>
#include <vector>

class vtkCamera;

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
// Columns beyond the pose (a recorded session's lens, method and event)
// are allowed and ignored here.
HeadPath readHeadPath(const std::string& path);

// A camera's position, focal point and view-up: the starting view a pose
// is relative to.
struct CameraPose
{
  double position[3] = { 0, 0, 0 }, focal[3] = { 0, 0, -1 }, up[3] = { 0, 1, 0 };
};
CameraPose cameraPoseOf(vtkCamera* camera);
// Puts the camera at `pose` relative to `start` (what render --path does:
// yaw about the world's vertical, then pitch and roll about the head's axes;
// the eye columns, when present, place the centre of rotation).
void applyHeadPose(vtkCamera* camera, const CameraPose& start, const HeadPose& pose);
// Moves a camera by `metres` along its own x axis (the head's: right is
// positive), keeping its direction: one eye of a pair from the other, or
// from the cyclopean point.
void shiftSideways(vtkCamera* camera, double metres);
// The inverse: the pose (with the eye's position) that puts a camera from
// `start` where `camera` is now, at time `timeS`.
HeadPose headPoseOf(const CameraPose& start, vtkCamera* camera, double timeS);

// A usability-test session being recorded (`view --record FILE`): the path
// format, one row per frame and one per event, with the lens shown, the
// method, and the event ("rating 7", "seen", "toggle lens 2"). Written to
// FILE.partial row by row (nothing is lost if the session ends abruptly) and
// renamed to FILE when closed.
class SessionRecorder
{
public:
  SessionRecorder(const std::string& path, const std::string& commandLine, const std::string& headerNotes);
  ~SessionRecorder();
  void row(const HeadPose& pose, const std::string& lens, const std::string& method, const std::string& event);
  void close();

private:
  std::string mPath, mPartial;
  std::unique_ptr<std::ofstream> mOut;
  double mLastTime = -1;
};

// Which of the two lenses of `view --compare` is shown as "lens 1" under
// --blind: true when it is lens A (the --lens one), from the logged seed.
bool blindLensAIsFirst(unsigned long long seed);
} // namespace lenssim
