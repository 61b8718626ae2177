#include "pipelines/studio/media.hpp"

#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <chrono>
#include <cstdio>
#include <fstream>

#include "base/error.hpp"
#include "pipelines/cli/image_codec.hpp"
#include "pipelines/spec/messages.hpp"

namespace mimic::studio {

namespace fs = std::filesystem;
namespace mp = mimic::pipelines;

std::string VideoInfo::frame_name(std::size_t n) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu.jpg", n);
  return buf;
}

namespace {

// A pipeline that is stopped and released however the scope ends.
struct Pipeline {
  GstElement* pipe = nullptr;
  Pipeline() = default;
  explicit Pipeline(GstElement* p) : pipe(p) {}
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;
  ~Pipeline() { reset(); }
  void reset() {
    if (!pipe) return;
    gst_element_set_state(pipe, GST_STATE_NULL);
    gst_object_unref(pipe);
    pipe = nullptr;
  }
  GstElement* get(const char* name) const {
    GstElement* e = gst_bin_get_by_name(GST_BIN(pipe), name);
    if (e) gst_object_unref(e);  // the bin keeps it alive
    return e;
  }
};

GstElement* parse(const std::string& description) {
  GError* err = nullptr;
  GstElement* p = gst_parse_launch(description.c_str(), &err);
  if (err) {
    std::string why = err->message;
    g_error_free(err);
    if (p) gst_object_unref(p);
    throw Error("cannot build the decoding pipeline (" + why +
                "); are GStreamer's base and good plugins installed (make deps)?");
  }
  return p;
}

// "the reason (the debug detail)" of an ERROR message.
std::string error_text(GstMessage* m) {
  GError* err = nullptr;
  gchar* dbg = nullptr;
  gst_message_parse_error(m, &err, &dbg);
  std::string s = err ? err->message : "error";
  const std::string detail = mp::clean_debug(dbg);
  if (!detail.empty()) s += " (" + detail + ")";
  if (err) g_error_free(err);
  g_free(dbg);
  return s;
}

void check_readable(const std::string& video) {
  std::error_code ec;
  if (!fs::exists(video, ec)) throw Error(video + ": no such file");
  if (fs::is_directory(video, ec)) throw Error(video + ": is a folder, not a video file");
  std::ifstream f(video, std::ios::binary);
  if (!f) throw Error(video + ": cannot be read (permissions?)");
}

cv::Mat sample_bgr(GstSample* s) {
  GstVideoInfo vi;
  if (!gst_video_info_from_caps(&vi, gst_sample_get_caps(s)))
    throw Error("decoded frame without video caps");
  GstBuffer* buf = gst_sample_get_buffer(s);
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) throw Error("cannot map a decoded frame");
  cv::Mat m(GST_VIDEO_INFO_HEIGHT(&vi), GST_VIDEO_INFO_WIDTH(&vi), CV_8UC3, map.data,
            std::size_t(GST_VIDEO_INFO_PLANE_STRIDE(&vi, 0)));
  cv::Mat copy = m.clone();
  gst_buffer_unmap(buf, &map);
  return copy;
}

constexpr const char* kDecode =
    "filesrc name=src ! decodebin name=dec ! videoconvert ! video/x-raw,format=BGR ";

}  // namespace

