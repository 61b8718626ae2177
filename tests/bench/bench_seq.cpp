// Benchmark of segmentation and sequence preparation (core/segment.hpp, core/resample.hpp) and of
// the seqbuffer element; also what prepare() makes of the MSR Action3D 2D skeletons when present.
// Usage: bench_seq [msr-folder]   (prints a Markdown-ready report on stdout)
#include <gst/gst.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/segment.hpp"
#include "elements/streams.hpp"

using namespace mimic;
using Clock = std::chrono::steady_clock;

namespace {

// A 20-marker 2D figure at 15 fps that stands, raises a limb, returns, with a little noise.
std::vector<Frame> synthetic(std::size_t n, const Layout& l) {
  std::vector<Frame> out;
  out.reserve(n);
  std::uint64_t seed = 12345;
  auto noise = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return (double(seed >> 11) / double(1ull << 53) - 0.5) * 0.2;
  };
  for (std::size_t j = 0; j < n; ++j) {
    Frame f(l.size());
    f.time = double(j) / 15.0;
    const double phase = std::fmod(f.time, 6.0);  // 2 s rest, 2 s up, 2 s down
    const double lift = phase < 2 ? 0 : (phase < 4 ? (phase - 2) / 2 : (6 - phase) / 2);
    for (std::size_t k = 0; k < l.size(); ++k) {
      const double x = 100 + 10 * double(k % 5), y = 50 + 12 * double(k / 5);
      f.markers[k] = Marker::at(x + noise(), y - (k == 12 ? 60 * lift : 0) + noise());
    }
    if (j % 97 == 0) f.markers[j % l.size()] = Marker{};
    out.push_back(std::move(f));
  }
  return out;
}

