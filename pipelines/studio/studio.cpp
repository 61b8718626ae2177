#include "pipelines/studio/studio.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <set>
#include <thread>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"
#include "core/humanoid.hpp"
#include "core/ipca.hpp"
#include "core/layout_file.hpp"
#include "core/marker_csv.hpp"
#include "core/marker_detect.hpp"
#include "core/marker_profile.hpp"
#include "core/marker_suggest.hpp"
#include "core/segment.hpp"
#include "pipelines/spec/build.hpp"
#include "pipelines/spec/spec.hpp"
#include "pipelines/studio/assets.hpp"
#include "pipelines/studio/camera.hpp"
#include "pipelines/studio/child.hpp"
#include "pipelines/studio/media.hpp"
#include "pipelines/studio/paths.hpp"
// After Eigen (core/ipca.hpp): httplib.h brings <resolv.h>, whose _res macro breaks Eigen.
#include <httplib.h>

namespace mimic::studio {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// One decoded-and-re-encoded frame of the opened video (the studio writes these itself).
constexpr FileKind kFrameFileKind{"a video frame", std::uint64_t(64) << 20};

// ---- small helpers -------------------------------------------------------------------------

std::string random_token() {
  unsigned char bytes[16];
  const int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
  if (fd < 0 || ::read(fd, bytes, sizeof bytes) != ssize_t(sizeof bytes)) {
    if (fd >= 0) ::close(fd);
    throw Error("cannot read /dev/urandom for the page's token");
  }
  ::close(fd);
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (unsigned char b : bytes) {
    t += hex[b >> 4];
    t += hex[b & 15];
  }
  return t;
}

// Compares in time independent of where the strings differ.
bool same_token(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

std::string number(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// A request the page got wrong: HTTP status and a message the page shows as it is.
struct HttpError : Error {
  int status;
  json extra;
  HttpError(int s, const std::string& what, json x = json::object())
      : Error(what), status(s), extra(std::move(x)) {}
};

json layout_json(const Layout& l, const std::string& source) {
  json bones = json::array();
  for (const Bone& b : l.bones()) bones.push_back({l.names()[b.a], l.names()[b.b]});
  return {{"names", l.names()}, {"bones", bones}, {"source", source}};
}

std::array<double, 2> pair_of(const json& j, const char* what) {
  if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number())
    throw HttpError(400, std::string("expected [lo, hi] numbers for ") + what);
  return {j[0].get<double>(), j[1].get<double>()};
}

// The page's bones ([[name, name], ...]) into the profile (MarkerProfile::bones, by index).
void set_bones(MarkerProfile& p, const json& bones) {
  if (!bones.is_array()) throw HttpError(400, "bones: expected a list of [name, name] pairs");
  for (const json& b : bones) {
    if (!b.is_array() || b.size() != 2 || !b[0].is_string() || !b[1].is_string())
      throw HttpError(400, "bones: expected [name, name] pairs");
    std::size_t end[2];
    for (int k = 0; k < 2; ++k) {
      const std::string name = b[k].get<std::string>();
      auto it = std::find_if(p.markers.begin(), p.markers.end(),
                             [&](const MarkerSpec& m) { return m.name == name; });
      if (it == p.markers.end())
        throw HttpError(422, "bone " + b[0].get<std::string>() + "-" + b[1].get<std::string>() +
                                 ": '" + name + "' is not a named marker");
      end[k] = std::size_t(it - p.markers.begin());
    }
    p.bones.push_back(Bone{end[0], end[1]});
  }
}

json bones_json(const MarkerProfile& p) {
  json out = json::array();
  for (const Bone& b : p.bones) out.push_back({p.markers[b.a].name, p.markers[b.b].name});
  return out;
}

// The page's profile: {markers: [{name, h, s, v, size, position}], bones: [[a, b]],
// frame_height}. Checked as markertrack will read it: the YAML text is parsed back and a detector
// built from it.
MarkerProfile profile_from_json(const json& j) {
  if (!j.is_object() || !j.contains("markers") || !j["markers"].is_array())
    throw HttpError(400, "the profile has no markers list");
  if (j["markers"].empty())
    throw HttpError(422,
                    "the profile has no markers: click the blobs that are markers and name them");
  MarkerProfile p;
  p.frame_height = j.value("frame_height", 0.0);
  p.adapt = j.value("adapt", 0.05);
  std::set<std::string> names;
  for (const json& m : j["markers"]) {
    MarkerSpec s;
    s.name = m.value("name", "");
    if (!Layout::valid_name(s.name))
      throw HttpError(422, "marker name '" + s.name + "' is not [A-Za-z0-9_.]+");
    if (!names.insert(s.name).second)
      throw HttpError(422, "marker '" + s.name + "' is named twice");
    const auto h = pair_of(m.at("h"), "h"), sat = pair_of(m.at("s"), "s"),
               v = pair_of(m.at("v"), "v");
    s.hsv = {h[0], h[1], sat[0], sat[1], v[0], v[1]};
    s.size = m.value("size", 6.0);
    if (m.contains("position") && !m["position"].is_null())
      s.position = pair_of(m["position"], "position");
    p.markers.push_back(s);
  }
  if (j.contains("bones")) set_bones(p, j["bones"]);
  try {
    MarkerProfile back = MarkerProfile::parse(p.to_yaml(), "the page's profile");
    MarkerDetector check(back);
    (void)check;
    return back;
  } catch (const Error& e) {
    throw HttpError(422, e.what());
  }
}

json profile_json(const MarkerProfile& p) {
  json markers = json::array();
  for (const MarkerSpec& m : p.markers) {
    json x = {{"name", m.name},
              {"h", {m.hsv.h_lo, m.hsv.h_hi}},
              {"s", {m.hsv.s_lo, m.hsv.s_hi}},
              {"v", {m.hsv.v_lo, m.hsv.v_hi}},
              {"size", m.size}};
    if (m.position) x["position"] = {(*m.position)[0], (*m.position)[1]};
    markers.push_back(x);
  }
  return {{"markers", markers},
          {"frame_height", p.frame_height},
          {"adapt", p.adapt},
          {"bones", bones_json(p)}};
}

// The page's ranges [{start, end, label}] as a ranges file (docs/formats.md), checked by the
// core's reader so that what is written always reads back.
std::string ranges_csv(const json& ranges) {
  if (!ranges.is_array()) throw HttpError(400, "expected a list of ranges");
  std::string text = "start,end,label\n";
  for (const json& r : ranges) {
    if (!r.contains("start") || !r.contains("end") || !r["start"].is_number() ||
        !r["end"].is_number())
      throw HttpError(400, "a range needs numeric start and end");
    std::string label = r.value("label", "");
    const auto b = label.find_first_not_of(" \t"), e = label.find_last_not_of(" \t");
    label = b == std::string::npos ? "" : label.substr(b, e - b + 1);
    if (label.empty()) throw HttpError(422, "a range has no label");
    if (label.find_first_of(",\r\n") != std::string::npos)
      throw HttpError(422, "label '" + label + "': a label may not contain ',' or a line break");
    text += number(r["start"].get<double>()) + "," + number(r["end"].get<double>()) + "," + label +
            "\n";
  }
  try {
    parse_label_ranges(text, "ranges");
  } catch (const Error& e) {
    throw HttpError(422, e.what());
  }
  return text;
}

json ranges_json(const std::vector<LabelRange>& ranges) {
  json a = json::array();
  for (const LabelRange& r : ranges)
    a.push_back({{"start", r.start}, {"end", r.end}, {"label", r.label}});
  return a;
}

// Index of the frame whose time is nearest to t.
std::size_t nearest_frame(const std::vector<double>& times, double t) {
  auto it = std::lower_bound(times.begin(), times.end(), t);
  if (it == times.end()) return times.size() - 1;
  std::size_t i = std::size_t(it - times.begin());
  if (i > 0 && t - times[i - 1] < *it - t) --i;
  return i;
}

// ---- the studio ----------------------------------------------------------------------------

struct JobState {
  std::string kind;            // open, track, train, classify, learn
  std::string state = "idle";  // running, done, failed
  std::string message;         // the outcome, or the error
  double progress = -1;        // 0..1 when known
  std::chrono::steady_clock::time_point started;
  double elapsed = 0;
  int id = 0;
};

class Studio {
 public:
  explicit Studio(const Options& o);
  ~Studio();
  void routes(httplib::Server& s);
  void open_video(const fs::path& path);
  void start_camera();
  void stop();
  const std::string& token() const { return token_; }
  void set_port(int port) { port_ = port; }

 private:
  using Handler = std::function<json(const httplib::Request&, httplib::Response&)>;
  void api(httplib::Server& s, const char* method, const std::string& path, Handler h);

  json state(bool with_times);
  json suggest(std::size_t n);
  json preview(const json& body);
  json save(const json& body);
  json load(const std::string& kind, const std::string& path);
  json start_track(const json& body);
  json start_train(const json& body);
  json start_classify(const json& body);
  json start_learn(const json& body);

  // Starts `work` in the job thread; refuses (409) while another job runs.
  // `under_lock` runs first, under the state's lock, once the job is sure to start.
  void start_job(const std::string& kind, std::function<std::string()> work,
                 const std::function<void()>& under_lock = {});
  std::shared_ptr<VideoInfo> need_video() const;
  fs::path pipeline(const std::string& name) const;
  fs::path write_work(const std::string& name, const std::string& text);
  std::vector<std::string> common_sets(const VideoInfo& v, const json& profile,
                                       const std::string& tag);
  void check_run(const RunOutcome& r, const std::string& what);
  void add_train_sets(std::vector<std::string>& sets, const fs::path& ranges, const fs::path& model,
                      const std::string& tag, int q);
  void add_classify_sets(std::vector<std::string>& sets, const fs::path& model,
                         const std::string& tag, int q);
  void read_tracks(const VideoInfo& v, const fs::path& csv, const json& summary);
  json read_decisions(const VideoInfo& v, const json& summary);

  // One cookie per port: cookies do not tell ports apart, and two studios may run at once.
  std::string cookie_name() const { return "mimic_studio_" + std::to_string(port_); }
  std::string cookie_token(const httplib::Request& req) const {
    const std::string cookies = req.get_header_value("Cookie"), key = cookie_name() + "=";
    for (std::size_t b = 0; b < cookies.size();) {
      std::size_t e = cookies.find(';', b);
      if (e == std::string::npos) e = cookies.size();
      std::size_t k = cookies.find_first_not_of(' ', b);
      if (k < e && cookies.compare(k, key.size(), key) == 0)
        return cookies.substr(k + key.size(), e - k - key.size());
      b = e + 1;
    }
    return {};
  }

  Options o_;
  int port_ = 0;
  std::string token_;
  fs::path work_;
  PathPolicy paths_;
  PipelineRunner runner_;
  Layout layout_;
  std::string layout_source_;

  mutable std::mutex m_;
  std::string video_path_;   // as opened
  std::string video_error_;  // why it could not be opened
  int generation_ = 0;       // increments with each video opened
  std::shared_ptr<VideoInfo> info_;
  std::shared_ptr<FrameSource> frames_;
  json tracks_;     // the last track job's result for this video
  json decisions_;  // the last classification
  JobState job_;
  std::thread job_thread_;
  struct Preview {
    Preview(std::shared_ptr<VideoInfo> v, std::string k, const MarkerProfile& p)
        : video(v), key(std::move(k)), scanner(*v), detector(p) {}
    std::shared_ptr<VideoInfo> video;
    std::string key;  // the profile it runs
    FrameScanner scanner;
    MarkerDetector detector;
    std::vector<MarkerResult> last;
  };
  std::mutex preview_mutex_;
  std::unique_ptr<Preview> preview_;
  std::unique_ptr<Camera> camera_;
  bool stopping_ = false;
};

Studio::Studio(const Options& o)
    : o_(o),
      token_(random_token()),
      work_([] {
        std::string t = (fs::temp_directory_path() / "mimic-studio-XXXXXX").string();
        if (!mkdtemp(t.data()))
          throw Error("cannot create a temporary folder in " + fs::temp_directory_path().string());
        return fs::path(t);
      }()),
      paths_(o.root.empty() ? fs::current_path() : fs::path(o.root)),
      runner_(o.mimic, work_),
      layout_(humanoid::layout()),
      layout_source_("built-in humanoid") {
  for (const std::string* f : {&o.video, &o.profile, &o.ranges, &o.model, &o.layout})
    if (!f->empty()) paths_.allow(*f);
  if (!o.layout.empty()) {
    layout_ = read_layout_file(o.layout);
    layout_source_ = o.layout;
  }
}

Studio::~Studio() {
  stop();
  std::error_code ec;
  fs::remove_all(work_, ec);
}

void Studio::stop() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stopping_ = true;
  }
  runner_.interrupt();
  if (job_thread_.joinable()) job_thread_.join();
  if (camera_ && camera_->recording()) {
    try {
      std::cerr << "mimic studio: recording kept: " << camera_->stop_recording().string() << "\n";
    } catch (const Error& e) {
      std::cerr << "mimic studio: " << e.what() << "\n";
    }
  }
  camera_.reset();
}