VideoInfo index_video(const std::string& video, const fs::path& work_dir, PreviewCodec codec,
                      const ProgressFn& progress) {
  check_readable(video);
  VideoInfo info;
  info.path = video;
  info.frames_dir = work_dir / "frames";
  info.copy = work_dir / (codec == PreviewCodec::h264 ? "video.mp4" : "video.webm");
  info.copy_type = codec == PreviewCodec::h264 ? "video/mp4" : "video/webm";
  fs::create_directories(info.frames_dir);
  const fs::path copy_part = info.copy.string() + ".part";
  // The browser's copy, a key frame at least every 15 frames so that seeking in the page is
  // quick: H.264 in MP4 (x264's fastest preset: several times faster than VP8 here, and Debian's
  // Chromium plays it), or VP8 in WebM, which every Chromium build plays.
  const char* encoder =
      codec == PreviewCodec::h264
          ? "x264enc speed-preset=ultrafast bframes=0 key-int-max=15 ! mp4mux faststart=true"
          : "vp8enc deadline=1 cpu-used=16 threads=2 keyframe-max-dist=15 "
            "target-bitrate=1000000 end-usage=cbr ! webmmux";
  Pipeline p(parse(std::string(kDecode) +
                   "! tee name=t t. ! queue max-size-buffers=8 ! appsink name=frames sync=false "
                   "max-buffers=8 t. ! queue ! videoconvert ! " +
                   encoder + " ! filesink name=copy"));
  g_object_set(p.get("src"), "location", video.c_str(), nullptr);
  g_object_set(p.get("copy"), "location", copy_part.c_str(), nullptr);
  auto* sink = GST_APP_SINK(p.get("frames"));
  GstBus* bus = gst_element_get_bus(p.pipe);
  std::unique_ptr<GstBus, void (*)(GstBus*)> bus_ref(bus, [](GstBus* b) { gst_object_unref(b); });
  auto fail = [&](const std::string& why) -> Error {
    return Error(video + ": GStreamer cannot decode it: " + why);
  };
  auto drain_bus = [&](bool& eos) {
    while (GstMessage* m =
               gst_bus_pop_filtered(bus, GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS))) {
      if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
        const std::string why = error_text(m);
        gst_message_unref(m);
        throw fail(why);
      }
      eos = true;
      gst_message_unref(m);
    }
  };
  bool eos = false;
  if (gst_element_set_state(p.pipe, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    drain_bus(eos);
    throw fail("the pipeline could not start");
  }
  auto last_progress = std::chrono::steady_clock::now();
  std::int64_t last_pts = -1;
  for (;;) {
    GstSample* s = gst_app_sink_try_pull_sample(sink, 50 * GST_MSECOND);
    if (s) {
      std::unique_ptr<GstSample, void (*)(GstSample*)> ref(
          s, [](GstSample* x) { gst_sample_unref(x); });
      const cv::Mat bgr = sample_bgr(s);
      const std::size_t n = info.times.size();
      if (n == 0) {
        info.width = bgr.cols;
        info.height = bgr.rows;
        GstVideoInfo vi;
        if (gst_video_info_from_caps(&vi, gst_sample_get_caps(s)) && vi.fps_d > 0 && vi.fps_n > 0)
          info.fps = double(vi.fps_n) / vi.fps_d;
      } else if (bgr.cols != info.width || bgr.rows != info.height) {
        throw Error(video + ": the frame size changes at frame " + std::to_string(n) + " (" +
                    std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " after " +
                    std::to_string(info.width) + "x" + std::to_string(info.height) +
                    "); the studio needs one size");
      }
      GstBuffer* buf = gst_sample_get_buffer(s);
      std::int64_t pts = GST_BUFFER_PTS_IS_VALID(buf) ? std::int64_t(GST_BUFFER_PTS(buf)) : -1;
      if (pts < 0)
        throw Error(video + ": frame " + std::to_string(n) +
                    " has no timestamp; the studio needs the frames' times");
      if (pts <= last_pts)
        throw Error(video + ": frame " + std::to_string(n) + "'s time does not increase");
      last_pts = pts;
      info.pts_ns.push_back(pts);
      info.times.push_back(double(pts) / double(GST_SECOND));
      const std::vector<unsigned char> jpeg = cli::encode_jpeg(bgr, 92);
      std::ofstream out(info.frames_dir / VideoInfo::frame_name(n), std::ios::binary);
      out.write(reinterpret_cast<const char*>(jpeg.data()), std::streamsize(jpeg.size()));
      if (!out)
        throw Error((info.frames_dir / VideoInfo::frame_name(n)).string() +
                    ": cannot write (disk full?)");
    }
    drain_bus(eos);
    if (!s && eos && gst_app_sink_is_eos(sink)) break;
    const auto now = std::chrono::steady_clock::now();
    if (progress && now - last_progress > std::chrono::milliseconds(200)) {
      last_progress = now;
      gint64 pos = 0, dur = 0;
      double f = 0;
      if (gst_element_query_position(p.pipe, GST_FORMAT_TIME, &pos) &&
          gst_element_query_duration(p.pipe, GST_FORMAT_TIME, &dur) && dur > 0)
        f = std::min(1.0, double(pos) / double(dur));
      if (!progress(f)) throw Error(video + ": stopped");
    }
  }
  p.reset();
  if (info.times.empty())
    throw Error(video + ": no video in the file (GStreamer decoded no frame)");
  std::error_code ec;
  fs::rename(copy_part, info.copy, ec);
  if (ec) throw Error(info.copy.string() + ": " + ec.message());
  return info;
}

