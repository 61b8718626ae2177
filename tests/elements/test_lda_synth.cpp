// lda-synth through GstHarness: labelled sequences of the test stick figure in, synthesised
// behaviours out as a marker stream. Expected values come from the core (core/lda.hpp,
// core/blend.hpp, core/relative_trace.hpp, core/playback.hpp) fed with the same sequences.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "base/error.hpp"
#include "core/blend.hpp"
#include "core/lda.hpp"
#include "core/markers.hpp"
#include "core/playback.hpp"
#include "core/relative_trace.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"
#include "tests/core/synth_test_data.hpp"

using namespace mimic;

namespace {

constexpr int kQ = 16;                          // frames per input sequence
constexpr GstClockTime kSpan = 4 * GST_SECOND;  // every input sequence covers 4 s

const Layout& figure_layout() {
  static const Layout l(
      {"head", "chest", "rhand", "relbow", "lelbow", "lhand", "waist", "rknee", "rfoot", "lknee",
       "lfoot"},
      2, {{0, 1}, {1, 3}, {3, 2}, {1, 4}, {4, 5}, {1, 6}, {6, 7}, {7, 8}, {6, 9}, {9, 10}});
  return l;
}

std::string tmp_path(const std::string& name) {
  return mimic_test::temp_dir("lda-synth") + "/" + name;
}

// The training set: reps performances of M1..M6, one after another in time.
std::vector<Sequence> training(int reps = 3, unsigned seed = 7) {
  std::mt19937 rng(seed);
  return synth_test::Figure().training(reps, kQ, rng);
}

LdaModel model_of(const std::vector<Sequence>& seqs, SampleSpace space = SampleSpace::kSpatial) {
  LdaModel m(LdaOptions{space, false});
  for (const Sequence& s : seqs) m.add(s);
  return m;
}

// What the element plays for one behaviour: n frames 1/rate apart.
Eigen::MatrixXd at_length(const Sequence& s, std::size_t n, double rate) {
  return resample(s, n, n > 1 ? double(n - 1) / rate : 0.0).X;
}

class LdaSynth : public mimic_test::ElementTest {
 protected:
  LdaSynth() : ElementTest("lda-synth") {}
  void start(int q = kQ) {
    h_ = gst_harness_new_with_element(element_, "sink", "src");
    GstCaps* caps = gst::sequence_caps(figure_layout(), q);
    gst_harness_set_src_caps(h_, caps);  // takes the caps
  }
  // Sequence k of the stream: PTS k * 4 s, duration 4 s (its span).
  GstBuffer* buffer(const Sequence& s, std::size_t k, bool with_label = true) {
    Sequence c = s;
    if (!with_label) c.label.clear();
    GstBuffer* b = gst::sequence_to_buffer(c);
    GST_BUFFER_PTS(b) = GstClockTime(k) * kSpan;
    GST_BUFFER_DURATION(b) = kSpan;
    return b;
  }
  void push(GstBuffer* b) { ASSERT_EQ(gst_harness_push(h_, b), GST_FLOW_OK); }
  void push_all(const std::vector<Sequence>& seqs) {
    for (std::size_t k = 0; k < seqs.size(); ++k) push(buffer(seqs[k], k));
  }
  bool send_eos() { return gst_harness_push_event(h_, gst_event_new_eos()); }
  // Frames back as a matrix (rows x frames).
  static Eigen::MatrixXd matrix(const std::vector<GstBuffer*>& v, std::size_t from = 0,
                                std::size_t n = std::size_t(-1)) {
    const Layout& l = figure_layout();
    n = std::min(n, v.size() - from);
    Eigen::MatrixXd X(Eigen::Index(l.rows()), Eigen::Index(n));
    for (std::size_t j = 0; j < n; ++j) {
      Frame f;
      EXPECT_TRUE(gst::buffer_to_frame(v[from + j], l, f));
      for (std::size_t m = 0; m < l.size(); ++m)
        for (int d = 0; d < 2; ++d)
          X(Eigen::Index(2 * m + std::size_t(d)), Eigen::Index(j)) = f.markers[m].p[std::size_t(d)];
    }
    return X;
  }
  // Element messages of the given name (caller unrefs).
  std::vector<GstMessage*> messages(const char* name) {
    std::vector<GstMessage*> out;
    while (GstMessage* m = gst_bus_pop_filtered(bus_, GST_MESSAGE_ELEMENT)) {
      if (gst_structure_has_name(gst_message_get_structure(m), name))
        out.push_back(m);
      else
        gst_message_unref(m);
    }
    return out;
  }
  // True once an EOS event reached the harness's sink (after every buffer pushed before it).
  bool saw_eos() {
    bool eos = false;
    while (GstEvent* e = gst_harness_try_pull_event(h_)) {
      if (GST_EVENT_TYPE(e) == GST_EVENT_EOS) eos = true;
      gst_event_unref(e);
    }
    return eos;
  }
  static void expect_continuous(const std::vector<GstBuffer*>& v, GstClockTime from, int fps_n,
                                int fps_d) {
    for (std::size_t k = 0; k < v.size(); ++k) {
      const GstClockTime t =
          from + gst_util_uint64_scale(k, GST_SECOND * guint64(fps_d), guint64(fps_n));
      const GstClockTime t1 =
          from + gst_util_uint64_scale(k + 1, GST_SECOND * guint64(fps_d), guint64(fps_n));
      ASSERT_EQ(GST_BUFFER_PTS(v[k]), t) << "frame " << k;
      ASSERT_EQ(GST_BUFFER_DURATION(v[k]), t1 - t) << "frame " << k;
    }
  }
};

}  // namespace