void Studio::start_camera() {
  camera_ = std::make_unique<Camera>(o_.camera);
  camera_->start_live();
  std::cerr << "mimic studio: showing camera " << o_.camera << "\n";
}

std::shared_ptr<VideoInfo> Studio::need_video() const {
  std::lock_guard<std::mutex> lock(m_);
  if (!info_) throw HttpError(409, video_error_.empty() ? "no video is open yet" : video_error_);
  return info_;
}

fs::path Studio::pipeline(const std::string& name) const {
  const fs::path p = fs::path(o_.pipelines_dir) / name;
  if (!fs::exists(p))
    throw HttpError(500, p.string() + ": the shipped pipeline is missing (--pipelines DIR)");
  return p;
}

fs::path Studio::write_work(const std::string& name, const std::string& text) {
  const fs::path p = work_ / name;
  write_file_atomically(p.string(), text);
  return p;
}

void Studio::start_job(const std::string& kind, std::function<std::string()> work,
                       const std::function<void()>& under_lock) {
  std::lock_guard<std::mutex> lock(m_);
  if (stopping_) throw HttpError(503, "the studio is stopping");
  if (job_.state == "running")
    throw HttpError(409, "busy: " + job_.kind + " is running (wait for it, or stop it)",
                    {{"busy", job_.kind}});
  if (under_lock) under_lock();
  if (job_thread_.joinable()) job_thread_.join();
  job_.kind = kind;
  job_.state = "running";
  job_.message.clear();
  job_.progress = -1;
  job_.started = std::chrono::steady_clock::now();
  ++job_.id;
  job_thread_ = std::thread([this, kind, work = std::move(work)] {
    std::string message, state = "done";
    try {
      message = work();
    } catch (const std::exception& e) {
      message = e.what();
      state = "failed";
    }
    std::cerr << "mimic studio: " << kind << (state == "done" ? ": " : " failed: ") << message
              << "\n";
    std::lock_guard<std::mutex> l(m_);
    job_.state = state;
    job_.message = message;
    job_.elapsed = seconds_since(job_.started);
  });
}

