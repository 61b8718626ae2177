#include "pipelines/studio/camera.hpp"

#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <opencv2/core.hpp>
#include <thread>

#include "base/error.hpp"
#include "pipelines/cli/image_codec.hpp"
#include "pipelines/spec/messages.hpp"

namespace mimic::studio {

namespace fs = std::filesystem;

struct Camera::Impl {
  std::string device;
  std::mutex m;           // start and stop, one at a time
  mutable std::mutex jm;  // the picture and the error (the puller writes them)
  GstElement* pipe = nullptr;
  std::thread puller;
  std::atomic<bool> stop{false};
  std::atomic<bool> recording{false};
  fs::path file;
  std::atomic<double> started{0};
  std::string jpeg;
  std::string error;
  std::condition_variable ended;  // eos or failed (under jm)
  bool eos = false, failed = false;

  // Every message is handled as it is posted, on the posting thread, and dropped: nothing reads
  // the bus (a reader that pops one kind of message discards the others, EOS included).
  static GstBusSyncReply on_message(GstBus*, GstMessage* msg, gpointer data) {
    auto* self = static_cast<Impl*>(data);
    if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
      GError* e = nullptr;
      gst_message_parse_error(msg, &e, nullptr);
      std::lock_guard<std::mutex> l(self->jm);
      if (self->error.empty())
        self->error = "camera " + self->device + ": " + (e ? e->message : "error");
      self->failed = true;
      if (e) g_error_free(e);
      self->ended.notify_all();
    } else if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_EOS) {
      std::lock_guard<std::mutex> l(self->jm);
      self->eos = true;
      self->ended.notify_all();
    }
    gst_message_unref(msg);
    return GST_BUS_DROP;
  }

  std::string source() const {
    if (const char* s = std::getenv("MIMIC_STUDIO_CAMERA_SOURCE")) return s;
    return "v4l2src device=\"" + device + "\"";
  }

  void halt() {
    stop = true;
    if (puller.joinable()) puller.join();
    if (pipe) {
      gst_element_set_state(pipe, GST_STATE_NULL);
      gst_object_unref(pipe);
      pipe = nullptr;
    }
    stop = false;
  }

  void launch(const std::string& record_to) {
    halt();
    std::string d = source() +
                    " ! decodebin ! videoconvert ! video/x-raw,format=BGR ! tee name=t t. ! queue "
                    "leaky=downstream max-size-buffers=2 ! appsink name=live sync=false drop=true "
                    "max-buffers=1";
    if (!record_to.empty())
      d += " t. ! queue ! videoconvert ! x264enc speed-preset=ultrafast bframes=0 "
           "key-int-max=15 tune=zerolatency ! mp4mux ! filesink name=file";
    GError* err = nullptr;
    GstElement* p = gst_parse_launch(d.c_str(), &err);
    if (err) {
      const std::string why = err->message;
      g_error_free(err);
      if (p) gst_object_unref(p);
      throw Error("camera " + device + ": " + why);
    }
    {
      std::lock_guard<std::mutex> l(jm);
      eos = failed = false;
      error.clear();
    }
    GstBus* bus = gst_element_get_bus(p);
    gst_bus_set_sync_handler(bus, &Impl::on_message, this, nullptr);
    gst_object_unref(bus);
    if (!record_to.empty()) {
      GstElement* f = gst_bin_get_by_name(GST_BIN(p), "file");
      g_object_set(f, "location", record_to.c_str(), nullptr);
      gst_object_unref(f);
    }
    if (gst_element_set_state(p, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
      std::string why;
      {
        std::lock_guard<std::mutex> l(jm);
        why = error;
      }
      const std::string prefix = "camera " + device + ": ";
      if (why.rfind(prefix, 0) == 0) why = why.substr(prefix.size());
      gst_element_set_state(p, GST_STATE_NULL);
      gst_object_unref(p);
      throw Error("camera " + device + ": cannot start" + (why.empty() ? "" : ": " + why));
    }
    pipe = p;
    puller = std::thread([this] { pull(); });
  }

  // Keeps the latest picture as JPEG, at most 10 a second.
  void pull() {
    GstElement* live = gst_bin_get_by_name(GST_BIN(pipe), "live");
    auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
    while (!stop) {
      GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(live), 100 * GST_MSECOND);
      if (!s) continue;
      const auto now = std::chrono::steady_clock::now();
      if (now - last >= std::chrono::milliseconds(100)) {
        last = now;
        GstVideoInfo vi;
        GstBuffer* buf = gst_sample_get_buffer(s);
        GstMapInfo map;
        if (gst_video_info_from_caps(&vi, gst_sample_get_caps(s)) &&
            gst_buffer_map(buf, &map, GST_MAP_READ)) {
          cv::Mat bgr(GST_VIDEO_INFO_HEIGHT(&vi), GST_VIDEO_INFO_WIDTH(&vi), CV_8UC3, map.data,
                      std::size_t(GST_VIDEO_INFO_PLANE_STRIDE(&vi, 0)));
          const std::vector<unsigned char> out = cli::encode_jpeg(bgr, 85);
          gst_buffer_unmap(buf, &map);
          std::lock_guard<std::mutex> l(jm);
          jpeg.assign(out.begin(), out.end());
        }
      }
      gst_sample_unref(s);
    }
    gst_object_unref(live);
  }
};

Camera::Camera(std::string device) : impl_(std::make_unique<Impl>()) {
  impl_->device = std::move(device);
}
Camera::~Camera() { impl_->halt(); }

namespace {
double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

void Camera::start_live() {
  std::lock_guard<std::mutex> l(impl_->m);
  {
    std::lock_guard<std::mutex> j(impl_->jm);
    impl_->error.clear();
  }
  impl_->recording = false;
  impl_->launch("");
}

void Camera::start_recording(const fs::path& file) {
  std::lock_guard<std::mutex> l(impl_->m);
  if (impl_->recording) throw Error("already recording to " + impl_->file.string());
  {
    std::lock_guard<std::mutex> j(impl_->jm);
    impl_->error.clear();
  }
  impl_->launch(file.string());
  impl_->recording = true;
  impl_->file = file;
  impl_->started = now_seconds();
}

fs::path Camera::stop_recording() {
  std::lock_guard<std::mutex> l(impl_->m);
  if (!impl_->recording) throw Error("not recording");
  // EOS from the source down, so mp4mux writes its index; then the camera shows live again.
  gst_element_send_event(impl_->pipe, gst_event_new_eos());
  std::string why;
  {
    std::unique_lock<std::mutex> j(impl_->jm);
    if (!impl_->ended.wait_for(j, std::chrono::seconds(30),
                               [&] { return impl_->eos || impl_->failed; }))
      why = "the recording did not finish within 30 s";
    else if (impl_->failed)
      why = impl_->error;
  }
  impl_->recording = false;
  const fs::path file = impl_->file;
  impl_->launch("");
  if (!why.empty()) throw Error(file.string() + ": " + why);
  return file;
}

bool Camera::recording() const { return impl_->recording; }
double Camera::recorded_seconds() const {
  return impl_->recording ? now_seconds() - impl_->started : 0.0;
}
std::string Camera::latest_jpeg() const {
  std::lock_guard<std::mutex> l(impl_->jm);
  return impl_->jpeg;
}
std::string Camera::error() const {
  std::lock_guard<std::mutex> l(impl_->jm);
  return impl_->error;
}
const std::string& Camera::device() const { return impl_->device; }

}  // namespace mimic::studio