struct FrameSource::Impl {
  VideoInfo info;
  std::mutex mutex;
  Pipeline seeker;
  bool paused = false;

  void start() {
    seeker.pipe = parse(std::string(kDecode) + "! appsink name=s sync=false max-buffers=1");
    g_object_set(seeker.get("src"), "location", info.path.c_str(), nullptr);
    if (gst_element_set_state(seeker.pipe, GST_STATE_PAUSED) == GST_STATE_CHANGE_FAILURE ||
        gst_element_get_state(seeker.pipe, nullptr, nullptr, 20 * GST_SECOND) !=
            GST_STATE_CHANGE_SUCCESS)
      throw Error(info.path + ": cannot open it again for exact frames");
    paused = true;
  }

  // By an accurate seek; an empty Mat when the decoder gives another frame.
  cv::Mat by_seek(std::size_t n) {
    if (!paused) start();
    if (!gst_element_seek_simple(seeker.pipe, GST_FORMAT_TIME,
                                 GstSeekFlags(GST_SEEK_FLAG_FLUSH | GST_SEEK_FLAG_ACCURATE),
                                 info.pts_ns[n]))
      return {};
    if (gst_element_get_state(seeker.pipe, nullptr, nullptr, 20 * GST_SECOND) ==
        GST_STATE_CHANGE_FAILURE)
      return {};
    GstSample* s = gst_app_sink_try_pull_preroll(GST_APP_SINK(seeker.get("s")), 20 * GST_SECOND);
    if (!s) return {};
    std::unique_ptr<GstSample, void (*)(GstSample*)> ref(s,
                                                         [](GstSample* x) { gst_sample_unref(x); });
    GstBuffer* buf = gst_sample_get_buffer(s);
    if (!GST_BUFFER_PTS_IS_VALID(buf) || std::int64_t(GST_BUFFER_PTS(buf)) != info.pts_ns[n])
      return {};
    return sample_bgr(s);
  }

  // By decoding from the start and counting (slow, always exact).
  cv::Mat by_counting(std::size_t n) {
    Pipeline p(parse(std::string(kDecode) + "! appsink name=s sync=false max-buffers=2"));
    g_object_set(p.get("src"), "location", info.path.c_str(), nullptr);
    gst_element_set_state(p.pipe, GST_STATE_PLAYING);
    auto* sink = GST_APP_SINK(p.get("s"));
    for (std::size_t i = 0;; ++i) {
      GstSample* s = gst_app_sink_try_pull_sample(sink, 20 * GST_SECOND);
      if (!s) throw Error(info.path + ": frame " + std::to_string(n) + " could not be decoded");
      std::unique_ptr<GstSample, void (*)(GstSample*)> ref(
          s, [](GstSample* x) { gst_sample_unref(x); });
      if (i == n) return sample_bgr(s);
    }
  }
};

struct FrameScanner::Impl {
  std::string path;
  Pipeline p;
};

FrameScanner::FrameScanner(const VideoInfo& info) : impl_(std::make_unique<Impl>()) {
  impl_->path = info.path;
  impl_->p.pipe = parse(std::string(kDecode) + "! appsink name=s sync=false max-buffers=4");
  g_object_set(impl_->p.get("src"), "location", info.path.c_str(), nullptr);
  if (gst_element_set_state(impl_->p.pipe, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE)
    throw Error(info.path + ": cannot decode it again");
}
FrameScanner::~FrameScanner() = default;

cv::Mat FrameScanner::next() {
  GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(impl_->p.get("s")), 20 * GST_SECOND);
  if (!s) throw Error(impl_->path + ": frame " + std::to_string(next_) + " could not be decoded");
  std::unique_ptr<GstSample, void (*)(GstSample*)> ref(s,
                                                       [](GstSample* x) { gst_sample_unref(x); });
  ++next_;
  return sample_bgr(s);
}

FrameSource::FrameSource(const VideoInfo& info) : impl_(std::make_unique<Impl>()) {
  impl_->info = info;
}
FrameSource::~FrameSource() = default;

cv::Mat FrameSource::frame(std::size_t n) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (n >= impl_->info.times.size())
    throw Error("frame " + std::to_string(n) + " is past the last frame (" +
                std::to_string(impl_->info.times.size() - 1) + ")");
  cv::Mat m = impl_->by_seek(n);
  if (m.empty()) m = impl_->by_counting(n);
  return m;
}

}  // namespace mimic::studio
