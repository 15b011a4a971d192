#include "LensError.h"
#include "TestLenses.h"
#include "VideoFile.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

using namespace lenssim;
namespace fs = std::filesystem;

namespace
{
// A grey picture with a white vertical bar 4 px wide at column x0.
PlanarImage barFrame(int w, int h, int x0)
{
  PlanarImage p(w, h, 3);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < h; ++r)
      for (int i = 0; i < w; ++i)
        p.at(c, r, i) = (i >= x0 && i < x0 + 4) ? 1.0f : 0.25f;
  return p;
}
} // namespace

TEST(VideoFile, WritesH264InMP4ThatDecodesBack)
{
  test::TempDir dir;
  const std::string path = dir.str("pan.mp4");
  {
    VideoWriter v(path, 64, 48, 25);
    for (int k = 0; k < 12; ++k)
      v.add(barFrame(64, 48, 4 + 4 * k));
    EXPECT_FALSE(fs::exists(path)); // written under a temporary name until finished
    v.finish();
    EXPECT_EQ(v.framesWritten(), 12);
  }
  ASSERT_TRUE(fs::exists(path));
  const VideoInfo info = probeVideo(path);
  EXPECT_EQ(info.codec, "h264");
  EXPECT_EQ(info.pixelFormat, "yuv420p");
  EXPECT_EQ(info.width, 64);
  EXPECT_EQ(info.height, 48);
  EXPECT_EQ(info.frames, 12);
  EXPECT_NEAR(info.fps, 25.0, 1e-6);
  // Frame 5: the bar at columns 24..27, the rest grey.
  const PlanarImage f = decodeVideoFrame(path, 5);
  double m = 0, mc = 0;
  for (int i = 0; i < 64; ++i)
  {
    const double v = f.at(1, 24, i) - 0.25;
    m += std::max(0.0, v);
    mc += std::max(0.0, v) * i;
  }
  EXPECT_NEAR(mc / m, 25.5, 0.5);
  EXPECT_NEAR(f.at(1, 24, 50), 0.25, 0.03);
  EXPECT_NEAR(f.at(1, 24, 25), 1.0, 0.05);
}

TEST(VideoFile, RefusesOddSizesAndLeavesNothingUnfinished)
{
  test::TempDir dir;
  EXPECT_THROW(VideoWriter(dir.str("odd.mp4"), 63, 48, 25), LensError);
  EXPECT_THROW(VideoWriter(dir.str("fps.mp4"), 64, 48, 0), LensError);
  {
    VideoWriter v(dir.str("killed.mp4"), 64, 48, 25);
    v.add(barFrame(64, 48, 0));
    EXPECT_THROW(v.add(barFrame(32, 48, 0)), LensError); // wrong size, named
  } // never finished: no file, no temporary left
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 0);
  EXPECT_THROW(probeVideo(dir.str("missing.mp4")), LensError);
}