void Studio::open_video(const fs::path& path) {
  auto gen = std::make_shared<int>(0);
  // The state is reset under the same lock as the busy check (start_job), so a second open while
  // one runs is refused before it touches the video the first is reading.
  auto reset = [this, path, gen] {
    video_path_ = path.string();
    video_error_.clear();
    info_.reset();
    frames_.reset();
    tracks_ = nullptr;
    decisions_ = nullptr;
    *gen = ++generation_;
    std::cerr << "mimic studio: reading " << path.string() << " ...\n";
  };
  start_job(
      "open",
      [this, path, gen]() -> std::string {
        const fs::path dir = work_ / ("video-" + std::to_string(*gen));
        try {
          auto info = std::make_shared<VideoInfo>(index_video(
              path.string(), dir, o_.codec == "vp8" ? PreviewCodec::vp8 : PreviewCodec::h264,
              [this](double f) {
                std::lock_guard<std::mutex> lock(m_);
                job_.progress = f;
                return !stopping_;
              }));
          auto frames = std::make_shared<FrameSource>(*info);
          std::lock_guard<std::mutex> lock(m_);
          info_ = info;
          frames_ = frames;
          char buf[160];
          std::snprintf(buf, sizeof buf, "%zu frames, %dx%d, %.3g fps", info->times.size(),
                        info->width, info->height, info->fps);
          return path.string() + ": " + buf;
        } catch (const Error& e) {
          std::lock_guard<std::mutex> lock(m_);
          video_error_ = e.what();
          throw;
        }
      },
      reset);
}

