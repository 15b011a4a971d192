#include "VideoFile.h"

#include "AtomicFile.h"
#include "LensError.h"

extern "C"
{
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <vector>

namespace lenssim
{
namespace
{
std::string averror(int code)
{
  char buf[AV_ERROR_MAX_STRING_SIZE] = { 0 };
  av_strerror(code, buf, sizeof(buf));
  return buf;
}
} // namespace

struct VideoWriter::Impl
{
  std::string target;
  std::unique_ptr<AtomicFile> file;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* enc = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  std::vector<uint8_t> rgb;
  int width = 0, height = 0, frames = 0;
  bool finished = false;

  void fail(const std::string& what, int code) const
  {
    throw LensError(target + ": video: " + what + " (" + averror(code) + ")");
  }

  // Sends one frame (or the flush, frame = null) and writes what comes out.
  void encode(AVFrame* f)
  {
    int rc = avcodec_send_frame(enc, f);
    if (rc < 0)
      fail("encoding failed", rc);
    while ((rc = avcodec_receive_packet(enc, packet)) >= 0)
    {
      // One frame long (the encoder leaves it 0), so the last frame counts
      // in the stream's duration and players see the right frame rate.
      if (packet->duration == 0)
        packet->duration = 1;
      av_packet_rescale_ts(packet, enc->time_base, stream->time_base);
      packet->stream_index = stream->index;
      const int w = av_interleaved_write_frame(fmt, packet);
      if (w < 0)
        fail("writing failed", w);
    }
    if (rc != AVERROR(EAGAIN) && rc != AVERROR_EOF)
      fail("encoding failed", rc);
  }

  ~Impl()
  {
    sws_freeContext(sws);
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&enc);
    if (fmt)
    {
      if (fmt->pb)
        avio_closep(&fmt->pb);
      avformat_free_context(fmt);
    }
  }
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, int fps)
  : mImpl(std::make_unique<Impl>())
{
  Impl& m = *mImpl;
  m.target = path;
  av_log_set_level(AV_LOG_ERROR); // libx264's settings report is not for users
  if (width < 2 || height < 2 || width % 2 || height % 2 || width > 8192 || height > 8192)
    throw LensError(path + ": video: the frame size must be even, 2 to 8192 pixels a side (got " +
      std::to_string(width) + " x " + std::to_string(height) + ")");
  if (fps < 1 || fps > 240)
    throw LensError(path + ": video: --fps must be 1 to 240");
  m.width = width;
  m.height = height;
  m.file = std::make_unique<AtomicFile>(path);
  const std::string tmp = m.file->temporaryPath();
  int rc = avformat_alloc_output_context2(&m.fmt, nullptr, "mp4", tmp.c_str());
  if (rc < 0 || !m.fmt)
    m.fail("cannot make an MP4 container", rc);
  const AVCodec* codec = avcodec_find_encoder(AV_CODEC_ID_H264);
  if (!codec)
    throw LensError(path + ": video: this FFmpeg has no H.264 encoder (Debian's libavcodec59 brings libx264)");
  m.stream = avformat_new_stream(m.fmt, nullptr);
  m.enc = avcodec_alloc_context3(codec);
  m.frame = av_frame_alloc();
  m.packet = av_packet_alloc();
  if (!m.stream || !m.enc || !m.frame || !m.packet)
    throw LensError(path + ": video: out of memory");
  m.enc->width = width;
  m.enc->height = height;
  m.enc->pix_fmt = AV_PIX_FMT_YUV420P; // what every player decodes
  m.enc->time_base = AVRational{ 1, fps };
  m.enc->framerate = AVRational{ fps, 1 };
  m.enc->gop_size = fps;
  // No B-frames: every frame decodes in order and the MP4 needs no edit list
  // (with them the demuxer dropped the first frame here).
  m.enc->max_b_frames = 0;
  if (m.fmt->oformat->flags & AVFMT_GLOBALHEADER)
    m.enc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  // Near-transparent quality: fine lines and blur must survive the encoding.
  av_opt_set(m.enc->priv_data, "crf", "16", 0);
  av_opt_set(m.enc->priv_data, "preset", "medium", 0);
  if ((rc = avcodec_open2(m.enc, codec, nullptr)) < 0)
    m.fail("cannot open the H.264 encoder", rc);
  if ((rc = avcodec_parameters_from_context(m.stream->codecpar, m.enc)) < 0)
    m.fail("cannot set the stream parameters", rc);
  m.stream->time_base = m.enc->time_base;
  if ((rc = avio_open(&m.fmt->pb, tmp.c_str(), AVIO_FLAG_WRITE)) < 0)
    m.fail("cannot open the file for writing", rc);
  if ((rc = avformat_write_header(m.fmt, nullptr)) < 0)
    m.fail("cannot write the header", rc);
  m.frame->format = m.enc->pix_fmt;
  m.frame->width = width;
  m.frame->height = height;
  if ((rc = av_frame_get_buffer(m.frame, 0)) < 0)
    m.fail("cannot allocate a frame", rc);
  m.sws = sws_getContext(width, height, AV_PIX_FMT_RGB24, width, height, AV_PIX_FMT_YUV420P, SWS_BICUBIC, nullptr,
    nullptr, nullptr);
  if (!m.sws)
    throw LensError(path + ": video: cannot convert RGB to yuv420p");
  m.rgb.resize(static_cast<size_t>(width) * height * 3);
}

VideoWriter::~VideoWriter() = default; // an unfinished video is removed with its temporary file

int VideoWriter::framesWritten() const
{
  return mImpl->frames;
}

void VideoWriter::add(const PlanarImage& p)
{
  Impl& m = *mImpl;
  if (m.finished)
    throw LensError(m.target + ": video: frame added after finish");
  if (p.width != m.width || p.height != m.height || p.channels < 3)
    throw LensError(m.target + ": video: frame " + std::to_string(m.frames) + " is " + std::to_string(p.width) + " x " +
      std::to_string(p.height) + " with " + std::to_string(p.channels) + " channels; expected " +
      std::to_string(m.width) + " x " + std::to_string(m.height) + " RGB");
  for (int r = 0; r < m.height; ++r)
    for (int c = 0; c < m.width; ++c)
      for (int k = 0; k < 3; ++k)
        m.rgb[(static_cast<size_t>(r) * m.width + c) * 3 + k] =
          static_cast<uint8_t>(std::lround(std::clamp(static_cast<double>(p.at(k, r, c)), 0.0, 1.0) * 255));
  int rc = av_frame_make_writable(m.frame);
  if (rc < 0)
    m.fail("frame not writable", rc);
  const uint8_t* src[1] = { m.rgb.data() };
  const int stride[1] = { 3 * m.width };
  sws_scale(m.sws, src, stride, 0, m.height, m.frame->data, m.frame->linesize);
  m.frame->pts = m.frames++;
  m.encode(m.frame);
}

void VideoWriter::finish()
{
  Impl& m = *mImpl;
  if (m.finished)
    return;
  if (m.frames == 0)
    throw LensError(m.target + ": video: no frames");
  m.encode(nullptr);
  int rc = av_write_trailer(m.fmt);
  if (rc < 0)
    m.fail("cannot write the trailer", rc);
  avio_closep(&m.fmt->pb);
  m.finished = true;
  m.file->commit();
}

namespace
{
struct Reader
{
  AVFormatContext* fmt = nullptr;
  AVCodecContext* dec = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  int stream = -1;
  explicit Reader(const std::string& path)
  {
    int rc = avformat_open_input(&fmt, path.c_str(), nullptr, nullptr);
    if (rc < 0)
      throw LensError(path + ": video: cannot open (" + averror(rc) + ")");
    if ((rc = avformat_find_stream_info(fmt, nullptr)) < 0)
      throw LensError(path + ": video: no stream information (" + averror(rc) + ")");
    stream = av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
    if (stream < 0)
      throw LensError(path + ": video: no video stream");
    const AVCodec* codec = avcodec_find_decoder(fmt->streams[stream]->codecpar->codec_id);
    dec = avcodec_alloc_context3(codec);
    avcodec_parameters_to_context(dec, fmt->streams[stream]->codecpar);
    if (!codec || avcodec_open2(dec, codec, nullptr) < 0)
      throw LensError(path + ": video: cannot open a decoder");
    frame = av_frame_alloc();
    packet = av_packet_alloc();
  }
  ~Reader()
  {
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&dec);
    avformat_close_input(&fmt);
  }
  // Calls f(frame) for each decoded frame until f returns false.
  template <typename F>
  void each(F f)
  {
    bool more = true;
    auto drain = [&]() {
      while (more && avcodec_receive_frame(dec, frame) >= 0)
        more = f(frame);
    };
    while (more && av_read_frame(fmt, packet) >= 0)
    {
      if (packet->stream_index == stream)
      {
        // A full decoder (EAGAIN) must hand out frames before it takes the
        // packet; dropping the packet there would lose a frame.
        while (more && avcodec_send_packet(dec, packet) == AVERROR(EAGAIN))
          drain();
        drain();
      }
      av_packet_unref(packet);
    }
    if (more && avcodec_send_packet(dec, nullptr) >= 0)
      drain();
  }
};
} // namespace

