#pragma once
// H.264 video in MP4 through FFmpeg's libraries (libavformat, libavcodec
// with Debian's libx264, libswscale): frames every player opens (yuv420p,
// even sizes). Written under a temporary name and renamed on finish(), like
// every output. No VTK: Debian's VTK has no FFMPEG writer.
#include "ImageFile.h"

#include <memory>
#include <string>

namespace lenssim
{
class VideoWriter
{
public:
  // width and height must be even (yuv420p); fps 1 to 240.
  VideoWriter(const std::string& path, int width, int height, int fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // One frame: a picture (row 0 at the top) with 3 channels of sRGB-encoded
  // values in [0, 1], the writer's size.
  void add(const PlanarImage& srgb);
  // Flushes the encoder, writes the trailer and renames the file into place.
  void finish();
  int framesWritten() const;

private:
  struct Impl;
  std::unique_ptr<Impl> mImpl;
};

// What a video file holds, read back through libavformat/libavcodec (tests,
// and a check after writing): size, frame count, codec name, pixel format.
struct VideoInfo
{
  int width = 0, height = 0, frames = 0;
  double fps = 0;
  std::string codec, pixelFormat;
};
VideoInfo probeVideo(const std::string& path);
// The decoded frame `index` as an sRGB picture in [0, 1] (tests).
PlanarImage decodeVideoFrame(const std::string& path, int index);
} // namespace lenssim