void Studio::check_run(const RunOutcome& r, const std::string& what) {
  if (r.exit_code == 0) return;
  std::string lines = r.errors;
  // mimic run's own lines are what a user needs; keep the last few.
  std::vector<std::string> keep;
  std::size_t b = 0;
  while (b < lines.size()) {
    std::size_t e = lines.find('\n', b);
    if (e == std::string::npos) e = lines.size();
    std::string l = lines.substr(b, e - b);
    if (!l.empty()) keep.push_back(l);
    b = e + 1;
  }
  std::string tail;
  for (std::size_t i = keep.size() > 6 ? keep.size() - 6 : 0; i < keep.size(); ++i)
    tail += (tail.empty() ? "" : "\n") + keep[i];
  throw Error(what + " failed (mimic run exit " + std::to_string(r.exit_code) + ")" +
              (tail.empty() ? "" : ":\n" + tail));
}

std::vector<std::string> Studio::common_sets(const VideoInfo& v, const json& profile,
                                             const std::string& tag) {
  const MarkerProfile p = profile_from_json(profile);
  const fs::path pf = write_work(tag + "-profile.yaml", p.to_yaml());
  return {"video=" + v.path, "markers-profile=" + pf.string()};
}

void Studio::read_tracks(const VideoInfo& v, const fs::path& csv, const json& summary) {
  const MarkerFile f = read_marker_file(csv.string());
  const std::size_t l = f.header.layout.size();
  json frames = json::array();
  std::vector<json> per_frame(v.times.size(), nullptr);
  std::vector<std::size_t> found(l, 0);
  std::size_t tracked = 0;
  for (const Frame& fr : f.frames) {
    const std::size_t i = nearest_frame(v.times, fr.time);
    json row = json::array();
    for (std::size_t k = 0; k < l; ++k) {
      const Marker& m = fr.markers[k];
      if (m.visible) {
        ++found[k];
        row.push_back(std::round(m.p[0] * 100) / 100);
        row.push_back(std::round(m.p[1] * 100) / 100);
      } else {
        row.push_back(nullptr);
        row.push_back(nullptr);
      }
    }
    per_frame[i] = row;
    ++tracked;
  }
  json found_j = json::object();
  std::size_t total = 0;
  for (std::size_t k = 0; k < l; ++k) {
    found_j[f.header.layout.names()[k]] = tracked ? double(found[k]) / double(tracked) : 0.0;
    total += found[k];
  }
  json segments = json::array();
  if (summary.is_object() && summary.contains("element_messages"))
    for (const json& m : summary["element_messages"]) {
      if (m.value("name", "") != "seqbuffer") continue;
      const double t0 = double(m.value("timestamp", std::uint64_t(0))) / 1e9;
      const double t1 = t0 + double(m.value("duration", std::uint64_t(0))) / 1e9;
      segments.push_back({{"first", nearest_frame(v.times, t0)},
                          {"last", nearest_frame(v.times, t1)},
                          {"start", t0},
                          {"end", t1},
                          {"kept", m.value("kept", false)},
                          {"reason", m.value("reason", "")}});
    }
  std::lock_guard<std::mutex> lock(m_);
  tracks_ = {{"names", f.header.layout.names()},
             {"frames", per_frame},
             {"found", found_j},
             {"found_all", tracked && l ? double(total) / double(tracked * l) : 0.0},
             {"tracked_frames", tracked},
             {"segments", segments}};
}

json Studio::read_decisions(const VideoInfo& v, const json& summary) {
  json out = json::array();
  if (summary.is_object() && summary.contains("element_messages"))
    for (const json& m : summary["element_messages"]) {
      if (m.value("name", "") != "ipca-classification") continue;
      const double t0 = double(m.value("timestamp", std::uint64_t(0))) / 1e9;
      const double t1 = t0 + double(m.value("duration", std::uint64_t(0))) / 1e9;
      out.push_back({{"first", nearest_frame(v.times, t0)},
                     {"last", nearest_frame(v.times, t1)},
                     {"start", t0},
                     {"end", t1},
                     {"label", m.value("label", "")},
                     {"runner_up", m.value("runner-up", "")},
                     {"margin", m.value("margin", 0.0)},
                     {"distance", m.value("distance", 0.0)},
                     {"unknown", m.value("unknown", false)}});
    }
  return out;
}

json model_classes(const fs::path& model) {
  json classes = json::array();
  IncrementalPca pca = IncrementalPca::load(model.string());
  for (const ClassSummary& c : pca.classes()) classes.push_back({{"label", c.label}, {"n", c.n}});
  return classes;
}

json Studio::state(bool with_times) {
  std::lock_guard<std::mutex> lock(m_);
  json v = {{"path", video_path_},
            {"display", video_path_.empty() ? "" : paths_.display(fs::path(video_path_))},
            {"generation", generation_},
            {"ready", bool(info_)},
            {"error", video_error_}};
  if (info_) {
    v["width"] = info_->width;
    v["height"] = info_->height;
    v["fps"] = info_->fps;
    if (with_times) v["times"] = info_->times;
    v["frames"] = info_->times.size();
    v["type"] = info_->copy_type;
  }
  json job = {{"kind", job_.kind},
              {"state", job_.state},
              {"message", job_.message},
              {"id", job_.id},
              {"progress", job_.progress},
              {"elapsed", job_.state == "running" ? seconds_since(job_.started) : job_.elapsed}};
  auto shown = [&](const std::string& p) {
    return p.empty() ? "" : paths_.display(fs::absolute(p));
  };
  json cam = nullptr;
  if (camera_)
    cam = {{"device", camera_->device()},
           {"recording", camera_->recording()},
           {"seconds", camera_->recorded_seconds()},
           {"error", camera_->error()}};
  return {
      {"video", v},
      {"camera", cam},
      {"job", job},
      {"layout", layout_json(layout_, layout_source_)},
      {"root", paths_.root().string()},
      {"files",
       {{"profile", shown(o_.profile)}, {"ranges", shown(o_.ranges)}, {"model", shown(o_.model)}}},
      {"tracks", !tracks_.is_null()},
      {"decisions", decisions_.is_null() ? json(nullptr) : decisions_}};
}

