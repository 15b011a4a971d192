#include "HeadPath.h"
#include "LensError.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>
#include <vtkCamera.h>
#include <vtkNew.h>

using namespace lenssim;

namespace
{
std::string errorOf(const std::string& path)
{
  try
  {
    readHeadPath(path);
  }
  catch (const LensError& e)
  {
    return e.what();
  }
  return "";
}
} // namespace

TEST(HeadPath, ReadsAndInterpolatesPoses)
{
  test::TempDir dir;
  std::ofstream(dir.str("p.csv")) << "# lenssim-path 1\n# a comment\ntime_s,yaw_deg,pitch_deg,roll_deg,eye_x_m,eye_y_m,eye_z_m\n"
                                     "0,0,0,0,0,0,0\n2,10,-4,2,0.1,0,0\r\n";
  const HeadPath p = readHeadPath(dir.str("p.csv"));
  ASSERT_EQ(p.keys.size(), 2u);
  EXPECT_EQ(p.duration(), 2.0);
  const HeadPose mid = p.at(0.5);
  EXPECT_DOUBLE_EQ(mid.yawDeg, 2.5);
  EXPECT_DOUBLE_EQ(mid.pitchDeg, -1.0);
  EXPECT_DOUBLE_EQ(mid.rollDeg, 0.5);
  EXPECT_TRUE(mid.hasEye);
  EXPECT_DOUBLE_EQ(mid.eye[0], 0.025);
  EXPECT_DOUBLE_EQ(p.at(-1).yawDeg, 0.0); // clamped to the path
  EXPECT_DOUBLE_EQ(p.at(9).yawDeg, 10.0);
  // Without eye columns the pose keeps the starting eye.
  std::ofstream(dir.str("q.csv")) << "# lenssim-path 1\nroll_deg,time_s,yaw_deg,pitch_deg\n0,0,0,0\n0,1,5,0\n";
  const HeadPath q = readHeadPath(dir.str("q.csv"));
  EXPECT_FALSE(q.at(0.5).hasEye);
  EXPECT_DOUBLE_EQ(q.at(0.5).yawDeg, 2.5); // columns found by name, in any order
  // Saved by a spreadsheet as "CSV UTF-8": a byte order mark before the
  // version line, \r\n, quoted cells.
  std::ofstream(dir.str("excel.csv")) << "\xEF\xBB\xBF# lenssim-path 1\r\n\"time_s\",\"yaw_deg\",pitch_deg,roll_deg\r\n"
                                         "0,0,0,0\r\n\"1\",\"5\",0,0\r\n";
  EXPECT_DOUBLE_EQ(readHeadPath(dir.str("excel.csv")).at(0.5).yawDeg, 2.5);
}

TEST(HeadPath, BadFilesNameFileLineAndColumn)
{
  test::TempDir dir;
  const struct
  {
    const char* text;
    const char* expect;
  } cases[] = {
    { "time_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n1,1,0,0\n", "line 1: expected the first line '# lenssim-path 1'" },
    { "# lenssim-path 2\n", "unsupported path format 'lenssim-path 2'" },
    { "# lenssim-path 1\ntime_s,yaw_deg,roll_deg\n", "lacks column 'pitch_deg'" },
    { "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg,eye_x_m\n", "all three of eye_x_m" },
    { "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n1,x,0,0\n", "line 4: column 'yaw_deg': expected a number, found 'x'" },
    { "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n0,1,0,0\n", "line 4: column 'time_s': times must increase" },
    { "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n1,0,95,0\n", "column 'pitch_deg': expected -89 to 89" },
    { "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n", "at least two poses, found 1" },
    { "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n1,0\n", "line 4: missing column 'pitch_deg'" },
  };
  int i = 0;
  for (const auto& c : cases)
  {
    const std::string path = dir.str("bad" + std::to_string(i++) + ".csv");
    std::ofstream(path) << c.text;
    const std::string msg = errorOf(path);
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.expect), std::string::npos) << c.text << " -> " << msg;
  }
  EXPECT_NE(errorOf(dir.str("missing.csv")).find("cannot open the head path"), std::string::npos);
}

TEST(HeadPath, APoseRecordedFromACameraPutsAnotherCameraThere)
{
  // A starting view that looks down a little (as builtin:grid's does), then
  // what `view` does to the camera: yaw and pitch about the camera's own
  // axes (which bring roll with them), a walk.
  vtkNew<vtkCamera> cam;
  cam->SetPosition(0, 0, 0);
  cam->SetFocalPoint(0, -0.25, -1);
  cam->SetViewUp(0, 1, 0);
  cam->OrthogonalizeViewUp();
  const CameraPose start = cameraPoseOf(cam);
  const double moves[][3] = { { 3, 0, 0 }, { 0, -2, 0 }, { 7.5, 4, 0 }, { -20, 10, 0.3 } };
  for (const auto& m : moves)
  {
    cam->Yaw(m[0]);
    cam->Pitch(m[1]);
    cam->OrthogonalizeViewUp();
    double p[3], f[3];
    cam->GetPosition(p);
    cam->GetFocalPoint(f);
    p[2] -= m[2];
    f[2] -= m[2];
    cam->SetPosition(p);
    cam->SetFocalPoint(f);
    const HeadPose pose = headPoseOf(start, cam, 1.0);
    vtkNew<vtkCamera> replay;
    applyHeadPose(replay, start, pose);
    double d1[3], d2[3], u1[3], u2[3], p1[3], p2[3];
    cam->GetDirectionOfProjection(d1);
    replay->GetDirectionOfProjection(d2);
    cam->GetViewUp(u1);
    replay->GetViewUp(u2);
    cam->GetPosition(p1);
    replay->GetPosition(p2);
    for (int k = 0; k < 3; ++k)
    {
      EXPECT_NEAR(d1[k], d2[k], 1e-9);
      EXPECT_NEAR(u1[k], u2[k], 1e-9);
      EXPECT_NEAR(p1[k], p2[k], 1e-12);
    }
  }
}

TEST(HeadPath, ASessionFileIsAPathWithEventsAndBlindAssignmentIsReproducible)
{
  const std::string path = (std::filesystem::temp_directory_path() / ("lenssim-session-" + std::to_string(getpid()) + ".csv")).string();
  {
    SessionRecorder rec(path, "test", "# seed: 42\n");
    HeadPose p;
    p.hasEye = true;
    for (int i = 0; i < 4; ++i)
    {
      p.timeS = 0.1 * i;
      p.yawDeg = 2.0 * i;
      p.pitchDeg = -1.0 * i;
      rec.row(p, "lens 1", "fft", i == 2 ? "rating 7" : "");
    }
    rec.row(p, "lens 2", "fft", "toggle lens 2"); // same time as the last: nudged later
    EXPECT_TRUE(std::filesystem::exists(path + ".partial"));
  }
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  const HeadPath h = readHeadPath(path);
  ASSERT_EQ(h.keys.size(), 5u);
  EXPECT_DOUBLE_EQ(h.keys[3].yawDeg, 6.0);
  EXPECT_DOUBLE_EQ(h.keys[3].pitchDeg, -3.0);
  EXPECT_GT(h.keys[4].timeS, h.keys[3].timeS);
  std::filesystem::remove(path);
  // The same seed, the same assignment; over many seeds, both.
  EXPECT_EQ(blindLensAIsFirst(12345), blindLensAIsFirst(12345));
  int first = 0;
  for (unsigned long long s = 0; s < 200; ++s)
    first += blindLensAIsFirst(s) ? 1 : 0;
  EXPECT_GT(first, 60);
  EXPECT_LT(first, 140);
}
