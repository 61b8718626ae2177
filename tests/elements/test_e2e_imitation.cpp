// End-to-end imitation through real pipelines (issue 6): humanoidsrc video ! markertrack !
// seqbuffer ! ipca (! lda-synth), built with gst_parse_launch, results collected from the bus and
// from fakesink handoffs.
//
// Training: 6 behaviours x 5 labelled repetitions, cut by seqbuffer mode=labels (the performer's
// label boundaries), learned by ipca and lda-synth.
//
// Unlabelled performances: humanoidsrc attaches the true label (MimicLabelMeta) to every frame; a
// pad probe after markertrack records it (the truth, for scoring only) and REMOVES it, so nothing
// downstream can see it. seqbuffer mode=motion cuts the stream into behaviours by motion alone
// (leaving the rest pose and coming back), ipca classifies each (and, in a second branch,
// self-trains). Each classified segment is scored against the performance it overlaps most; a
// performance with no segment, or with more than one, and a segment overlapping no performance are
// errors. An oracle branch (mode=labels, the performer's boundaries, labels kept) tells
// segmentation errors from classification errors. Everything runs in one test so that training is
// done once, and the three branches share one rendering and tracking of the stream.
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "core/blend.hpp"
#include "core/markers.hpp"
#include "core/resample.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"

using namespace mimic;

