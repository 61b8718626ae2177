// mimic run / mimic validate: declarative pipelines (docs/pipelines.md).
//
// Exit codes: 0 finished (EOS), 1 runtime error, 2 invalid pipeline (nothing was started),
// 130 aborted by a second Ctrl-C.
#include <glib-unix.h>
#include <gst/gst.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "pipelines/cli/command.hpp"
#include "pipelines/cli/decisions.hpp"
#include "pipelines/spec/build.hpp"
#include "pipelines/spec/messages.hpp"
#include "pipelines/spec/preflight.hpp"
#include "pipelines/spec/spec.hpp"

namespace mimic::cli {

namespace {

namespace fs = std::filesystem;
namespace mp = mimic::pipelines;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr int kExitDone = 0;
constexpr int kExitRuntime = 1;
constexpr int kExitInvalid = 2;
constexpr int kExitAborted = 130;

struct Options {
  std::string file;
  std::vector<std::string> sets;
  std::string dot_dir;
  std::string json_file;
  bool quiet = false;
  bool verbose = false;
};

json problems_json(const std::vector<mp::Problem>& ps) {
  json out = json::array();
  for (const mp::Problem& p : ps)
    out.push_back({{"where", p.where},
                   {"line", p.pos.line},
                   {"column", p.pos.column},
                   {"message", p.message},
                   {"text", p.str()}});
  return out;
}

void write_json(const std::string& path, const json& j) {
  if (path.empty()) return;
  if (path == "-") {
    std::cout << j.dump(2) << "\n";
    return;
  }
  write_file_atomically(path, j.dump(2) + "\n");
}

// Loads, builds and checks the files the pipeline reads and writes (preflight.hpp); prints every
// problem. nullptr when the pipeline is invalid. `run`: create the missing output folders that are
// safe to create (validate only says that run would).
GstElement* load_and_build(const Options& o, mp::Spec& spec, mp::BuildInfo& info,
                           std::vector<mp::Problem>& problems, bool run) {
  mp::Diagnostics diag(o.file);
  spec = mp::load_spec(o.file, o.sets, diag);
  GstElement* pipe = nullptr;
  if (spec.launch || !spec.elements.empty()) {
    mp::init_gstreamer(MIMIC_BUILD_PLUGIN_DIR);
    pipe = mp::build_pipeline(spec, diag, &info);
  }
  mp::Preflight pre;
  if (pipe && diag.empty()) pre = mp::preflight(spec, pipe, diag);
  problems = diag.sorted();
  if (!problems.empty()) {
    if (pipe) gst_object_unref(pipe);
    for (const mp::Problem& p : problems) std::cerr << p.str() << "\n";
    std::cerr << "mimic: " << o.file << ": " << problems.size()
              << (problems.size() == 1 ? " problem" : " problems") << ", pipeline not valid\n";
    return nullptr;
  }
  std::vector<std::string> notes;
  if (run) {
    try {
      notes = mp::create_folders(pre, spec.cwd);
    } catch (const Error& e) {
      gst_object_unref(pipe);
      problems.push_back({o.file, {}, e.what()});
      std::cerr << "mimic: error: " << e.what() << "\n";
      return nullptr;
    }
  } else {
    for (const mp::Preflight::Folder& f : pre.folders)
      notes.push_back("the folder '" + mp::display_path(f.path, spec.cwd) + "' (" + f.reason +
                      ") does not exist: mimic run will create it");
  }
  notes.insert(notes.end(), pre.notes.begin(), pre.notes.end());
  if (!o.quiet)
    for (const std::string& n : notes) std::cerr << "mimic: " << spec.name << ": " << n << "\n";
  return pipe;
}

class DotWriter {
 public:
  explicit DotWriter(std::string dir) : dir_(std::move(dir)) {
    if (dir_.empty()) return;
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (ec) throw Error("--dot " + dir_ + ": cannot create the folder: " + ec.message());
  }
  void dump(GstElement* pipe, const std::string& tag) {
    if (dir_.empty() || !pipe) return;
    gchar* data = gst_debug_bin_to_dot_data(GST_BIN(pipe), GST_DEBUG_GRAPH_SHOW_ALL);
    char seq[16];
    std::snprintf(seq, sizeof seq, "%02d", n_++);
    const std::string path =
        (fs::path(dir_) / (std::string(seq) + "-" + GST_ELEMENT_NAME(pipe) + "-" + tag + ".dot"))
            .string();
    write_file_atomically(path, data ? data : "");
    g_free(data);
    files_.push_back(path);
  }
  const std::vector<std::string>& files() const { return files_; }