template <class F>
double best_seconds(int runs, F&& fn) {
  double best = 1e300;
  for (int r = 0; r < runs; ++r) {
    auto t0 = Clock::now();
    fn();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

Layout layout20() {
  std::vector<std::string> names;
  for (int k = 0; k < 20; ++k) names.push_back("m" + std::to_string(k));
  return Layout(names, 2);
}

void bench_core() {
  const Layout l = layout20();
  const auto frames = synthetic(150000, l);  // 10^4 s at 15 fps
  struct Case {
    const char* name;
    SegmentConfig c;
  };
  std::vector<Case> cases;
  SegmentConfig w;
  w.window.length = 4.0;
  w.prepare.frames = 16;
  cases.push_back({"window 4 s, no overlap", w});
  w.window.hop = 0.5;
  cases.push_back({"window 4 s, hop 0.5 s", w});
  w.prepare.normalise = {Normalisation::root_scale, "m2", RootReference::frame, "m2", "m17"};
  cases.push_back({"window 4 s, hop 0.5 s, root-scale", w});
  SegmentConfig m;
  m.mode = SegmentMode::motion;
  cases.push_back({"motion", m});
  std::printf("| case | frames | sequences | dropped | best of 3 (s) | frames/s | sequences/s |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- |\n");
  for (const Case& cs : cases) {
    std::size_t seqs = 0;
    std::vector<SegmentResult> dropped;
    const double s = best_seconds(3, [&] {
      dropped.clear();
      seqs = segment_all(l, frames, cs.c, &dropped).size();
    });
    std::map<std::string, std::size_t> why;
    for (const SegmentResult& r : dropped) ++why[to_string(r.reason)];
    std::string drops;
    for (const auto& [k, n] : why)
      drops += (drops.empty() ? "" : ", ") + std::to_string(n) + " " + k;
    std::printf("| %s | %zu | %zu | %s | %.3f | %.3g | %.3g |\n", cs.name, frames.size(), seqs,
                drops.empty() ? "none" : drops.c_str(), s, double(frames.size()) / s,
                double(seqs) / s);
  }
}

guint received = 0;
GstFlowReturn count_chain(GstPad*, GstObject*, GstBuffer* b) {
  ++received;
  gst_buffer_unref(b);
  return GST_FLOW_OK;
}

// The element between two bare pads (no gstreamer-check needed here).
void bench_element() {
  const Layout l = layout20();
  const auto frames = synthetic(30000, l);
  std::vector<GstBuffer*> bufs;
  for (const Frame& f : frames) {
    GstBuffer* b = gst::frame_to_buffer(l, f);
    GST_BUFFER_PTS(b) = GstClockTime(std::llround(f.time * GST_SECOND));
    bufs.push_back(b);
  }
  double best = 1e300;
  for (int r = 0; r < 3; ++r) {
    GstElement* e = gst_element_factory_make("seqbuffer", nullptr);
    if (!e) {
      std::printf("\nseqbuffer not found (set GST_PLUGIN_PATH): element benchmark skipped\n");
      break;
    }
    g_object_set(e, "window", 4.0, "hop", 0.5, "frames", 16u, nullptr);
    GstPad* src = gst_pad_new("src", GST_PAD_SRC);
    GstPad* sink = gst_pad_new("sink", GST_PAD_SINK);
    gst_pad_set_chain_function(sink, count_chain);
    GstPad* esink = gst_element_get_static_pad(e, "sink");
    GstPad* esrc = gst_element_get_static_pad(e, "src");
    gst_pad_link(src, esink);
    gst_pad_link(esrc, sink);
    gst_pad_set_active(src, TRUE);
    gst_pad_set_active(sink, TRUE);
    gst_element_set_state(e, GST_STATE_PLAYING);
    gst_pad_push_event(src, gst_event_new_stream_start("bench"));
    GstCaps* caps = gst::markers_caps(l, 15, 1);
    gst_pad_push_event(src, gst_event_new_caps(caps));
    gst_caps_unref(caps);
    GstSegment seg;
    gst_segment_init(&seg, GST_FORMAT_TIME);
    gst_pad_push_event(src, gst_event_new_segment(&seg));
    received = 0;
    auto t0 = Clock::now();
    for (GstBuffer* b : bufs) gst_pad_push(src, gst_buffer_ref(b));
    gst_pad_push_event(src, gst_event_new_eos());
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
    gst_element_set_state(e, GST_STATE_NULL);
    gst_object_unref(esink);
    gst_object_unref(esrc);
    gst_object_unref(src);
    gst_object_unref(sink);
    gst_object_unref(e);
  }
  for (GstBuffer* b : bufs) gst_buffer_unref(b);
  if (best < 1e300)
    std::printf(
        "\nseqbuffer element (window=4 hop=0.5 frames=16, 20 markers, pads pushed "
        "directly): %zu buffers in, %u sequences out, best of 3 %.3f s = %.3g frames/s\n",
        frames.size(), received, best, double(frames.size()) / best);
}

// MSR Action3D 2D skeletons: each file as one segment through prepare(), u=v=0 and overflow
// garbage as missing; how many survive the default max-gap / max-missing.
void bench_msr(const std::string& dir) {
  if (!std::filesystem::is_directory(dir)) {
    std::printf("\nMSR Action3D folder %s absent: skipped\n", dir.c_str());
    return;
  }
  // Joint names in file order (README.txt of the data set).
  const Layout l({"lshoulder", "rshoulder", "neck",   "spine",  "lhip",  "rhip",  "hipc",
                  "lelbow",    "relbow",    "lwrist", "rwrist", "lhand", "rhand", "lknee",
                  "rknee",     "lankle",    "rankle", "lfoot",  "rfoot", "head"},
                 2);
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".txt" &&
        e.path().filename().string().find("_skeleton") != std::string::npos)
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  PrepareConfig c;
  c.frames = 16;
  c.normalise = {Normalisation::root_scale, "hipc", RootReference::frame, "hipc", "neck"};
  std::map<std::string, std::size_t> outcome;
  std::size_t total_frames = 0;
  double seconds = 0;
  for (const auto& p : files) {
    std::ifstream in(p);
    std::vector<double> v;
    double x;
    while (in >> x) v.push_back(x);
    const std::size_t n = v.size() / 80;
    std::vector<Frame> frames;
    for (std::size_t j = 0; j < n; ++j) {
      Frame f(20);
      f.time = double(j) / 15.0;
      for (std::size_t k = 0; k < 20; ++k) {
        const double u = v[(j * 20 + k) * 4], w = v[(j * 20 + k) * 4 + 1];
        if ((u != 0 || w != 0) && w < 1e6) f.markers[k] = Marker::at(u, w);
      }
      frames.push_back(std::move(f));
    }
    total_frames += n;
    auto t0 = Clock::now();
    Prepared r = prepare(l, frames, c);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    ++outcome[r.ok() ? "kept" : to_string(r.reason)];
  }
  std::printf(
      "\nMSR Action3D 2D (Li, Zhang & Liu 2010): %zu files, %zu frames, each file one "
      "segment through prepare(q=16, max-gap 0.2 s, max-missing 0.2, root-scale "
      "hipc/neck); %.3f s in prepare (%.3g frames/s)\n",
      files.size(), total_frames, seconds, double(total_frames) / seconds);
  std::printf("| outcome | files |\n| --- | --- |\n");
  for (const auto& [k, n] : outcome) std::printf("| %s | %zu |\n", k.c_str(), n);
}

}  // namespace

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  std::printf("## seqbuffer / segmentation\n\n");
  bench_core();
  bench_element();
  bench_msr(argc > 1 ? argv[1] : "../shared/data/msr-action3d-2d");
  return 0;
}