namespace {

// 320x240, as pipelines/classify.yaml and demo.yaml: the same results as 640x480 here (checked:
// 60/60 in every branch, blend accuracy 0.9785 both) at a quarter of the pixels, so the test stays
// a few seconds, also under a sanitizer.
const char* kVideoCaps = "video/x-raw,width=320,height=240";
const char* kAll = "M1,M2,M3,M4,M5,M6";

struct Collected {
  std::mutex lock;
  std::vector<GstBuffer*> buffers;
  GstCaps* caps = nullptr;
  ~Collected() {
    for (GstBuffer* b : buffers) gst_buffer_unref(b);
    if (caps) gst_caps_unref(caps);
  }
};

void on_handoff(GstElement*, GstBuffer* buf, GstPad* pad, gpointer user) {
  auto* c = static_cast<Collected*>(user);
  std::lock_guard<std::mutex> g(c->lock);
  if (!c->caps) c->caps = gst_pad_get_current_caps(pad);
  c->buffers.push_back(gst_buffer_ref(buf));
}

struct RunResult {
  std::string error;                    // empty when the pipeline reached EOS
  std::vector<GstStructure*> messages;  // element messages, in order...
  std::vector<std::string> sources;     // ...and the names of the elements that posted them
  // The messages called `name`, from the element called `source` when given.
  std::vector<GstStructure*> named(const char* name, const char* source = nullptr) const {
    std::vector<GstStructure*> out;
    for (std::size_t i = 0; i < messages.size(); ++i)
      if (gst_structure_has_name(messages[i], name) && (!source || sources[i] == source))
        out.push_back(messages[i]);
    return out;
  }
  ~RunResult() {
    for (GstStructure* s : messages) gst_structure_free(s);
  }
};

// Runs `description` to EOS. A fakesink named "out" (if any) gets its buffers collected;
// `setup` (if any) is called with the pipeline before it starts.
void run(const std::string& description, RunResult& result, Collected* out = nullptr,
         const std::function<void(GstElement*)>& setup = {}, int timeout_s = 600) {
  GError* err = nullptr;
  GstElement* p =
      gst_parse_launch_full(description.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  if (!p) {
    result.error = std::string("parse: ") + (err ? err->message : "failed");
    if (err) g_error_free(err);
    return;
  }
  if (out) {
    GstElement* sink = gst_bin_get_by_name(GST_BIN(p), "out");
    if (sink) {
      g_object_set(sink, "signal-handoffs", TRUE, nullptr);
      g_signal_connect(sink, "handoff", G_CALLBACK(on_handoff), out);
      gst_object_unref(sink);
    }
  }
  if (setup) setup(p);
  GstBus* bus = gst_element_get_bus(p);
  gst_element_set_state(p, GST_STATE_PLAYING);
  for (;;) {
    GstMessage* m = gst_bus_timed_pop_filtered(
        bus, GstClockTime(timeout_s) * GST_SECOND,
        GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS | GST_MESSAGE_ELEMENT));
    if (!m) {
      result.error = "timeout";
      break;
    }
    const GstMessageType t = GST_MESSAGE_TYPE(m);
    if (t == GST_MESSAGE_ELEMENT) {
      if (gst_message_get_structure(m)) {
        result.messages.push_back(gst_structure_copy(gst_message_get_structure(m)));
        result.sources.push_back(GST_MESSAGE_SRC_NAME(m) ? GST_MESSAGE_SRC_NAME(m) : "");
      }
    } else if (t == GST_MESSAGE_ERROR) {
      GError* e = nullptr;
      gchar* dbg = nullptr;
      gst_message_parse_error(m, &e, &dbg);
      result.error = std::string(e->message) + " | " + (dbg ? dbg : "");
      g_error_free(e);
      g_free(dbg);
    }
    gst_message_unref(m);
    if (t != GST_MESSAGE_ELEMENT) break;
  }
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(p);
}

std::string source(const std::string& behaviours, int repetitions, int seed) {
  return "humanoidsrc behaviours=" + behaviours + " repetitions=" + std::to_string(repetitions) +
         " seed=" + std::to_string(seed) + " ! " + kVideoCaps +
         " ! markertrack ! seqbuffer mode=labels meta=tracked";
}

// The performer's truth, recorded on markertrack's source pad, and the label meta removed there.
struct Performance {
  double begin = 0, end = 0;  // first and last frame time, s
  std::string label;
};
struct Truth {
  std::mutex lock;
  std::vector<std::pair<double, std::string>> frames;  // time, label ("rest" between)
  int stripped = 0;
  std::vector<Performance> performances() {
    std::vector<Performance> out;
    bool open = false;  // the last performance goes on
    for (const auto& [t, label] : frames) {
      const bool active = !label.empty() && label != "rest";
      if (active && open && out.back().label == label) {
        out.back().end = t;
      } else if (active) {
        out.push_back({t, t, label});
        open = true;
      } else {
        open = false;
      }
    }
    return out;
  }
};

// On the pad into a motion branch: records the truth (when `user` is a Truth) and removes the
// label meta. The tee shares the buffer with the other branches, so it is copied first (the
// oracle branch keeps its labels).
GstPadProbeReturn strip_label(GstPad*, GstPadProbeInfo* info, gpointer user) {
  auto* truth = static_cast<Truth*>(user);
  GstBuffer* buf = GST_PAD_PROBE_INFO_BUFFER(info);
  const auto label = gst::get_label_meta(buf);
  if (truth) {
    std::lock_guard<std::mutex> g(truth->lock);
    truth->frames.emplace_back(double(GST_BUFFER_PTS(buf)) / GST_SECOND, label.value_or(""));
    truth->stripped += label.has_value();
  }
  if (label) {
    buf = gst_buffer_make_writable(buf);
    GstCustomMeta* m = gst_buffer_get_custom_meta(buf, gst::kLabelMeta);
    if (m) gst_buffer_remove_meta(buf, reinterpret_cast<GstMeta*>(m));
    GST_PAD_PROBE_INFO_DATA(info) = buf;
  }
  return GST_PAD_PROBE_OK;
}

void add_probe(GstElement* pipeline, const char* element, GstPadProbeCallback cb, gpointer user) {
  GstElement* e = gst_bin_get_by_name(GST_BIN(pipeline), element);
  ASSERT_NE(e, nullptr) << element;
  GstPad* sink = gst_element_get_static_pad(e, "sink");
  gst_pad_add_probe(sink, GST_PAD_PROBE_TYPE_BUFFER, cb, user, nullptr);
  gst_object_unref(sink);
  gst_object_unref(e);
}

struct Score {
  int performances = 0, segments = 0;  // true performances, classified segments
  int correct = 0, unknown = 0, learned = 0, labelled = 0;
  int unmatched = 0, missed = 0, split = 0;  // segments over no performance; performances with
                                             // no segment, with more than one
  double min_iou = 1.0, mean_iou = 0.0;
  // Correct performances over performances plus segments that match none.
  double accuracy() const {
    return performances + unmatched ? double(correct) / (performances + unmatched) : 0.0;
  }
};

// Scores every ipca-classification against the performance its segment overlaps most.
Score score(const RunResult& r, const char* ipca, const std::vector<Performance>& truth) {
  Score s;
  s.performances = int(truth.size());
  std::vector<std::vector<std::pair<std::string, bool>>> got(truth.size());  // label, ok
  for (GstStructure* m : r.named("ipca-classification", ipca)) {
    ++s.segments;
    const gchar* label = gst_structure_get_string(m, "label");
    gboolean unknown = FALSE, learned = FALSE;
    gst_structure_get_boolean(m, "unknown", &unknown);
    gst_structure_get_boolean(m, "learned", &learned);
    s.unknown += unknown;
    s.learned += learned;
    s.labelled += gst_structure_has_field(m, "true-label");
    guint64 ts = 0, dur = 0;
    gst_structure_get_uint64(m, "timestamp", &ts);
    gst_structure_get_uint64(m, "duration", &dur);
    const double b = double(ts) / GST_SECOND, e = double(ts + dur) / GST_SECOND;
    double best = 0;
    std::size_t at = truth.size();
    for (std::size_t i = 0; i < truth.size(); ++i) {
      const double o = std::min(e, truth[i].end) - std::max(b, truth[i].begin);
      if (o > best) {
        best = o;
        at = i;
      }
    }
    if (at == truth.size()) {
      ++s.unmatched;
      std::printf("  segment %.2f-%.2f s overlaps no performance\n", b, e);
      continue;
    }
    const double iou = best / (std::max(e, truth[at].end) - std::min(b, truth[at].begin));
    s.min_iou = std::min(s.min_iou, iou);
    s.mean_iou += iou;
    got[at].emplace_back(label ? label : "", !unknown && label && truth[at].label == label);
  }
  const int matched = s.segments - s.unmatched;
  if (matched) s.mean_iou /= matched;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (got[i].empty()) {
      ++s.missed;
      std::printf("  performance %s %.2f-%.2f s: no segment\n", truth[i].label.c_str(),
                  truth[i].begin, truth[i].end);
    } else if (got[i].size() > 1) {
      ++s.split;
      std::printf("  performance %s %.2f-%.2f s: %zu segments\n", truth[i].label.c_str(),
                  truth[i].begin, truth[i].end, got[i].size());
    } else if (got[i][0].second) {
      ++s.correct;
    } else {
      std::printf("  performance %s %.2f-%.2f s: classified %s\n", truth[i].label.c_str(),
                  truth[i].begin, truth[i].end, got[i][0].first.c_str());
    }
  }
  return s;
}