 private:
  std::string dir_;
  int n_ = 0;
  std::vector<std::string> files_;
};

enum class Outcome { Running, Eos, Error, Aborted };

// Buffers through a pad, and how far into the stream they reach: the stream time of the latest
// buffer's end (PTS + duration), through the pad's segment. The probe runs in the pad's streaming
// thread; the main loop reads the atomics.
struct PadCount {
  std::string name;
  std::atomic<std::uint64_t> buffers{0};
  std::atomic<std::int64_t> reach{-1};  // ns of stream time; -1: nothing timed yet
  GstSegment segment;                   // streaming thread only
  PadCount() { gst_segment_init(&segment, GST_FORMAT_UNDEFINED); }

  void note(GstBuffer* b) {
    buffers += 1;
    if (segment.format != GST_FORMAT_TIME || !GST_BUFFER_PTS_IS_VALID(b)) return;
    GstClockTime end = GST_BUFFER_PTS(b);
    if (GST_BUFFER_DURATION_IS_VALID(b)) end += GST_BUFFER_DURATION(b);
    const guint64 st = gst_segment_to_stream_time(&segment, GST_FORMAT_TIME, end);
    if (!GST_CLOCK_TIME_IS_VALID(st)) return;
    std::int64_t cur = reach.load();
    while (std::int64_t(st) > cur && !reach.compare_exchange_weak(cur, std::int64_t(st))) {
    }
  }