json Studio::suggest(std::size_t n) {
  auto v = need_video();
  std::shared_ptr<FrameSource> frames;
  {
    std::lock_guard<std::mutex> lock(m_);
    frames = frames_;
  }
  const cv::Mat bgr = frames->frame(n);
  Suggestion s;
  try {
    s = suggest_profile(bgr);
  } catch (const Error& e) {
    throw HttpError(422, "frame " + std::to_string(n) + ": " + e.what());
  }
  json blobs = json::array();
  for (std::size_t i = 0; i < s.markers.size(); ++i) {
    const SuggestedMarker& m = s.markers[i];
    const MarkerSpec& spec = s.profile.markers[i];
    blobs.push_back({{"x", m.x},
                     {"y", m.y},
                     {"radius", m.radius},
                     {"area", m.area},
                     {"hue", m.hue},
                     {"h", {spec.hsv.h_lo, spec.hsv.h_hi}},
                     {"s", {spec.hsv.s_lo, spec.hsv.s_hi}},
                     {"v", {spec.hsv.v_lo, spec.hsv.v_hi}},
                     {"size", spec.size},
                     {"position", spec.position ? json{(*spec.position)[0], (*spec.position)[1]}
                                                : json(nullptr)}});
  }
  return {{"frame", n},
          {"blobs", blobs},
          {"colours", s.hue_clusters},
          {"frame_height", s.profile.frame_height}};
}

// markertrack's result on frame n: the detector with this profile, run over every frame from the
// first to n as markertrack runs over the stream (a tracker's answer on frame n depends on the
// frames before it: a marker far from its rest position is found by following it). Kept between
// requests, so stepping forward costs one frame.
json Studio::preview(const json& body) {
  auto v = need_video();
  const std::size_t n = body.value("frame", std::size_t(0));
  if (n >= v->times.size())
    throw HttpError(404, "frame " + std::to_string(n) + " is past the last frame");
  const MarkerProfile p = profile_from_json(body.at("profile"));
  const std::string key = p.to_yaml();
  std::lock_guard<std::mutex> lock(preview_mutex_);
  if (!preview_ || preview_->key != key || preview_->video != v ||
      preview_->scanner.position() > n + 1)
    preview_ = std::make_unique<Preview>(v, key, p);
  const std::vector<MarkerResult>* r = &preview_->last;
  while (preview_->scanner.position() <= n) {
    cv::Mat bgr = preview_->scanner.next();
    r = &preview_->detector.detect(
        packed_view(PixelFormat::BGR, bgr.data, bgr.cols, bgr.rows, int(bgr.step)));
    preview_->last = *r;
  }
  json out = json::array();
  std::size_t found = 0;
  for (std::size_t k = 0; k < preview_->last.size(); ++k) {
    const MarkerResult& m = preview_->last[k];
    out.push_back({{"name", p.markers[k].name},
                   {"visible", m.visible},
                   {"x", m.visible ? json(m.x) : json(nullptr)},
                   {"y", m.visible ? json(m.y) : json(nullptr)},
                   {"confidence", m.confidence}});
    found += m.visible;
  }
  return {{"frame", n}, {"markers", out}, {"found", found}};
}

json Studio::save(const json& body) {
  const std::string kind = body.value("kind", "");
  const fs::path path = paths_.resolve(body.value("path", ""));
  std::string text;
  if (kind == "profile") {
    const MarkerProfile p = profile_from_json(body.at("data"));
    text = "# made with mimic studio (docs/studio.md)\n" + p.to_yaml();
  } else if (kind == "ranges") {
    text = "# made with mimic studio (docs/studio.md)\n" + ranges_csv(body.at("data"));
  } else {
    throw HttpError(400, "save: kind must be profile or ranges, not '" + kind + "'");
  }
  std::error_code ec;
  if (fs::exists(path, ec) && !body.value("overwrite", false))
    throw HttpError(409, paths_.display(path) + " exists: replace it?",
                    {{"exists", true}, {"path", paths_.display(path)}});
  if (fs::is_directory(path, ec)) throw HttpError(422, paths_.display(path) + " is a folder");
  write_file_atomically(path.string(), text);
  std::cerr << "mimic studio: saved " << path.string() << "\n";
  return {{"saved", paths_.display(path)}, {"bytes", text.size()}};
}

json Studio::load(const std::string& kind, const std::string& path_text) {
  const fs::path path = paths_.resolve(path_text);
  if (!fs::exists(path)) throw HttpError(404, paths_.display(path) + ": no such file");
  try {
    if (kind == "profile") return {{"profile", profile_json(MarkerProfile::load(path.string()))}};
    if (kind == "ranges") return {{"ranges", ranges_json(read_label_ranges(path.string()))}};
    if (kind == "layout") {
      const Layout l = read_layout_file(path.string());
      std::lock_guard<std::mutex> lock(m_);
      layout_ = l;
      layout_source_ = paths_.display(path);
      return {{"layout", layout_json(layout_, layout_source_)}};
    }
  } catch (const HttpError&) {
    throw;
  } catch (const Error& e) {
    throw HttpError(422, e.what());
  }
  throw HttpError(400, "load: kind must be profile, ranges or layout, not '" + kind + "'");
}

