// End-to-end imitation through real pipelines (issue 6): humanoidsrc video ! markertrack !
// seqbuffer ! ipca (! lda-synth), built with gst_parse_launch, results collected from the bus and
// from fakesink handoffs.
//
// "Unlabelled" performances: humanoidsrc always attaches the true label (MimicLabelMeta), and
// seqbuffer mode=labels uses the label *boundaries* to cut one sequence per performance. In
// classify and self-train mode ipca never reads the label for its decision or for learning
// (elements/ipca.cpp); it only copies it into the message as true-label, which is what the test
// scores against. So the segmentation is oracle (the extent of each performance is known), the
// classification is blind. Everything runs in one test so that the 3600-frame training is done
// once.
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "core/blend.hpp"
#include "core/markers.hpp"
#include "core/resample.hpp"
#include "elements/streams.hpp"

using namespace mimic;

namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitizer = true;
#else
constexpr bool kSanitizer = false;
#endif
#else
constexpr bool kSanitizer = false;
#endif

// 640x480 in the normal build; a quarter of the pixels under a sanitizer (~3-5x slower).
const char* kVideoCaps =
    kSanitizer ? "video/x-raw,width=320,height=240" : "video/x-raw,width=640,height=480";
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
  std::vector<GstStructure*> messages;  // element messages, in order
  std::vector<GstStructure*> named(const char* name) const {
    std::vector<GstStructure*> out;
    for (GstStructure* s : messages)
      if (gst_structure_has_name(s, name)) out.push_back(s);
    return out;
  }
  ~RunResult() {
    for (GstStructure* s : messages) gst_structure_free(s);
  }
};

// Runs `description` to EOS. A fakesink named "out" (if any) gets its buffers collected.
void run(const std::string& description, RunResult& result, Collected* out = nullptr,
         int timeout_s = 600) {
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
      if (gst_message_get_structure(m))
        result.messages.push_back(gst_structure_copy(gst_message_get_structure(m)));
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

struct Score {
  int total = 0, correct = 0, unknown = 0, learned = 0;
  double accuracy() const { return total ? double(correct) / total : 0.0; }
};

Score score(const RunResult& r) {
  Score s;
  for (GstStructure* m : r.named("ipca-classification")) {
    const gchar* label = gst_structure_get_string(m, "label");
    const gchar* truth = gst_structure_get_string(m, "true-label");
    if (!truth) continue;
    ++s.total;
    gboolean unknown = FALSE, learned = FALSE;
    gst_structure_get_boolean(m, "unknown", &unknown);
    gst_structure_get_boolean(m, "learned", &learned);
    s.unknown += unknown;
    s.learned += learned;
    s.correct += !unknown && label && std::string(label) == truth;
  }
  return s;
}

std::string tmp_dir() {
  const char* t = g_getenv("MIMIC_TEST_TMP");
  std::filesystem::path p = t ? t : std::filesystem::temp_directory_path().string();
  p /= "e2e_imitation_" + std::to_string(::getpid());
  std::filesystem::create_directories(p);
  return p.string();
}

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

  // 2. 60 performances classified blind (true label used only for scoring).
  RunResult cls;
  run(source(kAll, 10, 2) + " ! ipca mode=classify model-location=" + model + " ! fakesink", cls);
  ASSERT_EQ(cls.error, "");
  const Score c = score(cls);
  std::printf("classify: %d/%d correct (%.3f), %d unknown\n", c.correct, c.total, c.accuracy(),
              c.unknown);
  EXPECT_EQ(c.total, 60);
  EXPECT_GE(c.accuracy(), 0.98);

  // 3. Self-training on the same 60 from a copy of the model: decisions stay >= 98% correct while
  //    the model learns from its own decisions (never from the true labels).
  std::filesystem::copy_file(model, selfmodel, std::filesystem::copy_options::overwrite_existing);
  RunResult self;
  run(source(kAll, 10, 2) + " ! ipca mode=self-train model-location=" + selfmodel + " ! fakesink",
      self);
  ASSERT_EQ(self.error, "");
  const Score st = score(self);
  std::printf("self-train: %d/%d correct (%.3f), %d learned\n", st.correct, st.total, st.accuracy(),
              st.learned);
  EXPECT_EQ(st.total, 60);
  EXPECT_GE(st.accuracy(), 0.98);
  EXPECT_GT(st.learned, 0);
  EXPECT_NE(std::filesystem::file_size(selfmodel), 0u);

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