  static GstPadProbeReturn probe(GstPad*, GstPadProbeInfo* info, gpointer d) {
    auto* c = static_cast<PadCount*>(d);
    const GstPadProbeType t = GST_PAD_PROBE_INFO_TYPE(info);
    if (t & GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM) {
      GstEvent* ev = GST_PAD_PROBE_INFO_EVENT(info);
      if (GST_EVENT_TYPE(ev) == GST_EVENT_SEGMENT) {
        const GstSegment* seg = nullptr;
        gst_event_parse_segment(ev, &seg);
        gst_segment_copy_into(seg, &c->segment);
      }
    } else if (t & GST_PAD_PROBE_TYPE_BUFFER_LIST) {
      GstBufferList* l = GST_PAD_PROBE_INFO_BUFFER_LIST(info);
      for (guint i = 0; i < gst_buffer_list_length(l); ++i) c->note(gst_buffer_list_get(l, i));
    } else if (t & GST_PAD_PROBE_TYPE_BUFFER) {
      c->note(GST_PAD_PROBE_INFO_BUFFER(info));
    }
    return GST_PAD_PROBE_OK;
  }
};

using PadCounts = std::vector<std::shared_ptr<PadCount>>;

std::uint64_t most_buffers(const PadCounts& v) {
  std::uint64_t f = 0;
  for (const auto& c : v) f = std::max<std::uint64_t>(f, c->buffers.load());
  return f;
}

std::uint64_t all_buffers(const PadCounts& v) {
  std::uint64_t f = 0;
  for (const auto& c : v) f += c->buffers.load();
  return f;
}

std::int64_t furthest(const PadCounts& v) {
  std::int64_t r = -1;
  for (const auto& c : v) r = std::max(r, c->reach.load());
  return r;
}

std::string plural(std::uint64_t n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

class Runner {
 public:
  Runner(Options o, mp::Spec spec, mp::BuildInfo info)
      : o_(std::move(o)), spec_(std::move(spec)), info_(std::move(info)), dot_(o_.dot_dir) {}

  int run(GstElement* first) {
    loop_ = g_main_loop_new(nullptr, FALSE);
    const guint sigint = g_unix_signal_add(SIGINT, &Runner::on_signal, this);
    const guint sigterm = g_unix_signal_add(SIGTERM, &Runner::on_signal, this);
    const auto start = Clock::now();
    const mp::Restart& r = spec_.restart;
    double backoff = r.backoff;
    int restarts = 0;
    GstElement* pipe = first;
    Outcome outcome = Outcome::Error;
    while (true) {
      const auto t0 = Clock::now();
      outcome = run_once(pipe);
      pipe = nullptr;
      const double lasted = std::chrono::duration<double>(Clock::now() - t0).count();
      if (outcome != Outcome::Error || interrupts_ > 0 || r.policy != mp::Restart::Policy::OnError)
        break;
      if (lasted >= r.reset_after) {
        restarts = 0;
        backoff = r.backoff;
      }
      if (restarts >= r.max) {
        status("giving up after " + std::to_string(restarts) +
               (restarts == 1 ? " restart" : " restarts"));
        break;
      }
      ++restarts;
      ++total_restarts_;
      char b[32];
      std::snprintf(b, sizeof b, "%g", backoff);
      status(std::string("restarting in ") + b + " s (restart " + std::to_string(restarts) +
             " of " + std::to_string(r.max) + ")");
      if (!wait(backoff)) break;  // interrupted while waiting
      backoff = std::min(backoff * 2, r.max_backoff);
      mp::Diagnostics diag(spec_.file);
      mp::BuildInfo info;
      pipe = mp::build_pipeline(spec_, diag, &info);
      if (!pipe) {
        for (const mp::Problem& p : diag.sorted()) std::cerr << p.str() << "\n";
        break;
      }
    }
    if (pipe) gst_object_unref(pipe);
    g_source_remove(sigint);
    g_source_remove(sigterm);
    g_main_loop_unref(loop_);
    wall_ = std::chrono::duration<double>(Clock::now() - start).count();
    const int code = outcome == Outcome::Eos       ? kExitDone
                     : outcome == Outcome::Aborted ? kExitAborted
                                                   : kExitRuntime;
    summary(outcome, code);
    return code;
  }

 private:
  // One run of a built pipeline, until EOS, an error or an abort. Takes the pipeline.
  Outcome run_once(GstElement* pipe) {
    pipe_ = pipe;
    outcome_ = Outcome::Running;
    playing_ = false;
    sinks_.clear();
    frame_pads_.clear();
    sequence_pads_.clear();
    duration_ = -1;
    decisions_at_start_ = decisions_.count();
    attach_counters();
    GstBus* bus = gst_element_get_bus(pipe_);
    const guint watch = gst_bus_add_watch(bus, &Runner::on_bus, this);
    progress_ = std::make_unique<Progress>(spec_.name, 0.0, "", /*time_unit=*/true);
    const guint tick = g_timeout_add(250, &Runner::on_tick, this);
    dot_.dump(pipe_, "null");
    if (gst_element_set_state(pipe_, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
      // The reason is on the bus; handle what is there now.
      while (GstMessage* m = gst_bus_pop(bus)) {
        handle(m);
        gst_message_unref(m);
      }
      if (outcome_ == Outcome::Running) {
        error_line(nullptr, "the pipeline could not start", "");
        outcome_ = Outcome::Error;
      }
    } else {
      g_main_loop_run(loop_);
    }
    g_source_remove(tick);
    progress_->finish();
    running_time_ = gst_element_get_current_running_time(pipe_);
    if (!GST_CLOCK_TIME_IS_VALID(running_time_)) running_time_ = 0;
    if (outcome_ == Outcome::Aborted) {
      // If the pipeline hangs while stopping, do not hang with it.
      std::thread([] {
        std::this_thread::sleep_for(std::chrono::seconds(3));
        std::fprintf(stderr, "mimic: the pipeline did not stop; exiting\n");
        _exit(kExitAborted);
      }).detach();
    }
    gst_element_set_state(pipe_, GST_STATE_NULL);
    g_source_remove(watch);
    gst_object_unref(bus);
    // Summed over restarts (the stream time is the last run's).
    for (const auto& s : sinks_) frames_by_sink_[s->name] += s->buffers.load();
    frames_ += frames_now();
    sequences_ += all_buffers(sequence_pads_);
    stream_ = reach_now();
    if (duration_ > 0) last_duration_ = duration_;
    gst_object_unref(pipe_);
    pipe_ = nullptr;
    return outcome_;
  }

  // Sleeps `seconds` unless interrupted; false when interrupted.
  bool wait(double seconds) {
    waiting_ = true;
    const guint t = g_timeout_add(
        static_cast<guint>(seconds * 1000),
        [](gpointer d) -> gboolean {
          g_main_loop_quit(static_cast<Runner*>(d)->loop_);
          return G_SOURCE_REMOVE;
        },
        this);
    wait_interrupted_ = false;
    g_main_loop_run(loop_);
    waiting_ = false;
    if (wait_interrupted_) {
      g_source_remove(t);
      return false;
    }
    return true;
  }

  // Counters: every sink's sink pads (the buffers each sink got), and seqbuffer's pads: frames in,
  // sequences out. Decisions are ipca's messages.
  void attach_counters() {
    const auto probe = [](GstElement* e, bool sink_pads, PadCounts& into) {
      GstIterator* pads =
          sink_pads ? gst_element_iterate_sink_pads(e) : gst_element_iterate_src_pads(e);
      GValue pv = G_VALUE_INIT;
      while (gst_iterator_next(pads, &pv) == GST_ITERATOR_OK) {
        auto count = std::make_shared<PadCount>();
        count->name = mp::object_path(GST_OBJECT(e));
        gst_pad_add_probe(
            GST_PAD(g_value_get_object(&pv)),
            GstPadProbeType(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_BUFFER_LIST |
                            GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM),
            &PadCount::probe, count.get(), nullptr);
        into.push_back(count);
        g_value_reset(&pv);
      }
      g_value_unset(&pv);
      gst_iterator_free(pads);
    };
    GstIterator* it = gst_bin_iterate_recurse(GST_BIN(pipe_));
    GValue v = G_VALUE_INIT;
    while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
      GstElement* e = GST_ELEMENT(g_value_get_object(&v));
      GstElementFactory* f = gst_element_get_factory(e);
      const std::string factory = f ? GST_OBJECT_NAME(f) : "";
      if (GST_OBJECT_FLAG_IS_SET(e, GST_ELEMENT_FLAG_SINK) && e->numsrcpads == 0)
        probe(e, true, sinks_);
      if (factory == "seqbuffer") {
        has_seqbuffer_ = true;
        probe(e, true, frame_pads_);
        probe(e, false, sequence_pads_);
      }
      if (factory == "ipca") has_ipca_ = true;
      g_value_reset(&v);
    }
    g_value_unset(&v);
    gst_iterator_free(it);
  }

  // Frames: what seqbuffer was given (the frames of the stream) when there is one, else the most
  // buffers any sink got. The stream's time: how far those frames reach.
  std::uint64_t frames_now() const {
    return frame_pads_.empty() ? most_buffers(sinks_) : most_buffers(frame_pads_);
  }
  std::int64_t reach_now() const {
    return frame_pads_.empty() ? furthest(sinks_) : furthest(frame_pads_);
  }

  // The stream's length in ns when known: the pipeline's duration, else estimated from how far
  // the sources have read their files (bytes) and how far the stream has got. -1 when unknown.
  std::int64_t duration_now(std::int64_t reach) {
    if (duration_ > 0) return duration_;
    gint64 d = -1;
    if (gst_element_query_duration(pipe_, GST_FORMAT_TIME, &d) && d > 0) {
      duration_ = d;
      return d;
    }
    if (reach <= 0) return -1;
    double frac = -1;
    GstIterator* it = gst_bin_iterate_sources(GST_BIN(pipe_));
    GValue v = G_VALUE_INIT;
    while (gst_iterator_next(it, &v) == GST_ITERATOR_OK) {
      GstElement* e = GST_ELEMENT(g_value_get_object(&v));
      gint64 pos = -1, size = -1;
      if (gst_element_query_duration(e, GST_FORMAT_BYTES, &size) && size > 0 &&
          gst_element_query_position(e, GST_FORMAT_BYTES, &pos) && pos > 0)
        frac = std::max(frac, std::min(1.0, double(pos) / double(size)));
      g_value_reset(&v);
    }
    g_value_unset(&v);
    gst_iterator_free(it);
    if (frac <= 0) return -1;
    return std::int64_t(double(reach) / frac);
  }

  static gboolean on_tick(gpointer d) {
    auto* self = static_cast<Runner*>(d);
    self->draw_progress();
    return G_SOURCE_CONTINUE;
  }

  // Where the stream is (its time), of how long, and what was counted so far.
  void draw_progress() {
    if (!pipe_ || !progress_) return;
    const std::int64_t reach = reach_now();
    const std::int64_t total = duration_now(reach);
    progress_->set_total(total > 0 ? double(total) / GST_SECOND : 0.0);
    progress_->update(reach > 0 ? double(reach) / GST_SECOND : 0.0, counts_text(false));
  }

  // "735 frames, 6 sequences, 5 decisions" (sequences with a seqbuffer, decisions with an ipca).
  std::string counts_text(bool totals) const {
    const std::uint64_t f = totals ? frames_ : frames_now();
    const std::uint64_t q = totals ? sequences_ : all_buffers(sequence_pads_);
    const std::uint64_t d = totals ? decisions_.count() : decisions_.count() - decisions_at_start_;
    std::string s = plural(f, "frame");
    if (has_seqbuffer_) s += ", " + plural(q, "sequence");
    if (has_ipca_) s += ", " + plural(d, "decision");
    return s;
  }

  void clear_progress() {
    if (progress_) progress_->clear();
  }

  void status(const std::string& s) {
    clear_progress();
    std::cerr << "mimic: " << spec_.name << ": " << s << "\n";
  }

  static gboolean on_signal(gpointer d) {
    auto* self = static_cast<Runner*>(d);
    if (self->waiting_) {
      self->wait_interrupted_ = true;
      ++self->interrupts_;
      self->status("interrupted while waiting to restart; stopping");
      g_main_loop_quit(self->loop_);
      return G_SOURCE_CONTINUE;
    }
    if (!self->pipe_) return G_SOURCE_CONTINUE;
    ++self->interrupts_;
    if (self->interrupts_ == 1) {
      self->status("interrupted: sending end-of-stream to finish cleanly (Ctrl-C again to abort)");
      // Not from here: sending EOS can block (a source waiting for preroll holds its lock), and
      // the main loop must stay free to hear the second Ctrl-C.
      gst_element_call_async(
          self->pipe_,
          [](GstElement* e, gpointer) { gst_element_send_event(e, gst_event_new_eos()); }, nullptr,
          nullptr);
    } else {
      self->status("interrupted again: aborting");
      self->outcome_ = Outcome::Aborted;
      g_main_loop_quit(self->loop_);
    }
    return G_SOURCE_CONTINUE;
  }

  // "filesrc0 (demo.yaml:7:5)": the element and its place in the file.
  std::string who(GstObject* src) {
    if (!src) return spec_.name;
    std::string path = mp::object_path(src);
    for (GstObject* cur = src; cur; cur = GST_OBJECT_PARENT(cur)) {
      if (!GST_OBJECT_NAME(cur)) continue;
      auto it = info_.positions.find(GST_OBJECT_NAME(cur));
      if (it != info_.positions.end() && GST_IS_ELEMENT(cur) && cur != GST_OBJECT(pipe_)) {
        mp::Problem p{spec_.file, it->second, ""};
        std::string where = p.str();
        where.resize(where.size() - 2);  // drop ": "
        return path + " (" + where + ")";
      }
    }
    return path;
  }

  void error_line(GstObject* src, const std::string& msg, const std::string& debug) {
    clear_progress();
    std::cerr << "mimic: error: " << who(src) << ": " << msg << "\n";
    if (!debug.empty()) std::cerr << "  debug: " << debug << "\n";
  }

  static gboolean on_bus(GstBus*, GstMessage* m, gpointer d) {
    static_cast<Runner*>(d)->handle(m);
    return G_SOURCE_CONTINUE;
  }

  void handle(GstMessage* m) {
    switch (GST_MESSAGE_TYPE(m)) {
      case GST_MESSAGE_EOS:
        ++counts_["eos"];
        if (outcome_ == Outcome::Running) outcome_ = Outcome::Eos;
        dot_.dump(pipe_, "eos");
        g_main_loop_quit(loop_);
        break;
      case GST_MESSAGE_ERROR: {
        ++counts_["error"];
        GError* err = nullptr;
        gchar* dbg = nullptr;
        gst_message_parse_error(m, &err, &dbg);
        const std::string debug = o_.verbose ? (dbg ? dbg : "") : mp::clean_debug(dbg);
        // The first error is the reason; those that follow are mostly its echo.
        if (outcome_ == Outcome::Running || o_.verbose)
          error_line(GST_MESSAGE_SRC(m), err ? err->message : "error", debug);
        errors_.push_back({{"element", mp::object_path(GST_MESSAGE_SRC(m))},
                           {"message", err ? err->message : ""},
                           {"debug", mp::clean_debug(dbg)}});
        if (err) g_error_free(err);
        g_free(dbg);
        if (outcome_ == Outcome::Running) {
          outcome_ = Outcome::Error;
          dot_.dump(pipe_, "error");
        }
        g_main_loop_quit(loop_);
        break;
      }
      case GST_MESSAGE_WARNING:
      case GST_MESSAGE_INFO: {
        const bool warn = GST_MESSAGE_TYPE(m) == GST_MESSAGE_WARNING;
        ++counts_[warn ? "warning" : "info"];
        if (!warn && o_.quiet) break;
        GError* err = nullptr;
        gchar* dbg = nullptr;
        if (warn)
          gst_message_parse_warning(m, &err, &dbg);
        else
          gst_message_parse_info(m, &err, &dbg);
        clear_progress();
        std::cerr << "mimic: " << (warn ? "warning" : "info") << ": " << who(GST_MESSAGE_SRC(m))
                  << ": " << (err ? err->message : "") << "\n";
        const std::string debug = o_.verbose ? (dbg ? dbg : "") : mp::clean_debug(dbg);
        if (!debug.empty()) std::cerr << "  debug: " << debug << "\n";
        if (err) g_error_free(err);
        g_free(dbg);
        break;
      }
      case GST_MESSAGE_ELEMENT: {
        const GstStructure* s = gst_message_get_structure(m);
        if (!s) break;
        const std::string name = gst_structure_get_name(s);
        ++element_counts_[name];
        decisions_.add(GST_MESSAGE_SRC(m), s);
        if (!o_.json_file.empty()) {
          if (element_messages_.size() < kMaxJsonMessages)
            element_messages_.push_back(structure_json(GST_MESSAGE_SRC(m), s));
          else
            ++element_messages_dropped_;
        }
        if (o_.quiet) break;
        print_element(GST_MESSAGE_SRC(m), s, name);
        break;
      }
      case GST_MESSAGE_STATE_CHANGED: {
        if (GST_MESSAGE_SRC(m) != GST_OBJECT(pipe_)) break;
        GstState old_state, new_state, pending;
        gst_message_parse_state_changed(m, &old_state, &new_state, &pending);
        std::string tag = std::string(gst_element_state_get_name(old_state)) + "-" +
                          gst_element_state_get_name(new_state);
        for (char& c : tag) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        dot_.dump(pipe_, tag);
        if (o_.verbose) status(std::string("state ") + tag);
        if (new_state == GST_STATE_PLAYING && !playing_) {
          playing_ = true;
          if (!o_.quiet) status("playing");
        }
        break;
      }
      case GST_MESSAGE_CLOCK_LOST:
        gst_element_set_state(pipe_, GST_STATE_PAUSED);
        gst_element_set_state(pipe_, GST_STATE_PLAYING);
        break;
      case GST_MESSAGE_LATENCY:
        gst_bin_recalculate_latency(GST_BIN(pipe_));
        break;
      case GST_MESSAGE_REQUEST_STATE: {
        GstState s;
        gst_message_parse_request_state(m, &s);
        gst_element_set_state(pipe_, s);
        break;
      }
      default:
        break;
    }
  }

  // Element messages: each structure name printed at most 10 times a second; the rest counted.
  void print_element(GstObject* src, const GstStructure* s, const std::string& name) {
    auto& rl = rate_[name];
    const auto now = Clock::now();
    if (now - rl.window >= std::chrono::seconds(1)) {
      rl.window = now;
      rl.shown = 0;
    }
    if (rl.shown >= 10) {
      ++rl.suppressed;
      return;
    }
    ++rl.shown;
    GstClockTime t = mp::message_time(s);
    if (!GST_CLOCK_TIME_IS_VALID(t) && pipe_) t = gst_element_get_current_running_time(pipe_);
    clear_progress();
    std::cout << "[" << mp::format_clock(t) << "] " << mp::object_path(src) << ": "
              << mp::format_structure(s);
    if (rl.suppressed) {
      std::cout << "  (" << rl.suppressed << " more '" << name << "' not shown)";
      rl.suppressed = 0;
    }
    std::cout << std::endl;
  }

  void summary(Outcome outcome, int code) {
    const char* what = outcome == Outcome::Eos       ? "done"
                       : outcome == Outcome::Aborted ? "aborted"
                                                     : "failed";
    // The stream's time (how far its frames reach), not the pipeline clock's: a file played
    // without clock sync runs many times faster than real time.
    const GstClockTime stream = stream_ >= 0 ? GstClockTime(stream_) : 0;
    char line[512];
    std::snprintf(line, sizeof line, "%s: %s, %s of stream in %.2f s", what,
                  counts_text(true).c_str(), mp::format_clock(stream).c_str(), wall_);
    if (!o_.quiet || outcome != Outcome::Eos) status(line);
    if (!o_.quiet)
      for (const std::string& l : decisions_.text()) std::cout << l << "\n";
    std::cout.flush();
    if (o_.json_file.empty()) return;
    json j;
    j["pipeline"] = spec_.name;
    j["file"] = spec_.file;
    j["status"] = outcome == Outcome::Eos       ? "eos"
                  : outcome == Outcome::Aborted ? "aborted"
                                                : "error";
    j["exit_code"] = code;
    j["interrupted"] = interrupts_ > 0;
    j["frames"] = frames_;
    j["sequences"] = has_seqbuffer_ ? json(sequences_) : json(nullptr);
    j["decisions"] = decisions_.json();
    j["learned"] = decisions_.learned_json();
    j["sinks"] = frames_by_sink_;
    j["stream_time_s"] = double(stream) / GST_SECOND;
    j["duration_s"] =
        last_duration_ > 0 ? json(double(last_duration_) / GST_SECOND) : json(nullptr);
    j["running_time_s"] = GST_CLOCK_TIME_IS_VALID(running_time_)
                              ? static_cast<double>(running_time_) / GST_SECOND
                              : 0.0;
    j["wall_time_s"] = wall_;
    j["restarts"] = total_restarts_;
    json msgs = counts_;
    msgs["element"] = element_counts_;
    j["messages"] = msgs;
    j["element_messages"] = element_messages_;
    j["element_messages_dropped"] = element_messages_dropped_;
    j["errors"] = errors_;
    j["dot_files"] = dot_.files();
    write_json(o_.json_file, j);
  }

  struct Rate {
    Clock::time_point window{};
    int shown = 0;
    std::uint64_t suppressed = 0;
  };

  Options o_;
  mp::Spec spec_;
  mp::BuildInfo info_;
  DotWriter dot_;
  GMainLoop* loop_ = nullptr;
  GstElement* pipe_ = nullptr;
  Outcome outcome_ = Outcome::Running;
  bool playing_ = false;
  bool waiting_ = false;
  bool wait_interrupted_ = false;
  int interrupts_ = 0;
  int total_restarts_ = 0;
  PadCounts sinks_, frame_pads_, sequence_pads_;
  bool has_seqbuffer_ = false, has_ipca_ = false;
  std::map<std::string, std::uint64_t> frames_by_sink_;
  std::uint64_t frames_ = 0, sequences_ = 0;
  std::int64_t stream_ = -1;         // ns reached by the last run
  std::int64_t duration_ = -1;       // ns, this run (-1: not known yet)
  std::int64_t last_duration_ = -1;  // ns, the last run's
  RunDecisions decisions_;
  std::size_t decisions_at_start_ = 0;
  std::unique_ptr<Progress> progress_;
  GstClockTime running_time_ = GST_CLOCK_TIME_NONE;
  double wall_ = 0;
  std::map<std::string, std::uint64_t> counts_;
  std::map<std::string, std::uint64_t> element_counts_;
  // Every element message, for --json (bounded: a per-frame message stream stays affordable).
  static constexpr std::size_t kMaxJsonMessages = 100000;
  json element_messages_ = json::array();
  std::uint64_t element_messages_dropped_ = 0;

  // An element message as JSON: {"name", "source", fields...}; numbers, booleans and strings keep
  // their type, anything else is GStreamer's serialisation.
  static json structure_json(GstObject* src, const GstStructure* s) {
    json j;
    j["name"] = gst_structure_get_name(s);
    if (src) {
      gchar* path = gst_object_get_path_string(src);
      j["source"] = path ? path : "";
      g_free(path);
    }
    gst_structure_foreach(
        s,
        [](GQuark field, const GValue* v, gpointer user) -> gboolean {
          json& out = *static_cast<json*>(user);
          const char* key = g_quark_to_string(field);
          switch (G_TYPE_FUNDAMENTAL(G_VALUE_TYPE(v))) {
            case G_TYPE_BOOLEAN:
              out[key] = bool(g_value_get_boolean(v));
              break;
            case G_TYPE_INT:
              out[key] = g_value_get_int(v);
              break;
            case G_TYPE_UINT:
              out[key] = g_value_get_uint(v);
              break;
            case G_TYPE_INT64:
              out[key] = g_value_get_int64(v);
              break;
            case G_TYPE_UINT64:
              out[key] = g_value_get_uint64(v);
              break;
            case G_TYPE_DOUBLE:
              out[key] = g_value_get_double(v);
              break;
            case G_TYPE_FLOAT:
              out[key] = g_value_get_float(v);
              break;
            case G_TYPE_STRING: {
              const char* str = g_value_get_string(v);
              out[key] = str ? str : "";
              break;
            }
            default: {
              gchar* ser = gst_value_serialize(v);
              out[key] = ser ? ser : "";
              g_free(ser);
            }
          }
          return TRUE;
        },
        &j);
    return j;
  }
  std::map<std::string, Rate> rate_;
  json errors_ = json::array();
};

void add_common(CLI::App* cmd, Options& o) {
  cmd->add_option("file", o.file, "The pipeline file (YAML, see docs/pipelines.md)")->required();
  cmd->add_option("--set", o.sets, "Override a parameter of the file (repeatable)")
      ->type_name("NAME=VALUE")
      ->allow_extra_args(false);
  cmd->add_option("--dot", o.dot_dir,
                  "Write Graphviz .dot dumps of the pipeline to DIR (at state changes, EOS, error)")
      ->type_name("DIR");
}

}  // namespace

MIMIC_COMMAND(80, [](CLI::App& root) {
  auto opts = std::make_shared<Options>();
  CLI::App* run = root.add_subcommand(
      "run",
      "Check a pipeline file, then run it until it ends. Exit status: 0 done, 1 runtime error, 2 "
      "invalid pipeline, 130 aborted (a second Ctrl-C). The first Ctrl-C finishes cleanly "
      "(end-of-stream).");
  add_common(run, *opts);
  run->add_option(
         "--json", opts->json_file,
         "Write a summary (frames, durations, message counts, status) to FILE ('-': stdout)")
      ->type_name("FILE");
  run->add_flag("-q,--quiet", opts->quiet,
                "Print only warnings and errors (and the final status unless it is a success); no "
                "element messages");
  run->add_flag("-v,--verbose", opts->verbose,
                "Print state changes and the full debug text of errors");
  run->callback([opts] {
    set_progress_quiet(opts->quiet);
    mp::Spec spec;
    mp::BuildInfo info;
    std::vector<mp::Problem> problems;
    GstElement* pipe = load_and_build(*opts, spec, info, problems, /*run=*/true);
    if (!pipe) {
      if (!opts->json_file.empty())
        write_json(opts->json_file, {{"file", opts->file},
                                     {"status", "invalid"},
                                     {"exit_code", kExitInvalid},
                                     {"problems", problems_json(problems)}});
      set_exit(kExitInvalid);
      return;
    }
    Runner runner(*opts, std::move(spec), std::move(info));
    set_exit(runner.run(pipe));
  });

  auto vopts = std::make_shared<Options>();
  CLI::App* val = root.add_subcommand(
      "validate",
      "Check a pipeline file without running it: every problem is printed as file:line:column. "
      "Exit status 0 valid, 2 invalid.");
  add_common(val, *vopts);
  val->add_option("--json", vopts->json_file,
                  "Write the result and the problems to FILE ('-': stdout)")
      ->type_name("FILE");
  val->callback([vopts] {
    mp::Spec spec;
    mp::BuildInfo info;
    std::vector<mp::Problem> problems;
    GstElement* pipe = load_and_build(*vopts, spec, info, problems, /*run=*/false);
    json j{
        {"file", vopts->file}, {"valid", pipe != nullptr}, {"problems", problems_json(problems)}};
    if (pipe) {
      DotWriter(vopts->dot_dir).dump(pipe, "validate");
      gst_object_unref(pipe);
      std::cout << vopts->file << ": valid: pipeline '" << spec.name << "', " << info.elements
                << (info.elements == 1 ? " element" : " elements");
      if (!spec.launch) {
        std::cout << ", " << info.links << (info.links == 1 ? " link" : " links");
        if (info.dynamic_links) std::cout << " (+" << info.dynamic_links << " when pads appear)";
      }
      std::cout << "\n";
      j["pipeline"] = spec.name;
      j["elements"] = info.elements;
      j["links"] = info.links;
    }
    write_json(vopts->json_file, j);
    set_exit(pipe ? kExitDone : kExitInvalid);
  });
});

}  // namespace mimic::cli