json Studio::start_track(const json& body) {
  auto v = need_video();
  std::vector<std::string> sets = common_sets(*v, body.at("profile"), "track");
  const fs::path csv = work_ / "tracks.csv";
  sets.push_back("out=" + csv.string());
  const fs::path yaml = pipeline("studio/track-video.yaml");
  start_job("track", [this, v, sets, csv, yaml]() -> std::string {
    const RunOutcome r = runner_.run(yaml, sets, "track");
    check_run(r, "tracking");
    read_tracks(*v, csv, r.summary);
    std::lock_guard<std::mutex> lock(m_);
    char buf[120];
    std::snprintf(buf, sizeof buf, "%zu frames tracked, %.2f%% of the markers found",
                  tracks_.value("tracked_frames", std::size_t(0)),
                  100.0 * tracks_.value("found_all", 0.0));
    return buf;
  });
  return {{"started", "track"}};
}

// train-video.yaml's settings: the ranges, the model, q, and its tracked-marker CSV (param
// `markers`) into the studio's temporary folder.
void Studio::add_train_sets(std::vector<std::string>& sets, const fs::path& ranges,
                            const fs::path& model, const std::string& tag, int q) {
  sets.insert(sets.end(),
              {"ranges=" + ranges.string(), "model=" + model.string(), "q=" + std::to_string(q),
               "markers=" + (work_ / (tag + "-tracks.csv")).string()});
}

// classify-video.yaml's settings: the model and q; its decisions CSV into the studio's temporary
// folder, no overlay video (the page draws the decisions itself).
void Studio::add_classify_sets(std::vector<std::string>& sets, const fs::path& model,
                               const std::string& tag, int q) {
  sets.insert(sets.end(), {"model=" + model.string(), "q=" + std::to_string(q),
                           "decisions=" + (work_ / (tag + "-decisions.csv")).string(), "overlay="});
}

json Studio::start_train(const json& body) {
  auto v = need_video();
  const fs::path model = paths_.resolve(body.value("model", ""));
  std::error_code ec;
  if (fs::exists(model, ec) && !body.value("overwrite", false))
    throw HttpError(
        409, paths_.display(model) + " exists: replace it with a model trained on these ranges?",
        {{"exists", true}, {"path", paths_.display(model)}});
  std::vector<std::string> sets = common_sets(*v, body.at("profile"), "train");
  const fs::path ranges = write_work("train-ranges.csv", ranges_csv(body.at("ranges")));
  const fs::path fresh = work_ / "train-model.mimic";
  fs::remove(fresh, ec);
  const fs::path yaml = pipeline("train-video.yaml");
  add_train_sets(sets, ranges, fresh, "train", body.value("q", 32));
  start_job("train", [this, sets, fresh, model, yaml]() -> std::string {
    const RunOutcome r = runner_.run(yaml, sets, "train");
    check_run(r, "training");
    if (!fs::exists(fresh))
      throw Error(
          "training learned nothing (no model written): are the labelled ranges at least 0.5 s "
          "long, with every marker tracked?");
    const json classes = model_classes(fresh);
    write_file_atomically(model.string(), read_file(fresh.string(), kModelFileKind));
    std::string what;
    for (const json& c : classes)
      what += (what.empty() ? "" : ", ") + c["label"].get<std::string>() + " (" +
              number(c["n"].get<double>()) + ")";
    return "model " + paths_.display(model) + " saved: " + what;
  });
  return {{"started", "train"}};
}

json Studio::start_classify(const json& body) {
  auto v = need_video();
  const fs::path model = paths_.resolve(body.value("model", ""));
  if (!fs::exists(model))
    throw HttpError(404, paths_.display(model) + ": no such model: train first");
  std::vector<std::string> sets = common_sets(*v, body.at("profile"), "classify");
  add_classify_sets(sets, model, "classify", body.value("q", 32));
  const fs::path yaml = pipeline("classify-video.yaml");
  start_job("classify", [this, v, sets, yaml]() -> std::string {
    const RunOutcome r = runner_.run(yaml, sets, "classify");
    check_run(r, "classification");
    json d = read_decisions(*v, r.summary);
    std::lock_guard<std::mutex> lock(m_);
    decisions_ = d;
    return std::to_string(d.size()) + " sequences classified";
  });
  return {{"started", "classify"}};
}

// The human in the loop (paper Figure 2): the corrected decisions are learned as labelled ranges
// into the same model (train-video.yaml loads it first, so they add up), then the video is
// classified again with what was learned.
json Studio::start_learn(const json& body) {
  auto v = need_video();
  const fs::path model = paths_.resolve(body.value("model", ""));
  if (!fs::exists(model))
    throw HttpError(404, paths_.display(model) + ": no such model: train first");
  const int q = body.value("q", 32);
  std::vector<std::string> sets = common_sets(*v, body.at("profile"), "learn");
  const fs::path ranges = write_work("corrections.csv", ranges_csv(body.at("corrections")));
  std::vector<std::string> train = sets, classify = sets;
  const fs::path train_yaml = pipeline("train-video.yaml"),
                 classify_yaml = pipeline("classify-video.yaml");
  add_train_sets(train, ranges, model, "learn", q);
  add_classify_sets(classify, model, "learn", q);
  const std::size_t count = body.at("corrections").size();
  start_job("learn", [=, this]() -> std::string {
    const RunOutcome r = runner_.run(train_yaml, train, "learn");
    check_run(r, "learning the corrections");
    const RunOutcome c = runner_.run(classify_yaml, classify, "classify");
    check_run(c, "classification");
    json d = read_decisions(*v, c.summary);
    std::lock_guard<std::mutex> lock(m_);
    decisions_ = d;
    return std::to_string(count) + (count == 1 ? " correction" : " corrections") +
           " learned into " + paths_.display(model) + "; " + std::to_string(d.size()) +
           " sequences classified again";
  });
  return {{"started", "learn"}};
}