TEST_F(LdaSynth, BlendAtEosHasCapsFrameCountPtsAndCoreValues) {
  g_object_set(element_, "blend", "M2+M5", "behaviour-duration", 2.0, nullptr);
  GValue fr = G_VALUE_INIT;
  g_value_init(&fr, GST_TYPE_FRACTION);
  gst_value_set_fraction(&fr, 25, 1);
  g_object_set_property(G_OBJECT(element_), "framerate", &fr);
  g_value_unset(&fr);
  start();
  const auto seqs = training();
  push_all(seqs);
  EXPECT_EQ(gst_harness_buffers_received(h_), 0u);  // nothing before EOS
  ASSERT_TRUE(send_eos());
  auto out = pull_all();
  ASSERT_EQ(out.size(), 50u);  // 2 s at 25/1
  EXPECT_TRUE(saw_eos());

  GstCaps* caps = gst_pad_get_current_caps(h_->sinkpad);
  ASSERT_NE(caps, nullptr);
  const GstStructure* s = gst_caps_get_structure(caps, 0);
  EXPECT_STREQ(gst_structure_get_name(s), "application/x-mimic-markers");
  EXPECT_EQ(gst_structure_get_string(s, "markers"), figure_layout().names_string());
  int n = 0, d = 0;
  ASSERT_TRUE(gst_structure_get_fraction(s, "framerate", &n, &d));
  EXPECT_EQ(n, 25);
  EXPECT_EQ(d, 1);
  gst_caps_unref(caps);

  expect_continuous(out, 0, 25, 1);
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(out[0], GST_BUFFER_FLAG_DISCONT));
  EXPECT_FALSE(GST_BUFFER_FLAG_IS_SET(out[1], GST_BUFFER_FLAG_DISCONT));
  EXPECT_EQ(gst::get_label_meta(out[0]).value_or("?"), "M2+M5");

  const LdaModel model = model_of(seqs);
  const Eigen::MatrixXd want = at_length(blend(model, "M2+M5").sequence, 50, 25.0);
  EXPECT_LT((matrix(out) - want).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(counter("learned"), seqs.size());
  EXPECT_EQ(counter("frames-pushed"), 50u);
  unref(out);
}

TEST_F(LdaSynth, BlendM2M5MatchesTheCombinedPerformance) {
  g_object_set(element_, "blend", "M2+M5", "frames-per-behaviour", guint(kQ), nullptr);
  start();
  push_all(training(4, 11));
  ASSERT_TRUE(send_eos());
  auto out = pull_all();
  ASSERT_EQ(out.size(), std::size_t(kQ));
  // The performer doing M2 and M5 at once, without noise.
  synth_test::Figure fig;
  double a2[4], a5[4], both[4];
  synth_test::Figure::amplitudes_of(2, a2);
  synth_test::Figure::amplitudes_of(5, a5);
  for (int l = 0; l < 4; ++l) both[l] = a2[l] + a5[l];
  std::mt19937 rng(3);
  const Sequence actual = fig.perform(both, kQ, rng, 0.0, 0.0, 0.0);
  const double acc = accuracy(actual.X, matrix(out));
  EXPECT_GE(acc, 0.95);
  EXPECT_GE(displacement_accuracy(actual.X, matrix(out), fig.rest), 0.8);
  unref(out);
}

