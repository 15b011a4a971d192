#include "HeadPath.h"
#include "LensError.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <fstream>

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