void Studio::api(httplib::Server& s, const char* method, const std::string& path, Handler h) {
  auto wrapped = [this, h](const httplib::Request& req, httplib::Response& res) {
    json out;
    try {
      out = h(req, res);
      if (out.is_null()) return;  // the handler wrote the response itself
      res.status = 200;
    } catch (const HttpError& e) {
      res.status = e.status;
      out = e.extra;
      out["error"] = e.what();
    } catch (const PathRefused& e) {
      res.status = 403;
      out = {{"error", e.what()}, {"refused", true}};
    } catch (const json::exception& e) {
      res.status = 400;
      out = {{"error", std::string("bad request: ") + e.what()}};
    } catch (const std::exception& e) {
      res.status = 422;
      out = {{"error", e.what()}};
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(out.dump(), "application/json");
  };
  if (std::string(method) == "GET")
    s.Get(path, wrapped);
  else
    s.Post(path, wrapped);
}

json body_json(const httplib::Request& req) {
  if (req.body.empty()) return json::object();
  return json::parse(req.body);
}

std::size_t frame_param(const httplib::Request& req) {
  const std::string n = req.get_param_value("n");
  std::size_t v = 0;
  auto r = std::from_chars(n.data(), n.data() + n.size(), v);
  if (n.empty() || r.ec != std::errc() || r.ptr != n.data() + n.size())
    throw HttpError(400, "n: expected a frame number, found '" + n + "'");
  return v;
}

void Studio::routes(httplib::Server& s) {
  // Every request carries the token (query parameter `token`, or header X-Mimic-Token); anything
  // else is refused before any handler runs.
  // The page itself (GET /?token=...) also gets the token as a cookie (SameSite=Strict, so no
  // other site's page can send it), which its stylesheet, script, frames and video requests then
  // carry; state-changing requests (POST) must send the header.
  s.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    std::string t = req.get_header_value("X-Mimic-Token");
    if (t.empty()) t = req.get_param_value("token");
    if (t.empty() && req.method == "GET") t = cookie_token(req);
    if (same_token(t, token_)) {
      if (req.path == "/")
        res.set_header("Set-Cookie",
                       cookie_name() + "=" + token_ + "; Path=/; HttpOnly; SameSite=Strict");
      return httplib::Server::HandlerResponse::Unhandled;
    }
    res.status = 403;
    res.set_content(
        "403 forbidden: this mimic studio needs the token of the URL it printed when it started\n",
        "text/plain");
    return httplib::Server::HandlerResponse::Handled;
  });
  auto asset_route = [&s](const std::string& url, const std::string& name, const char* type) {
    s.Get(url, [name, type](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-store");
      res.set_content(std::string(asset(name)), type);
    });
  };
  asset_route("/", "index.html", "text/html; charset=utf-8");
  asset_route("/studio.js", "studio.js", "text/javascript; charset=utf-8");
  asset_route("/studio.css", "studio.css", "text/css; charset=utf-8");

  api(s, "GET", "/api/state",
      [this](const httplib::Request& req, auto&) { return state(req.has_param("times")); });
  api(s, "GET", "/api/frame", [this](const httplib::Request& req, httplib::Response& res) -> json {
    auto v = need_video();
    const std::size_t n = frame_param(req);
    if (n >= v->times.size())
      throw HttpError(404, "frame " + std::to_string(n) + " is past the last frame");
    res.set_content(read_file((v->frames_dir / VideoInfo::frame_name(n)).string(), kFrameFileKind),
                    "image/jpeg");
    res.set_header("Cache-Control", "private, max-age=3600");
    return nullptr;
  });
  api(s, "GET", "/api/video", [this](const httplib::Request&, httplib::Response& res) -> json {
    auto v = need_video();
    const std::size_t size = fs::file_size(v->copy);
    auto file = std::make_shared<std::ifstream>(v->copy, std::ios::binary);
    res.set_content_provider(
        size, v->copy_type,
        [file](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
          std::vector<char> buf(std::min<std::size_t>(length, 1 << 16));
          file->seekg(std::streamoff(offset));
          file->read(buf.data(), std::streamsize(buf.size()));
          const auto got = file->gcount();
          if (got <= 0) return false;
          sink.write(buf.data(), std::size_t(got));
          return true;
        });
    return nullptr;
  });
  api(s, "GET", "/api/suggest",
      [this](const httplib::Request& req, auto&) { return suggest(frame_param(req)); });
  api(s, "POST", "/api/preview",
      [this](const httplib::Request& req, auto&) { return preview(body_json(req)); });
  api(s, "POST", "/api/save",
      [this](const httplib::Request& req, auto&) { return save(body_json(req)); });
  api(s, "GET", "/api/load", [this](const httplib::Request& req, auto&) {
    return load(req.get_param_value("kind"), req.get_param_value("path"));
  });
  api(s, "GET", "/api/layout", [this](const auto&, auto&) {
    std::lock_guard<std::mutex> lock(m_);
    return json{{"layout", layout_json(layout_, layout_source_)}};
  });
  api(s, "POST", "/api/layout/builtin", [this](const auto&, auto&) {
    std::lock_guard<std::mutex> lock(m_);
    layout_ = humanoid::layout();
    layout_source_ = "built-in humanoid";
    return json{{"layout", layout_json(layout_, layout_source_)}};
  });
  api(s, "POST", "/api/open", [this](const httplib::Request& req, auto&) {
    const fs::path p = paths_.resolve(body_json(req).value("path", ""));
    open_video(p);
    return json{{"opening", paths_.display(p)}};
  });
  api(s, "POST", "/api/track",
      [this](const httplib::Request& req, auto&) { return start_track(body_json(req)); });
  api(s, "GET", "/api/tracks", [this](const auto&, auto&) {
    std::lock_guard<std::mutex> lock(m_);
    if (tracks_.is_null()) throw HttpError(404, "no tracks yet: track the video first");
    return tracks_;
  });
  api(s, "POST", "/api/train",
      [this](const httplib::Request& req, auto&) { return start_train(body_json(req)); });
  api(s, "POST", "/api/classify",
      [this](const httplib::Request& req, auto&) { return start_classify(body_json(req)); });
  api(s, "POST", "/api/learn",
      [this](const httplib::Request& req, auto&) { return start_learn(body_json(req)); });
  api(s, "GET", "/api/model", [this](const httplib::Request& req, auto&) {
    const fs::path model = paths_.resolve(req.get_param_value("path"));
    if (!fs::exists(model)) throw HttpError(404, paths_.display(model) + ": no such model");
    return json{{"classes", model_classes(model)}, {"path", paths_.display(model)}};
  });
  api(s, "GET", "/api/live", [this](const auto&, httplib::Response& res) -> json {
    if (!camera_) throw HttpError(404, "no camera: start mimic studio with --camera DEVICE");
    std::string jpeg = camera_->latest_jpeg();
    if (jpeg.empty())
      throw HttpError(
          503, camera_->error().empty() ? "no picture from the camera yet" : camera_->error());
    res.set_content(jpeg, "image/jpeg");
    return nullptr;
  });
  api(s, "POST", "/api/record", [this](const httplib::Request& req, auto&) {
    if (!camera_) throw HttpError(404, "no camera: start mimic studio with --camera DEVICE");
    const json body = body_json(req);
    const fs::path file = paths_.resolve(body.value("path", ""));
    std::error_code ec;
    if (fs::exists(file, ec) && !body.value("overwrite", false))
      throw HttpError(409, paths_.display(file) + " exists: record over it?",
                      {{"exists", true}, {"path", paths_.display(file)}});
    camera_->start_recording(file);
    std::cerr << "mimic studio: recording " << file.string() << "\n";
    return json{{"recording", paths_.display(file)}};
  });
  api(s, "POST", "/api/record/stop", [this](const auto&, auto&) {
    if (!camera_) throw HttpError(404, "no camera: start mimic studio with --camera DEVICE");
    const fs::path file = camera_->stop_recording();
    std::cerr << "mimic studio: recorded " << file.string() << "\n";
    open_video(file);
    return json{{"recorded", paths_.display(file)}};
  });
  api(s, "POST", "/api/stop", [this](const auto&, auto&) {
    runner_.interrupt();
    return json{{"stopping", true}};
  });
}

}  // namespace