TEST_F(LdaSynth, NormalisedSequencesAreLearnedInTheStreamsCoordinates) {
  // seqbuffer normalises for ipca and attaches how (MimicNormaliseMeta); lda-synth undoes it, so
  // the blend it plays is the one learned from the raw sequences, in the stream's units.
  g_object_set(element_, "blend", "M2+M5", "frames-per-behaviour", guint(kQ), nullptr);
  start();
  const auto seqs = training();
  const NormaliseConfig n{Normalisation::centroid_scale, "", RootReference::first, "", ""};
  for (std::size_t k = 0; k < seqs.size(); ++k) {
    Sequence c = seqs[k];
    NormaliseTransform t;
    ASSERT_TRUE(normalise(figure_layout(), c, n, nullptr, &t));
    ASSERT_GT((c.X - seqs[k].X).cwiseAbs().maxCoeff(), 1.0);  // really another space
    GstBuffer* b = buffer(c, k);
    gst::set_normalise_meta(b, t);
    push(b);
  }
  ASSERT_TRUE(send_eos());
  auto out = pull_all();
  ASSERT_EQ(out.size(), std::size_t(kQ));
  const Eigen::MatrixXd want = at_length(blend(model_of(seqs), "M2+M5").sequence, kQ, 30.0);
  EXPECT_LT((matrix(out) - want).cwiseAbs().maxCoeff(), 1e-6);
  unref(out);
}

TEST_F(LdaSynth, MalformedNormaliseMetaIsAnError) {
  start();
  GstBuffer* b = buffer(training(1)[0], 0);
  NormaliseTransform t;
  t.scale = 2.0;
  t.origin = Eigen::MatrixXd::Zero(2, 3);  // 3 origins for 16 frames
  gst::set_normalise_meta(b, t);
  EXPECT_EQ(gst_harness_push(h_, b), GST_FLOW_ERROR);
  const auto e = errors();
  ASSERT_FALSE(e.empty());
  EXPECT_NE(e[0].find("normalisation cannot be undone"), std::string::npos) << e[0];
}

TEST_F(LdaSynth, SeveralBlendsPlayOneAfterAnother) {
  g_object_set(element_, "blend", "M1 ; M2+M5;M1:0.5+M4", "frames-per-behaviour", 10u,
               "post-messages", TRUE, nullptr);
  start();
  const auto seqs = training();
  push_all(seqs);
  ASSERT_TRUE(send_eos());
  auto out = pull_all();
  ASSERT_EQ(out.size(), 30u);
  expect_continuous(out, 0, 30, 1);
  const LdaModel model = model_of(seqs);
  const char* specs[] = {"M1", "M2+M5", "M1:0.5+M4"};
  for (std::size_t b = 0; b < 3; ++b) {
    const Eigen::MatrixXd want = at_length(blend(model, specs[b]).sequence, 10, 30.0);
    EXPECT_LT((matrix(out, 10 * b, 10) - want).cwiseAbs().maxCoeff(), 1e-9) << specs[b];
    EXPECT_EQ(gst::get_label_meta(out[10 * b]).value_or("?"), specs[b]);
  }
  auto msgs = messages("lda-synth");
  ASSERT_EQ(msgs.size(), 3u);
  for (std::size_t b = 0; b < 3; ++b) {
    const GstStructure* s = gst_message_get_structure(msgs[b]);
    EXPECT_EQ(gst_structure_get_string(s, "label"), std::string(specs[b]));
    guint64 pts = 0;
    guint frames = 0;
    ASSERT_TRUE(gst_structure_get_uint64(s, "pts", &pts));
    ASSERT_TRUE(gst_structure_get_uint(s, "frames", &frames));
    EXPECT_EQ(pts, GST_BUFFER_PTS(out[10 * b]));
    EXPECT_EQ(frames, 10u);
    gst_message_unref(msgs[b]);
  }
  unref(out);
}