void print(const char* what, const Score& s) {
  std::printf(
      "%s: %d performances, %d segments (IoU with the performance min %.2f mean %.2f); %d "
      "correct (%.3f), %d unknown, %d missed, %d split, %d over no performance, %d learned\n",
      what, s.performances, s.segments, s.min_iou, s.mean_iou, s.correct, s.accuracy(), s.unknown,
      s.missed, s.split, s.unmatched, s.learned);
}

std::string tmp_dir() { return mimic_test::temp_dir("e2e"); }

TEST(E2eImitation, TrainClassifySelfTrainAndBlend) {
  g_setenv("GST_PLUGIN_PATH", MIMIC_PLUGIN_DIR, FALSE);
  g_setenv("GST_REGISTRY", MIMIC_BINARY_DIR "/test-registry.bin", FALSE);
  gst_init(nullptr, nullptr);
  gst::register_metas();
  const std::string dir = tmp_dir();
  const std::string model = dir + "/e2e.mimicmodel";
  const std::string selfmodel = dir + "/e2e-self.mimicmodel";

  // 1. Training: 6 behaviours x 5 labelled repetitions, learned by ipca and lda-synth; lda-synth
  //    synthesises M2+M5 and the relative-trace choice of 4 at EOS.
  RunResult train;
  Collected synth;
  run(source(kAll, 5, 1) + " ! ipca mode=train model-location=" + model +
          " ! lda-synth blend=M2+M5 select=auto select-count=4 ! fakesink name=out",
      train, &synth);
  ASSERT_EQ(train.error, "");
  ASSERT_TRUE(std::filesystem::exists(model));
  // Train mode with labelled input posts no classification (nothing is classified).
  EXPECT_TRUE(train.named("ipca-classification").empty());

  // The relative-trace choice of 4 of 6 is posted.
  auto choice = train.named("lda-synth-choice");
  ASSERT_EQ(choice.size(), 1u);
  guint count = 0, classes = 0;
  EXPECT_TRUE(gst_structure_get_uint(choice[0], "count", &count));
  EXPECT_TRUE(gst_structure_get_uint(choice[0], "classes", &classes));
  EXPECT_EQ(count, 4u);
  EXPECT_EQ(classes, 6u);
  const gchar* chosen = gst_structure_get_string(choice[0], "chosen");
  ASSERT_NE(chosen, nullptr);
  std::printf("relative-trace choice of 4 of 6: %s\n", chosen);

  // 2.-3. One pass over a new stream of 60 performances (10 rounds of M1..M6 in random order),
  //    rendered and tracked once, teed to three branches:
  //    cls    motion segments, unlabelled (the probe removes the labels), ipca classify;
  //    self   the same, ipca self-train on a copy of the model: decisions must stay >= 98% correct
  //           while the model learns from its own decisions (there are no labels to learn from);
  //    oracle label segments (the performer's boundaries), ipca classify: tells segmentation
  //           errors from classification errors.
  std::filesystem::copy_file(model, selfmodel, std::filesystem::copy_options::overwrite_existing);
  const std::string sink = " ! fakesink sync=false async=false";
  const std::string cut = " ! seqbuffer mode=motion meta=tracked";
  RunResult cls;
  Truth truth;
  run("humanoidsrc behaviours=random repetitions=10 seed=2 ! " + std::string(kVideoCaps) +
          " ! markertrack ! tee name=t" +  //
          " t. ! queue name=to_cls" + cut +
          " ! ipca name=cls mode=classify model-location=" + model + sink +  //
          " t. ! queue name=to_self" + cut +
          " ! ipca name=self mode=self-train model-location=" + selfmodel + sink +  //
          " t. ! queue name=to_oracle ! seqbuffer mode=labels meta=tracked" +
          " ! ipca name=oracle mode=classify model-location=" + model + sink,
      cls, nullptr, [&](GstElement* p) {
        add_probe(p, "to_cls", strip_label, &truth);
        add_probe(p, "to_self", strip_label, nullptr);
      });
  ASSERT_EQ(cls.error, "");
  const std::vector<Performance> performances = truth.performances();
  ASSERT_EQ(performances.size(), 60u);
  EXPECT_EQ(truth.stripped, int(truth.frames.size()));  // every frame came labelled: stripped

  const Score c = score(cls, "cls", performances);
  print("classify (motion segments)", c);
  EXPECT_EQ(c.labelled, 0);  // nothing downstream of the probe saw a label
  EXPECT_EQ(c.segments, 60);
  EXPECT_GE(c.accuracy(), 0.98);

  const Score st = score(cls, "self", performances);
  print("self-train (motion segments)", st);
  EXPECT_EQ(st.labelled, 0);
  EXPECT_EQ(st.segments, 60);
  EXPECT_GE(st.accuracy(), 0.98);
  EXPECT_GT(st.learned, 0);
  EXPECT_NE(std::filesystem::file_size(selfmodel), 0u);

  const Score o = score(cls, "oracle", performances);
  print("classify (oracle label segments)", o);
  EXPECT_EQ(o.labelled, 60);
  EXPECT_EQ(o.segments, 60);
  EXPECT_GE(o.accuracy(), 0.98);

  // 4. The M2+M5 blend against humanoidsrc's actual combined performance (same seed as training).
  RunResult actual_run;
  Collected actual;
  run(source("M2+M5", 1, 1) + " ! fakesink name=out", actual_run, &actual);
  ASSERT_EQ(actual_run.error, "");
  ASSERT_FALSE(actual.buffers.empty());
  std::string why;
  auto layout = gst::layout_from_caps(actual.caps, &why);
  ASSERT_TRUE(layout) << why;
  int q = 0;
  gst_structure_get_int(gst_caps_get_structure(actual.caps, 0), "frames", &q);
  Sequence act;
  ASSERT_TRUE(gst::buffer_to_sequence(actual.buffers[0], *layout, q, act));
  // seqbuffer normalised the performance for ipca (normalise=auto); lda-synth learns and plays in
  // the stream's coordinates (it undoes the same MimicNormaliseMeta), so the actual performance is
  // compared there too: both sides in pixels of the tracked video.
  const auto undo = gst::get_normalise_meta(actual.buffers[0]);
  ASSERT_TRUE(undo.has_value());
  denormalise(*layout, act.X, *undo);

  ASSERT_NE(synth.caps, nullptr);
  auto slayout = gst::layout_from_caps(synth.caps, &why);
  ASSERT_TRUE(slayout) << why;
  ASSERT_EQ(slayout->names_string(), layout->names_string());
  std::vector<Frame> blend;
  for (GstBuffer* b : synth.buffers) {
    if (gst::get_label_meta(b).value_or("") != "M2+M5") continue;
    Frame f;
    ASSERT_TRUE(gst::buffer_to_frame(b, *slayout, f));
    blend.push_back(f);
  }
  ASSERT_GE(blend.size(), 2u);
  const Sequence syn = resample(*slayout, blend, std::size_t(q));
  const double acc = accuracy(act.X, syn.X);
  const double dacc = displacement_accuracy(act.X, syn.X, act.X.col(0));
  std::printf("M2+M5 blend: accuracy %.4f (displacement accuracy %.4f), %zu frames -> q=%d\n", acc,
              dacc, blend.size(), q);
  EXPECT_GE(acc, 0.95);
  std::filesystem::remove_all(dir);
}

}  // namespace