VideoInfo probeVideo(const std::string& path)
{
  Reader r(path);
  VideoInfo v;
  v.width = r.dec->width;
  v.height = r.dec->height;
  v.codec = avcodec_get_name(r.dec->codec_id);
  const char* pf = av_get_pix_fmt_name(r.dec->pix_fmt);
  v.pixelFormat = pf ? pf : "?";
  const AVRational fr = r.fmt->streams[r.stream]->avg_frame_rate;
  v.fps = fr.den ? av_q2d(fr) : 0;
  r.each([&](AVFrame*) {
    ++v.frames;
    return true;
  });
  return v;
}

PlanarImage decodeVideoFrame(const std::string& path, int index)
{
  Reader r(path);
  PlanarImage out;
  int k = 0;
  r.each([&](AVFrame* f) {
    if (k++ != index)
      return true;
    SwsContext* s = sws_getContext(f->width, f->height, static_cast<AVPixelFormat>(f->format), f->width, f->height,
      AV_PIX_FMT_RGB24, SWS_BICUBIC, nullptr, nullptr, nullptr);
    std::vector<uint8_t> rgb(static_cast<size_t>(f->width) * f->height * 3);
    uint8_t* dst[1] = { rgb.data() };
    const int stride[1] = { 3 * f->width };
    sws_scale(s, f->data, f->linesize, 0, f->height, dst, stride);
    sws_freeContext(s);
    out = PlanarImage(f->width, f->height, 3);
    for (int y = 0; y < f->height; ++y)
      for (int x = 0; x < f->width; ++x)
        for (int c = 0; c < 3; ++c)
          out.at(c, y, x) = rgb[(static_cast<size_t>(y) * f->width + x) * 3 + c] / 255.0f;
    return false;
  });
  if (out.data.empty())
    throw LensError(path + ": video: has no frame " + std::to_string(index));
  return out;
}
} // namespace lenssim