TEST_F(LdaSynth, SelectAutoPostsTheCoreChoiceAndPlaysIt) {
  g_object_set(element_, "select", 1 /* auto */, "select-count", 4u, "frames-per-behaviour", 8u,
               nullptr);
  start();
  const auto seqs = training();
  push_all(seqs);
  ASSERT_TRUE(send_eos());
  auto out = pull_all();

  const LdaModel model = model_of(seqs);
  const ClassScalars sc = ClassScalars::from_model(model);
  const SubsetScore best = most_dissimilar(sc, 4);
  const auto ranking = rank_subsets(sc, 4);

  auto msgs = messages("lda-synth-choice");
  ASSERT_EQ(msgs.size(), 1u);
  const GstStructure* s = gst_message_get_structure(msgs[0]);
  EXPECT_EQ(gst_structure_get_string(s, "chosen"), subset_name(sc, best.mask));
  double j = 0;
  ASSERT_TRUE(gst_structure_get_double(s, "relative-trace", &j));
  EXPECT_NEAR(j, best.relative_trace, 1e-12);
  guint p = 0, c = 0;
  ASSERT_TRUE(gst_structure_get_uint(s, "count", &p));
  ASSERT_TRUE(gst_structure_get_uint(s, "classes", &c));
  EXPECT_EQ(p, 4u);
  EXPECT_EQ(c, 6u);
  const GValue* labels = gst_structure_get_value(s, "labels");
  ASSERT_NE(labels, nullptr);
  const auto members = best.members();
  ASSERT_EQ(gst_value_array_get_size(labels), members.size());
  for (guint i = 0; i < members.size(); ++i)
    EXPECT_EQ(g_value_get_string(gst_value_array_get_value(labels, i)), sc.labels[members[i]]);
  const GValue* top = gst_structure_get_value(s, "top");
  const GValue* top_j = gst_structure_get_value(s, "top-relative-trace");
  ASSERT_NE(top, nullptr);
  ASSERT_NE(top_j, nullptr);
  ASSERT_EQ(gst_value_array_get_size(top), 5u);
  for (guint i = 0; i < 5; ++i) {
    EXPECT_EQ(g_value_get_string(gst_value_array_get_value(top, i)),
              subset_name(sc, ranking[i].mask));
    EXPECT_NEAR(g_value_get_double(gst_value_array_get_value(top_j, i)), ranking[i].relative_trace,
                1e-12);
  }
  EXPECT_TRUE(gst_structure_has_field(s, "running-time"));
  EXPECT_TRUE(gst_structure_has_field(s, "stream-time"));
  for (GstMessage* m : msgs) gst_message_unref(m);

  // The chosen behaviours, one after another.
  ASSERT_EQ(out.size(), 4u * 8u);
  const auto eb = model.eigen_behaviours();
  for (std::size_t b = 0; b < members.size(); ++b) {
    const Eigen::MatrixXd want =
        at_length(model.synthesise(members[b], eb, SynthesisAnchor::kGrandMean), 8, 30.0);
    EXPECT_LT((matrix(out, 8 * b, 8) - want).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(gst::get_label_meta(out[8 * b]).value_or("?"), sc.labels[members[b]]);
  }
  unref(out);
}

TEST_F(LdaSynth, DeterminantCriterionPostsCoresDeterminantChoiceAndPlaysIt) {
  // criterion=determinant: the chosen subset is core's rank_subsets_by_determinant's first on
  // the same data (the class scatters kept although keep-scatter is false), where the relative
  // trace picks another one (so the check tells the criteria apart).
  g_object_set(element_, "select", 1 /* auto */, "select-count", 4u, "frames-per-behaviour", 8u,
               nullptr);
  gst_util_set_object_arg(G_OBJECT(element_), "criterion", "determinant");
  start();
  const auto seqs = training();
  push_all(seqs);
  ASSERT_TRUE(send_eos());
  auto out = pull_all();

  LdaModel model(LdaOptions{SampleSpace::kSpatial, true});
  for (const Sequence& q : seqs) model.add(q);
  const ClassScalars sc = ClassScalars::from_model(model);
  const auto ranking = rank_subsets_by_determinant(model, 4);
  ASSERT_GE(ranking.size(), 5u);
  const SubsetScore& best = ranking.front();
  ASSERT_NE(best.mask, most_dissimilar(sc, 4).mask) << "the data cannot tell the criteria apart";

  auto msgs = messages("lda-synth-choice");
  ASSERT_EQ(msgs.size(), 1u);
  const GstStructure* s = gst_message_get_structure(msgs[0]);
  EXPECT_EQ(gst_structure_get_string(s, "chosen"), subset_name(sc, best.mask));
  EXPECT_STREQ(gst_structure_get_string(s, "criterion"), "determinant");
  double det = 0, j = 0;
  ASSERT_TRUE(gst_structure_get_double(s, "determinant", &det));
  EXPECT_NEAR(det, best.determinant, 1e-9 * (1 + std::abs(best.determinant)));
  ASSERT_TRUE(gst_structure_get_double(s, "relative-trace", &j));
  EXPECT_NEAR(j, best.relative_trace, 1e-12);
  const GValue* top = gst_structure_get_value(s, "top");
  ASSERT_NE(top, nullptr);
  ASSERT_EQ(gst_value_array_get_size(top), 5u);
  for (guint i = 0; i < 5; ++i)
    EXPECT_EQ(g_value_get_string(gst_value_array_get_value(top, i)),
              subset_name(sc, ranking[i].mask));
  for (GstMessage* m : msgs) gst_message_unref(m);

  // The chosen behaviours are what is played.
  const auto members = best.members();
  ASSERT_EQ(out.size(), members.size() * 8u);
  for (std::size_t b = 0; b < members.size(); ++b)
    EXPECT_EQ(gst::get_label_meta(out[8 * b]).value_or("?"), sc.labels[members[b]]);
  unref(out);
}

TEST_F(LdaSynth, MaxSpeedPlaysThroughTheCoreChain) {
  g_object_set(element_, "blend", "M1;M6", "frames-per-behaviour", 12u, "max-speed", 400.0,
               "rest-hold", 0.2, nullptr);
  start();
  const auto seqs = training();
  push_all(seqs);
  ASSERT_TRUE(send_eos());
  auto out = pull_all();
  const LdaModel model = model_of(seqs);
  std::vector<Sequence> items;
  for (const char* spec : {"M1", "M6"}) {
    Sequence s = resample(blend(model, spec).sequence, 12, 11.0 / 30.0);
    s.t_begin = 0.0;
    s.t_end = 11.0 / 30.0;
    s.label = spec;
    items.push_back(s);
  }
  ChainOptions o;
  o.rate = 30.0;
  o.max_speed = 400.0;
  o.hold_rest = 0.2;
  const ChainResult want = chain(model.rest_pose(), items, o);
  ASSERT_EQ(out.size(), want.sequence.frames());
  expect_continuous(out, 0, 30, 1);
  const Eigen::MatrixXd got = matrix(out);
  EXPECT_LT((got - want.sequence.X).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LE(max_marker_speed(got, 2, 30.0), 400.0 * (1 + 1e-9));
  EXPECT_LT((got.col(0) - model.rest_pose()).cwiseAbs().maxCoeff(), 1e-9);
  unref(out);
}

TEST_F(LdaSynth, UnknownBehaviourInBlendIsTheCoreError) {
  g_object_set(element_, "blend", "M2+M9", nullptr);
  start();
  const auto seqs = training(2);
  push_all(seqs);
  EXPECT_FALSE(send_eos());
  auto out = pull_all();
  EXPECT_TRUE(out.empty());
  std::string core_message;
  try {
    blend(model_of(seqs), "M2+M9");
  } catch (const Error& e) {
    core_message = e.what();
  }
  ASSERT_FALSE(core_message.empty());
  EXPECT_NE(core_message.find("M9"), std::string::npos);
  const auto errs = errors();
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_EQ(errs[0], core_message);
}

TEST_F(LdaSynth, BadBlendSyntaxFailsAtStart) {
  g_object_set(element_, "blend", "M1;M2++M5", nullptr);
  EXPECT_EQ(gst_element_set_state(element_, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  const auto errs = errors();
  ASSERT_EQ(errs.size(), 1u);
  std::string core_message;
  try {
    BlendSpec::parse("M2++M5");
  } catch (const Error& e) {
    core_message = e.what();
  }
  ASSERT_FALSE(core_message.empty());
  EXPECT_EQ(errs[0], core_message + " (blend part 2, \"M2++M5\")");
}

TEST_F(LdaSynth, NoTrainingDataAtEosIsAnError) {
  start();
  // Unlabelled sequences are not learned, only counted.
  const auto seqs = training(1);
  push(buffer(seqs[0], 0, false));
  push(buffer(seqs[1], 1, false));
  EXPECT_EQ(counter("ignored"), 2u);
  EXPECT_EQ(counter("learned"), 0u);
  EXPECT_FALSE(send_eos());
  const auto errs = errors();
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_NE(errs[0].find("No training data"), std::string::npos) << errs[0];
}

TEST_F(LdaSynth, ModelSavedAtEosAndLoadedAtStart) {
  const std::string path = tmp_path("lda_synth_model.lda");
  std::filesystem::remove(path);
  const auto seqs = training();
  g_object_set(element_, "model-location", path.c_str(), "blend", "M3", "frames-per-behaviour", 9u,
               nullptr);
  start();
  push_all(seqs);
  ASSERT_TRUE(send_eos());
  auto first = pull_all();
  ASSERT_EQ(first.size(), 9u);
  ASSERT_TRUE(std::filesystem::exists(path));
  LdaModel saved = LdaModel::load(path);
  LdaModel want = model_of(seqs);
  want.set_layout(figure_layout());
  EXPECT_EQ(saved.to_text(), want.to_text());

  // A second element learns nothing new and plays the same from the file.
  gst_harness_teardown(h_);
  h_ = nullptr;
  element_ = gst_element_factory_make("lda-synth", nullptr);
  gst_element_set_bus(element_, bus_);
  g_object_set(element_, "model-location", path.c_str(), "blend", "M3", "frames-per-behaviour", 9u,
               nullptr);
  start();
  ASSERT_TRUE(send_eos());
  auto second = pull_all();
  ASSERT_EQ(second.size(), 9u);
  EXPECT_EQ((matrix(first) - matrix(second)).cwiseAbs().maxCoeff(), 0.0);
  unref(first);
  unref(second);

  // A model learned on another marker layout is refused when the caps arrive.
  gst_harness_teardown(h_);
  h_ = nullptr;
  element_ = gst_element_factory_make("lda-synth", nullptr);
  gst_element_set_bus(element_, bus_);
  g_object_set(element_, "model-location", path.c_str(), nullptr);
  {
    std::vector<std::string> names = figure_layout().names();
    names[0] = "nose";
    h_ = gst_harness_new_with_element(element_, "sink", "src");
    gst_harness_set_src_caps(h_, gst::sequence_caps(Layout(names, 2), kQ));
    const auto errs = errors();
    ASSERT_GE(errs.size(), 1u);
    EXPECT_NE(errs[0].find("differ from the learned statistics"), std::string::npos) << errs[0];
  }

  // Damaged: one digit changed breaks the checksum; refused at start, naming the file.
  std::string text = saved.to_text();
  const std::size_t at = text.find_first_of("123456789", text.find('\n') + 1);
  text[at] = text[at] == '1' ? '2' : '1';
  {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    o << text;
  }
  gst_harness_teardown(h_);
  h_ = nullptr;
  element_ = gst_element_factory_make("lda-synth", nullptr);
  gst_element_set_bus(element_, bus_);
  g_object_set(element_, "model-location", path.c_str(), nullptr);
  EXPECT_EQ(gst_element_set_state(element_, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  const auto errs = errors();
  ASSERT_EQ(errs.size(), 1u);
  EXPECT_EQ(errs[0].rfind("model-location: ", 0), 0u) << errs[0];
  EXPECT_NE(errs[0].find(path), std::string::npos) << errs[0];
  std::filesystem::remove(path);
}

TEST_F(LdaSynth, ImitateAnswersEachClassifiedSequence) {
  g_object_set(element_, "trigger", 2 /* imitate */, "frames-per-behaviour", 6u, nullptr);
  start();
  const auto seqs = training(2);  // 12 labelled sequences, each answered with its own class
  push_all(seqs);
  EXPECT_EQ(counter("answered"), 12u);
  auto out = pull_all();
  // Answers are 0.2 s long and start every 4 s: each hole after the first answer is a GAP event.
  std::vector<std::pair<GstClockTime, GstClockTime>> gaps;
  while (GstEvent* e = gst_harness_try_pull_event(h_)) {
    if (GST_EVENT_TYPE(e) == GST_EVENT_GAP) {
      GstClockTime t = 0, d = 0;
      gst_event_parse_gap(e, &t, &d);
      gaps.emplace_back(t, d);
    }
    gst_event_unref(e);
  }
  ASSERT_EQ(gaps.size(), 11u);
  for (std::size_t k = 0; k < gaps.size(); ++k) {
    EXPECT_EQ(gaps[k].first, (k + 1) * kSpan + 200 * GST_MSECOND);
    EXPECT_EQ(gaps[k].first + gaps[k].second, (k + 2) * kSpan);
  }
  ASSERT_EQ(out.size(), 12u * 6u);
  // Answer k starts when input k ended (running time (k+1) * 4 s), frames 1/30 s apart.
  for (std::size_t k = 0; k < 12; ++k) {
    std::vector<GstBuffer*> part(out.begin() + std::ptrdiff_t(6 * k),
                                 out.begin() + std::ptrdiff_t(6 * k + 6));
    expect_continuous(part, (k + 1) * kSpan, 30, 1);
  }
  // The statistics learned so far (all 12): a classified, unlabelled M3 is answered with the
  // synthesis of M3.
  const LdaModel model = model_of(seqs);
  std::mt19937 rng(99);
  double a[4];
  synth_test::Figure::amplitudes_of(3, a);
  Sequence probe = synth_test::Figure().perform(a, kQ, rng);
  GstBuffer* b = buffer(probe, 12, false);
  gst::set_classification_meta(b, {"M3", 1.5, 0.7, false, false});
  push(b);
  auto answer = pull_all();
  ASSERT_EQ(answer.size(), 6u);
  expect_continuous(answer, 13 * kSpan, 30, 1);
  const Eigen::MatrixXd want =
      at_length(model.synthesise(*model.index_of("M3"), SynthesisAnchor::kGrandMean), 6, 30.0);
  EXPECT_LT((matrix(answer) - want).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(gst::get_label_meta(answer[0]).value_or("?"), "M3");
  // Rejected by the classifier: not answered, not learned.
  GstBuffer* r = buffer(probe, 13, false);
  gst::set_classification_meta(r, {"M3", 9.0, 0.1, true, false});
  push(r);
  EXPECT_EQ(gst_harness_buffers_in_queue(h_), 0u);
  EXPECT_EQ(counter("answered"), 13u);
  EXPECT_EQ(counter("learned"), 12u);
  EXPECT_EQ(counter("ignored"), 2u);
  // EOS with trigger=imitate only forwards EOS.
  ASSERT_TRUE(send_eos());
  EXPECT_EQ(gst_harness_buffers_in_queue(h_), 0u);
  EXPECT_TRUE(saw_eos());
  unref(out);
  unref(answer);
}

TEST_F(LdaSynth, ActionSignalSynthesisesNowAndFlushResetsTheTimeline) {
  g_object_set(element_, "trigger", 1 /* action */, "blend", "M4", "frames-per-behaviour", 5u,
               nullptr);
  start();
  gboolean ok = TRUE;
  g_signal_emit_by_name(element_, "synthesise", &ok);
  EXPECT_FALSE(ok);  // nothing learned yet
  push_all(training(2));
  EXPECT_EQ(gst_harness_buffers_in_queue(h_), 0u);
  g_signal_emit_by_name(element_, "synthesise", &ok);
  EXPECT_TRUE(ok);
  g_signal_emit_by_name(element_, "synthesise", &ok);
  EXPECT_TRUE(ok);
  auto out = pull_all();
  ASSERT_EQ(out.size(), 10u);
  expect_continuous(out, 0, 30, 1);  // the second run continues the first

  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_start()));
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_stop(TRUE)));
  g_signal_emit_by_name(element_, "synthesise", &ok);
  EXPECT_TRUE(ok);
  auto after = pull_all();
  ASSERT_EQ(after.size(), 5u);
  expect_continuous(after, 0, 30, 1);  // from 0 again
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(after[0], GST_BUFFER_FLAG_DISCONT));
  // Learning survived the flush (same values), and EOS with trigger=action plays nothing.
  EXPECT_EQ((matrix(after) - matrix(out, 0, 5)).cwiseAbs().maxCoeff(), 0.0);
  ASSERT_TRUE(send_eos());
  EXPECT_EQ(gst_harness_buffers_in_queue(h_), 0u);
  unref(out);
  unref(after);
}

TEST_F(LdaSynth, CapsWithoutFramesAreRefused) {
  h_ = gst_harness_new_with_element(element_, "sink", "src");
  gst_harness_set_src_caps_str(h_,
                               "application/x-mimic-sequence, markers=(string)\"a,b\", "
                               "bones=(string)\"a-b\", dims=(int)2");
  const auto errs = errors();
  // The harness's pad re-sends the refused sticky caps with the segment that follows: one error
  // per attempt, each the same.
  ASSERT_GE(errs.size(), 1u);
  for (const std::string& e : errs)
    EXPECT_NE(e.find("usable sequence layout"), std::string::npos) << e;
}

TEST_F(LdaSynth, SpatiotemporalSpaceAndClassMeanAnchorFollowTheCore) {
  g_object_set(element_, "space", 1 /* spatiotemporal */, "anchor", 0 /* class-mean */,
               "frames-per-behaviour", guint(kQ), nullptr);
  start();
  const auto seqs = training(2);
  push_all(seqs);
  ASSERT_TRUE(send_eos());
  auto out = pull_all();
  ASSERT_EQ(out.size(), 6u * kQ);  // no blend, no selection: every behaviour in label order
  const LdaModel model = model_of(seqs, SampleSpace::kSpatiotemporal);
  const auto eb = model.eigen_behaviours();
  for (std::size_t i = 0; i < 6; ++i) {
    const Sequence want = model.synthesise(i, eb, SynthesisAnchor::kClassMean);
    EXPECT_LT((matrix(out, kQ * i, kQ) - at_length(want, kQ, 30.0)).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(gst::get_label_meta(out[kQ * i]).value_or("?"), model.labels()[i]);
  }
  // The setting matters: the spatial model synthesises something else.
  const LdaModel spatial = model_of(seqs, SampleSpace::kSpatial);
  const Sequence other = spatial.synthesise(0, SynthesisAnchor::kClassMean);
  EXPECT_GT((matrix(out, 0, kQ) - at_length(other, kQ, 30.0)).cwiseAbs().maxCoeff(), 1e-3);
  unref(out);
}

// learn-from=classification: only what the classifier learned (classification meta with
// learned=true, not unknown) is learned, as the class it decided; the label meta is never read —
// a sequence labelled M1 that the classifier learned as M2 goes into M2's statistics.
TEST_F(LdaSynth, LearnFromClassificationLearnsOnlyTheClassifiersDecisions) {
  const std::string path = tmp_path("ldasynth_learn_from_classification.lda");
  std::filesystem::remove(path);
  GParamSpec* spec = g_object_class_find_property(G_OBJECT_GET_CLASS(element_), "learn-from");
  ASSERT_NE(spec, nullptr);
  gint from = -1;
  g_object_get(element_, "learn-from", &from, nullptr);
  EXPECT_EQ(from, 0) << "the default is learn-from=labels";
  gst_util_set_object_arg(G_OBJECT(element_), "learn-from", "classification");
  g_object_set(element_, "model-location", path.c_str(), "frames-per-behaviour", 4u, nullptr);
  start();
  const auto seqs = training(2);  // 12 sequences labelled M1..M6
  std::vector<Sequence> want;     // what must be learned, with the class it must be learned as
  const std::string wrong = seqs[0].label == "M2" ? "M3" : "M2";
  for (std::size_t k = 0; k < seqs.size(); ++k) {
    GstBuffer* b = buffer(seqs[k], k);  // keeps the true label meta
    gst::Classification c{seqs[k].label, 1.0, 0.5, false, k % 3 != 2};
    if (k == 0) c.label = wrong;   // a wrong decision the classifier learned
    if (k == 4) c.unknown = true;  // unknown is never learned, even flagged learned
    if (k != 7) gst::set_classification_meta(b, c);  // k = 7: no classification at all
    push(b);
    if (c.learned && !c.unknown && k != 7) {
      Sequence s = seqs[k];
      s.label = c.label;
      want.push_back(s);
    }
  }
  ASSERT_EQ(want.size(), 6u);  // k = 0, 1, 3, 6, 9, 10
  EXPECT_EQ(want[0].label, wrong);
  EXPECT_EQ(counter("learned"), 6u);
  EXPECT_EQ(counter("ignored"), 6u);
  ASSERT_TRUE(send_eos());  // every learned behaviour played (no blend, select=none)
  auto out = pull_all();
  LdaModel expected = model_of(want);
  expected.set_layout(figure_layout());
  EXPECT_EQ(out.size(), expected.classes() * 4u);
  ASSERT_TRUE(std::filesystem::exists(path));
  const LdaModel saved = LdaModel::load(path);
  EXPECT_EQ(saved.to_text(), expected.to_text());
  // Not what the true labels would have given (the sequence k = 0 counted in its own class).
  std::vector<Sequence> by_label = want;
  by_label[0].label = seqs[0].label;
  LdaModel by_label_model = model_of(by_label);
  by_label_model.set_layout(figure_layout());
  EXPECT_NE(saved.to_text(), by_label_model.to_text());
  ASSERT_TRUE(saved.index_of(wrong).has_value());
  std::size_t n_wrong = 0;
  for (const Sequence& w : want) n_wrong += w.label == wrong;
  EXPECT_EQ(saved.class_statistics(*saved.index_of(wrong)).n, n_wrong);
  unref(out);
  std::filesystem::remove(path);
}

// learn-from=both: a sequence with a classification is learned as the classification rule says,
// one without by its label — training then self-training in one stream. learn-from=labels (the
// default) ignores the classification for learning.
TEST_F(LdaSynth, LearnFromBothUsesTheLabelOnlyWithoutClassification) {
  const auto seqs = training(2);
  auto run = [&](const char* from, std::vector<Sequence>& want) {
    if (h_) {
      gst_harness_teardown(h_);
      h_ = nullptr;
      element_ = gst_element_factory_make("lda-synth", nullptr);
      gst_element_set_bus(element_, bus_);
    }
    const std::string path = tmp_path(std::string("ldasynth_learn_from_") + from + ".lda");
    std::filesystem::remove(path);
    gst_util_set_object_arg(G_OBJECT(element_), "learn-from", from);
    g_object_set(element_, "model-location", path.c_str(), "trigger", 1 /* action */, nullptr);
    start();
    for (std::size_t k = 0; k < seqs.size(); ++k) {
      GstBuffer* b = buffer(seqs[k], k);
      if (k >= 6) {  // the second round is classified: M(k-6+1) decided as M1, learned when odd
        gst::set_classification_meta(b, {"M1", 1.0, 0.5, false, k % 2 == 1});
      }
      push(b);
    }
    EXPECT_TRUE(send_eos());
    EXPECT_TRUE(saw_eos());
    const LdaModel saved = LdaModel::load(path);
    LdaModel expected = model_of(want);
    expected.set_layout(figure_layout());
    EXPECT_EQ(saved.to_text(), expected.to_text()) << "learn-from=" << from;
    std::filesystem::remove(path);
  };
  std::vector<Sequence> both(seqs.begin(), seqs.begin() + 6);  // round 1 by label
  for (std::size_t k = 7; k < 12; k += 2) {
    Sequence s = seqs[k];
    s.label = "M1";
    both.push_back(s);
  }
  run("both", both);
  EXPECT_EQ(counter("learned"), 9u);
  EXPECT_EQ(counter("ignored"), 3u);
  std::vector<Sequence> labels = seqs;  // every label, classifications ignored
  run("labels", labels);
  EXPECT_EQ(counter("learned"), 12u);
}