int run_studio(const Options& options) {
  Options o = options;
  // SIGINT/SIGTERM are taken by one thread (sigwait), which stops the server: blocked here,
  // before any other thread starts, so every thread inherits the mask, and before GStreamer's
  // start (seconds under a sanitizer, or with a registry to rebuild), so that a Ctrl-C during it
  // waits for the server instead of being lost: a command started with `&` by a script has
  // SIGINT ignored until it takes it, and an ignored signal that is not blocked is discarded.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  signal(SIGPIPE, SIG_IGN);
  mimic::pipelines::init_gstreamer(o.plugin_dir);

  Studio studio(o);
  httplib::Server server;
  server.set_payload_max_length(std::size_t(64) << 20);  // the page sends JSON, never this much
  studio.routes(server);
  int port = o.port;
  if (port == 0) {
    port = server.bind_to_any_port(o.host.c_str());
    if (port < 0) throw Error("cannot listen on " + o.host);
  } else if (!server.bind_to_port(o.host.c_str(), port)) {
    throw Error("cannot listen on " + o.host + ":" + std::to_string(port) +
                " (in use? try --port 0 for any free port)");
  }
  studio.set_port(port);
  const std::string host = o.host.find(':') != std::string::npos ? "[" + o.host + "]" : o.host;
  std::cout << "mimic studio: open http://" << host << ":" << port << "/?token=" << studio.token()
            << std::endl;
  if (o.host != "127.0.0.1" && o.host != "localhost" && o.host != "::1")
    std::cerr << "mimic studio: warning: listening on " << o.host
              << ", not only this machine: anyone with the URL can drive it\n";
  if (!o.video.empty())
    studio.open_video(fs::absolute(o.video));
  else if (!o.camera.empty())
    studio.start_camera();
  else
    std::cerr << "mimic studio: no video given: open one from the page\n";

  std::atomic<bool> signalled{false}, ended{false};
  std::thread waiter([&server, &signalled, &ended, sigs] {
    int sig = 0;
    sigwait(&sigs, &sig);
    if (signalled.exchange(true)) return;  // woken by the main thread below
    std::cerr << "mimic studio: stopping (" << (sig == SIGINT ? "SIGINT" : "SIGTERM") << ")\n";
    // httplib's stop() does nothing until the server runs (0.11: is_running()), and a signal
    // that came with the URL can be here first: it stops the server once it runs.
    while (!server.is_running() && !ended)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    server.stop();
  });
  const bool ok = server.listen_after_bind();
  ended = true;
  // The server ended by itself: wake the waiter.
  if (!signalled.exchange(true)) pthread_kill(waiter.native_handle(), SIGTERM);
  waiter.join();
  studio.stop();
  return ok ? 0 : 1;
}

}  // namespace mimic::studio
