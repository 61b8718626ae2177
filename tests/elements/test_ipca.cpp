// ipca through GstHarness: synthetic labelled sequences train it, unlabelled ones are classified;
// messages, growth, model files (atomic save at EOS, load, damaged file) and caps checks.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/defaults.hpp"
#include "core/initial_set.hpp"
#include "core/ipca.hpp"
#include "core/marker_csv.hpp"
#include "core/markers.hpp"
#include "core/preparation.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"

using namespace mimic;

namespace {

const Layout kLayout({"a", "b"}, 2, {{0, 1}});
constexpr int kFrames = 6;
const char* kLabels[] = {"wave", "kick", "bow"};

std::string caps_string(int frames = kFrames) {
  GstCaps* c = gst::sequence_caps(kLayout, frames);
  gchar* s = gst_caps_to_string(c);
  std::string out = s;
  g_free(s);
  gst_caps_unref(c);
  return out;
}

// Class c: marker trajectories with a class-specific shape, plus noise.
Sequence make_sequence(int c, std::mt19937& rng, bool labelled) {
  std::normal_distribution<double> noise(0.0, 0.02);
  Sequence s;
  s.X.resize(4, kFrames);
  for (int j = 0; j < kFrames; ++j) {
    const double t = double(j) / (kFrames - 1);
    const double a = c == 0 ? std::sin(6.28 * t) : c == 1 ? t : 1.0 - t * t;
    const double b = c == 0 ? 0.2 : c == 1 ? -std::cos(3.14 * t) : 0.5 * t;
    s.X(0, j) = a + noise(rng);
    s.X(1, j) = b + noise(rng);
    s.X(2, j) = -a + 0.3 * b + noise(rng);
    s.X(3, j) = 1.0 + noise(rng);
  }
  if (labelled) s.label = kLabels[c];
  return s;
}

GstBuffer* seq_buffer(const Sequence& s, int index) {
  GstBuffer* b = gst::sequence_to_buffer(s);
  GST_BUFFER_PTS(b) = GstClockTime(index) * GST_SECOND;
  GST_BUFFER_DURATION(b) = GST_SECOND / 2;
  return b;
}

std::string tmp_dir() { return mimic_test::temp_dir("ipca"); }

class Ipca : public mimic_test::ElementTest {
 protected:
  Ipca() : ElementTest("ipca") {}
  void start(const std::string& caps = caps_string()) { ElementTest::start(caps); }
  // Pushes a sequence and pulls it back (ipca passes every sequence through).
  GstBuffer* roundtrip(const Sequence& s, int index) {
    EXPECT_EQ(gst_harness_push(h_, seq_buffer(s, index)), GST_FLOW_OK);
    return gst_harness_pull(h_);
  }
  // The first error, "message | debug" (empty when none).
  std::string error_text() {
    const auto e = errors(true);
    return e.empty() ? "" : e.front();
  }
  // Ends this run (the harness owns the element) and makes a fresh ipca on the same bus whose
  // model-location is `model`.
  void fresh_element_loading(const std::string& model) {
    gst_harness_teardown(h_);
    h_ = nullptr;
    element_ = gst_element_factory_make("ipca", nullptr);
    gst_element_set_bus(element_, bus_);
    g_object_set(element_, "model-location", model.c_str(), nullptr);
  }
  // `rounds` labelled performances of each class in turn.
  static std::vector<Sequence> labelled_rounds(int rounds, std::mt19937& rng) {
    std::vector<Sequence> stream;
    for (int r = 0; r < rounds; ++r)
      for (int c = 0; c < 3; ++c) stream.push_back(make_sequence(c, rng, true));
    return stream;
  }
  // Pushes every sequence through (each comes back), then EOS (the model is saved).
  void learn_then_end(const std::vector<Sequence>& stream) {
    for (std::size_t i = 0; i < stream.size(); ++i) {
      GstBuffer* out = roundtrip(stream[i], int(i));
      ASSERT_NE(out, nullptr);
      gst_buffer_unref(out);
    }
    ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_eos()));
  }
  // One new performance of each class through the element (in classify mode): its label and
  // distance are what `model` decides for it.
  void classifies_as(IncrementalPca& model, std::mt19937& rng) {
    for (int c = 0; c < 3; ++c) {
      const Sequence probe = make_sequence(c, rng, false);
      GstBuffer* out = roundtrip(probe, 100 + c);
      ASSERT_NE(out, nullptr);
      const auto got = gst::get_classification_meta(out);
      gst_buffer_unref(out);
      ASSERT_TRUE(got);
      const mimic::Classification want = model.classify(probe);
      EXPECT_EQ(got->label, want.label);
      EXPECT_EQ(got->distance, want.distance);
    }
  }
  // `rounds` new performances of each class through the element (in classify mode): how many
  // it names right. Every one has a classification meta with a positive margin and no label meta
  // (the prediction never leaks into the true label).
  int correct_of(int rounds, std::mt19937& rng, int& index) {
    int correct = 0;
    for (int r = 0; r < rounds; ++r)
      for (int c = 0; c < 3; ++c) {
        GstBuffer* out = roundtrip(make_sequence(c, rng, false), index++);
        EXPECT_NE(out, nullptr);
        if (!out) return correct;
        const auto cls = gst::get_classification_meta(out);
        EXPECT_TRUE(cls.has_value());
        EXPECT_FALSE(gst::get_label_meta(out).has_value()) << "prediction leaked into label meta";
        if (cls) {
          correct += cls->label == kLabels[c];
          EXPECT_GT(cls->margin, 0.0);
        }
        gst_buffer_unref(out);
      }
    return correct;
  }
  void train(int per_class, std::mt19937& rng, int& index) {
    for (int r = 0; r < per_class; ++r)
      for (int c = 0; c < 3; ++c) {
        GstBuffer* out = roundtrip(make_sequence(c, rng, true), index++);
        ASSERT_NE(out, nullptr);
        gst_buffer_unref(out);
      }
  }
};

TEST_F(Ipca, TrainThenClassifyGivesKnownLabels) {
  g_object_set(element_, "k", 3u, nullptr);
  start();
  std::mt19937 rng(7);
  int index = 0;
  train(5, rng, index);
  (void)element_messages("ipca-classification");
  guint64 learned = 0;
  g_object_get(element_, "learned", &learned, nullptr);
  EXPECT_EQ(learned, 15u);

  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  EXPECT_EQ(correct_of(4, rng, index), 12);
  guint64 classified = 0, sequences = 0;
  g_object_get(element_, "classified", &classified, "sequences", &sequences, "learned", &learned,
               nullptr);
  EXPECT_EQ(classified, 12u);
  EXPECT_EQ(sequences, 27u);
  EXPECT_EQ(learned, 15u);
}

// The defaults on a layout smaller than the default k (16): 2 markers in 2D, d = 4. ipca learns
// and classifies at k = d, says so in current-k and in the saved model; k set explicitly above d
// is an element error naming the dimension.
TEST_F(Ipca, DefaultKIsAtMostTheFrameDimension) {
  const std::string dir = tmp_dir(), path = dir + "/small.mimic";
  g_object_set(element_, "model-location", path.c_str(), nullptr);
  start();
  std::mt19937 rng(7);
  int index = 0;
  train(5, rng, index);
  ASSERT_FALSE(HasFatalFailure());  // a sequence refused (k above d): no classification below
  ASSERT_EQ(error_text(), "");
  gint k = 0;
  g_object_get(element_, "current-k", &k, nullptr);
  EXPECT_EQ(k, 4);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  EXPECT_EQ(correct_of(2, rng, index), 6);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_eos()));
  const IncrementalPca saved = IncrementalPca::load(path);
  EXPECT_EQ(saved.config().k, 4);
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, ExplicitKAboveTheFrameDimensionIsRefused) {
  g_object_set(element_, "k", 16u, nullptr);  // the default's value, but set: d = 4 here
  start();
  std::mt19937 rng(7);
  EXPECT_EQ(gst_harness_push(h_, seq_buffer(make_sequence(0, rng, true), 0)), GST_FLOW_ERROR);
  EXPECT_NE(error_text().find("k = 16 exceeds the dimension d = 4"), std::string::npos)
      << error_text();
}

TEST_F(Ipca, ClassificationMessageHasFieldsAndKeepsTrueLabel) {
  g_object_set(element_, "k", 3u, nullptr);
  start();
  std::mt19937 rng(8);
  int index = 0;
  train(4, rng, index);
  (void)element_messages("ipca-classification");
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  GstBuffer* out = roundtrip(make_sequence(1, rng, true), 40);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(gst::get_label_meta(out).value_or(""), "kick");  // the true label stays
  EXPECT_EQ(gst::get_classification_meta(out)->label, "kick");
  gst_buffer_unref(out);
  auto msgs = element_messages("ipca-classification");
  ASSERT_EQ(msgs.size(), 1u);
  GstStructure* s = msgs[0];
  EXPECT_STREQ(gst_structure_get_string(s, "label"), "kick");
  EXPECT_STREQ(gst_structure_get_string(s, "true-label"), "kick");
  const gchar* runner = gst_structure_get_string(s, "runner-up");
  ASSERT_NE(runner, nullptr);
  EXPECT_STRNE(runner, "kick");
  double distance = -1, margin = -1, recon = -1;
  EXPECT_TRUE(gst_structure_get_double(s, "distance", &distance));
  EXPECT_TRUE(gst_structure_get_double(s, "margin", &margin));
  EXPECT_TRUE(gst_structure_get_double(s, "recon-error", &recon));
  EXPECT_GE(distance, 0.0);
  EXPECT_GT(margin, 0.0);
  EXPECT_GE(recon, 0.0);
  gboolean unknown = TRUE;
  EXPECT_TRUE(gst_structure_get_boolean(s, "unknown", &unknown));
  EXPECT_FALSE(unknown);
  guint64 ts = 0, running = 0, duration = 0, stream = 0;
  EXPECT_TRUE(gst_structure_get_uint64(s, "timestamp", &ts));
  EXPECT_TRUE(gst_structure_get_uint64(s, "running-time", &running));
  EXPECT_TRUE(gst_structure_get_uint64(s, "stream-time", &stream));
  EXPECT_TRUE(gst_structure_get_uint64(s, "duration", &duration));
  EXPECT_EQ(ts, 40 * GST_SECOND);
  EXPECT_EQ(running, 40 * GST_SECOND);
  EXPECT_EQ(stream, 40 * GST_SECOND);
  EXPECT_EQ(duration, GST_SECOND / 2);
  for (auto* m : msgs) gst_structure_free(m);
}

TEST_F(Ipca, SelfTrainLearnsWithoutTrueLabels) {
  g_object_set(element_, "k", 3u, nullptr);
  start();
  std::mt19937 rng(9);
  int index = 0;
  train(3, rng, index);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "self-train");
  EXPECT_EQ(correct_of(3, rng, index), 9);
  guint64 learned = 0;
  g_object_get(element_, "learned", &learned, nullptr);
  EXPECT_EQ(learned, 18u);  // 9 labelled + 9 self-trained (default gate accepts all known ones)
}

// The classification meta says whether the sequence was learned (lda-synth learn-from relies on
// it): self-train under a passing gate yes, a failing gate or classify mode no.
TEST_F(Ipca, ClassificationMetaSaysWhetherTheSequenceWasLearned) {
  g_object_set(element_, "k", 3u, nullptr);
  start();
  std::mt19937 rng(16);
  int index = 0;
  train(3, rng, index);
  auto learned_now = [&] {
    guint64 n = 0;
    g_object_get(element_, "learned", &n, nullptr);
    return n;
  };
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "self-train");
  GstBuffer* out = roundtrip(make_sequence(1, rng, true), index++);
  ASSERT_NE(out, nullptr);
  auto cls = gst::get_classification_meta(out);
  ASSERT_TRUE(cls.has_value());
  EXPECT_TRUE(cls->learned);
  EXPECT_EQ(learned_now(), 10u);
  gst_buffer_unref(out);
  // A gate no sequence passes: classified, not learned, and the meta says so.
  g_object_set(element_, "gate-max-distance", 1e-12, nullptr);
  out = roundtrip(make_sequence(1, rng, true), index++);
  ASSERT_NE(out, nullptr);
  cls = gst::get_classification_meta(out);
  ASSERT_TRUE(cls.has_value());
  EXPECT_FALSE(cls->learned);
  EXPECT_EQ(learned_now(), 10u);
  gst_buffer_unref(out);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  g_object_set(element_, "gate-max-distance", G_MAXDOUBLE, nullptr);
  out = roundtrip(make_sequence(1, rng, true), index++);
  ASSERT_NE(out, nullptr);
  EXPECT_FALSE(gst::get_classification_meta(out)->learned);
  gst_buffer_unref(out);
}

TEST_F(Ipca, FlushKeepsWhatWasLearned) {
  g_object_set(element_, "k", 3u, nullptr);
  start();
  std::mt19937 rng(14);
  int index = 0;
  train(3, rng, index);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_start()));
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_flush_stop(TRUE)));
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_segment(&seg)));
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  GstBuffer* out = roundtrip(make_sequence(2, rng, false), 0);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(gst::get_classification_meta(out)->label, "bow");
  gst_buffer_unref(out);
  guint64 learned = 0;
  g_object_get(element_, "learned", &learned, nullptr);
  EXPECT_EQ(learned, 9u);
}

TEST_F(Ipca, TrainModeClassifiesUnlabelledButDoesNotLearnThem) {
  g_object_set(element_, "k", 3u, nullptr);
  start();
  std::mt19937 rng(15);
  int index = 0;
  train(3, rng, index);
  GstBuffer* out = roundtrip(make_sequence(0, rng, false), index++);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(gst::get_classification_meta(out)->label, "wave");
  gst_buffer_unref(out);
  guint64 learned = 0, classified = 0;
  g_object_get(element_, "learned", &learned, "classified", &classified, nullptr);
  EXPECT_EQ(learned, 9u);
  EXPECT_EQ(classified, 1u);
}

TEST_F(Ipca, GrowthMessageWhenKGrows) {
  gst_util_set_object_arg(G_OBJECT(element_), "method", "incremental-online");
  g_object_set(element_, "k", 1u, "sample-threshold", 0.01, nullptr);
  start();
  std::mt19937 rng(10);
  int index = 0;
  train(4, rng, index);
  auto msgs = element_messages("ipca-growth");
  ASSERT_FALSE(msgs.empty());
  int before = 0, after = 0;
  EXPECT_TRUE(gst_structure_get_int(msgs[0], "k-before", &before));
  EXPECT_TRUE(gst_structure_get_int(msgs[0], "k-after", &after));
  EXPECT_EQ(before, 1);
  EXPECT_EQ(after, 2);
  EXPECT_STREQ(gst_structure_get_string(msgs[0], "criterion"), "sample");
  double err = 0;
  EXPECT_TRUE(gst_structure_get_double(msgs[0], "error", &err));
  EXPECT_GT(err, 0.01);
  gint k = 0;
  g_object_get(element_, "current-k", &k, nullptr);
  EXPECT_EQ(k, 1 + int(msgs.size()));
  for (auto* m : msgs) gst_structure_free(m);
}

TEST_F(Ipca, ModelSavedAtEosAndLoadedBack) {
  const std::string dir = tmp_dir();
  const std::string path = dir + "/saved.mimicmodel";
  std::filesystem::remove(path);
  g_object_set(element_, "k", 3u, "model-location", path.c_str(), nullptr);
  start();
  std::mt19937 rng(11);
  int index = 0;
  train(4, rng, index);
  EXPECT_FALSE(std::filesystem::exists(path)) << "saved before EOS with save-interval=0";
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_eos()));
  ASSERT_TRUE(std::filesystem::exists(path));
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos)
        << "temporary file left: " << e.path();
  // A fresh element loads it and classifies without any training.
  fresh_element_loading(path);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  start();
  gint k = 0;
  g_object_get(element_, "current-k", &k, nullptr);
  EXPECT_EQ(k, 3);
  for (int c = 0; c < 3; ++c) {
    GstBuffer* out = roundtrip(make_sequence(c, rng, false), 100 + c);
    ASSERT_NE(out, nullptr);
    EXPECT_EQ(gst::get_classification_meta(out)->label, kLabels[c]);
    gst_buffer_unref(out);
  }
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, SaveIntervalSavesDuringTheStream) {
  const std::string dir = tmp_dir();
  const std::string path = dir + "/interval.mimicmodel";
  std::filesystem::remove(path);
  g_object_set(element_, "k", 2u, "model-location", path.c_str(), "save-interval", 3u, nullptr);
  start();
  std::mt19937 rng(12);
  int index = 0;
  train(1, rng, index);  // 3 updates: saved, before any EOS
  ASSERT_TRUE(std::filesystem::exists(path));
  EXPECT_EQ(mimic::IncrementalPca::load(path).updates(), 3u);
  train(1, rng, index);  // 3 more: saved again
  const mimic::IncrementalPca saved = mimic::IncrementalPca::load(path);
  EXPECT_EQ(saved.updates(), 6u);
  EXPECT_EQ(saved.k(), 2);
  EXPECT_EQ(saved.classes().size(), 3u);
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, OnlineUpdateReconstructedIsCoresPaperUpdate) {
  // online-update=reconstructed: the stream's model is core's IncrementalPca with the paper's
  // on-line update (section 5) fed the same sequences, and not the exact-scatter one; a model
  // file's own configuration then wins over the property.
  const std::string dir = tmp_dir();
  const std::string path = dir + "/paper.mimicmodel";
  std::filesystem::remove(path);
  std::mt19937 rng(21);
  const std::vector<Sequence> stream = labelled_rounds(4, rng);
  g_object_set(element_, "k", 1u, "model-location", path.c_str(), nullptr);
  gst_util_set_object_arg(G_OBJECT(element_), "online-update", "reconstructed");
  gst_util_set_object_arg(G_OBJECT(element_), "total-form", "printed");  // reaches the config
  start();
  learn_then_end(stream);
  ASSERT_TRUE(std::filesystem::exists(path));
  IncrementalPca got = IncrementalPca::load(path);
  EXPECT_EQ(got.config().online_update, OnlineUpdate::reconstructed);
  EXPECT_EQ(got.config().total_form, TotalForm::printed);
  ASSERT_EQ(got.updates(), stream.size());

  Config config = default_model_config();
  config.k = 1;  // d = 4, two directions vary: the reconstructions drop one at every update
  config.online_update = OnlineUpdate::reconstructed;
  IncrementalPca paper(config);
  config.online_update = OnlineUpdate::exact;
  IncrementalPca exact(config);
  for (const Sequence& q : stream) {
    paper.update(q);
    exact.update(q);
  }
  EXPECT_LT((got.mean() - paper.mean()).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::VectorXd ge = got.eigenvalues(), pe = paper.eigenvalues(), xe = exact.eigenvalues();
  ASSERT_EQ(ge.size(), pe.size());  // the paper's update keeps k eigenvalues, the exact one d
  ASSERT_GE(xe.size(), ge.size());
  EXPECT_LT((ge - pe).cwiseAbs().maxCoeff(), 1e-9 * pe(0));
  // The exact scatter keeps what the reconstructions lose: its eigenvalue differs (1.5e-4 of
  // lambda_1 measured, 1e5 times the match's tolerance above).
  EXPECT_GT((ge - xe.head(ge.size())).cwiseAbs().maxCoeff(), 1e-5 * xe(0))
      << "the exact update, not the paper's";
  const Eigen::MatrixXd gb = got.basis(), pb = paper.basis();
  ASSERT_EQ(gb.cols(), pb.cols());
  for (Eigen::Index j = 0; j < gb.cols(); ++j)  // eigenvectors up to their sign
    EXPECT_GT(std::abs(gb.col(j).dot(pb.col(j))), 1.0 - 1e-9) << "eigen behaviour " << j;
  // The saved model's configuration wins over a fresh element's online-update=exact.
  fresh_element_loading(path);
  gst_util_set_object_arg(G_OBJECT(element_), "online-update", "exact");
  start();
  GstBuffer* out = roundtrip(stream[0], 100);
  ASSERT_NE(out, nullptr);
  gst_buffer_unref(out);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_eos()));
  const IncrementalPca again = IncrementalPca::load(path);
  EXPECT_EQ(again.updates(), stream.size() + 1);
  EXPECT_EQ(again.config().online_update, OnlineUpdate::reconstructed);
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, WarpDisplacementIsCoresAndTravelsWithTheModel) {
  // warp-displacement (docs/evaluation.md, "Session 8") reaches core's configuration, is saved in
  // the model file, and the stream's decisions are core's IncrementalPca::classify with it.
  const std::string dir = tmp_dir();
  const std::string path = dir + "/displacement.mimicmodel";
  std::filesystem::remove(path);
  std::mt19937 rng(23);
  const std::vector<Sequence> stream = labelled_rounds(4, rng);
  g_object_set(element_, "k", 2u, "model-location", path.c_str(), "warp-displacement", 0.75,
               nullptr);
  gst_util_set_object_arg(G_OBJECT(element_), "classify-by", "warped-neighbour");
  start();
  learn_then_end(stream);
  IncrementalPca saved = IncrementalPca::load(path);
  EXPECT_EQ(saved.config().warp.displacement, 0.75);
  // A fresh element (property at its default, 0) loads the model and classifies with its 0.75.
  fresh_element_loading(path);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  start();
  classifies_as(saved, rng);
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, WarpShortlistIsCoresAndTravelsWithTheModel) {
  // warp-shortlist-rows / warp-shortlist-classes (docs/evaluation.md, "Session 11") reach core's
  // configuration, are saved in the model file (WARP v3), and a fresh element with other property
  // values classifies with the model's.
  const std::string dir = tmp_dir();
  const std::string path = dir + "/shortlist.mimicmodel";
  std::filesystem::remove(path);
  std::mt19937 rng(29);
  const std::vector<Sequence> stream = labelled_rounds(4, rng);
  g_object_set(element_, "k", 3u, "model-location", path.c_str(), "warp-displacement", 1.0,
               "warp-shortlist-rows", 2u, "warp-shortlist-classes", 2u, nullptr);
  gst_util_set_object_arg(G_OBJECT(element_), "classify-by", "warped-neighbour");
  start();
  learn_then_end(stream);
  IncrementalPca saved = IncrementalPca::load(path);
  EXPECT_EQ(saved.config().warp.shortlist_rows, 2);
  EXPECT_EQ(saved.config().warp.shortlist_classes, 2);
  fresh_element_loading(path);
  g_object_set(element_, "warp-shortlist-rows", 0u, nullptr);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  start();
  classifies_as(saved, rng);
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, DamagedModelIsAnElementErrorNamingTheFile) {
  const std::string dir = tmp_dir();
  const std::string path = dir + "/damaged.mimicmodel";
  {
    std::ofstream f(path, std::ios::binary);
    f << "this is not a model file";
  }
  g_object_set(element_, "model-location", path.c_str(), nullptr);
  EXPECT_EQ(gst_element_set_state(element_, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  const std::string err = error_text();
  EXPECT_NE(err.find(path), std::string::npos) << err;
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, CapsMismatchWithLoadedModelIsNotNegotiated) {
  const std::string dir = tmp_dir();
  const std::string path = dir + "/caps.mimicmodel";
  std::filesystem::remove(path);
  {
    GstElement* e = gst_element_factory_make("ipca", nullptr);
    g_object_set(e, "k", 2u, "model-location", path.c_str(), nullptr);
    GstHarness* h = gst_harness_new_with_element(e, "sink", "src");
    gst_harness_set_src_caps_str(h, caps_string().c_str());
    std::mt19937 rng(13);
    for (int c = 0; c < 3; ++c) {
      gst_harness_push(h, seq_buffer(make_sequence(c, rng, true), c));
      gst_buffer_unref(gst_harness_pull(h));
    }
    gst_harness_push_event(h, gst_event_new_eos());
    gst_harness_teardown(h);  // owns e
  }
  ASSERT_TRUE(std::filesystem::exists(path));
  g_object_set(element_, "model-location", path.c_str(), nullptr);
  start(caps_string(kFrames + 2));
  Sequence s;
  s.X = Eigen::MatrixXd::Zero(4, kFrames + 2);
  EXPECT_EQ(gst_harness_push(h_, seq_buffer(s, 0)), GST_FLOW_NOT_NEGOTIATED);
  const std::string err = error_text();
  EXPECT_NE(err.find(path), std::string::npos) << err;
  EXPECT_NE(err.find("frames=" + std::to_string(kFrames + 2)), std::string::npos) << err;
  EXPECT_NE(err.find("frames=" + std::to_string(kFrames)), std::string::npos) << err;
  // The message names the property that fixes it (issue #14).
  EXPECT_NE(
      err.find("Input sequences of frames=" + std::to_string(kFrames + 2) + ", but the model \"" +
               path + "\" was trained with frames=" + std::to_string(kFrames) +
               ": set seqbuffer frames=" + std::to_string(kFrames) + "."),
      std::string::npos)
      << err;
  std::filesystem::remove_all(dir);
}

// At the end of the stream ipca says what this run learned, per class (issue #14: every
// training run ends with the count of sequences learned per class; `mimic run` prints it).
TEST_F(Ipca, SummaryAtEosCountsWhatWasLearnedPerClass) {
  g_object_set(element_, "k", 3u, nullptr);
  start();
  std::mt19937 rng(21);
  int index = 0;
  train(2, rng, index);
  GstBuffer* out = roundtrip(make_sequence(1, rng, false), index++);  // classified, not learned
  gst_buffer_unref(out);
  gst_harness_push_event(h_, gst_event_new_eos());
  const std::vector<GstStructure*> m = element_messages("ipca-summary");
  ASSERT_EQ(m.size(), 1u);
  EXPECT_STREQ(gst_structure_get_string(m[0], "mode"), "train");
  guint64 n = 0;
  ASSERT_TRUE(gst_structure_get_uint64(m[0], "sequences", &n));
  EXPECT_EQ(n, 7u);
  ASSERT_TRUE(gst_structure_get_uint64(m[0], "learned", &n));
  EXPECT_EQ(n, 6u);
  ASSERT_TRUE(gst_structure_get_uint64(m[0], "classified", &n));
  EXPECT_EQ(n, 1u);
  const GValue* v = gst_structure_get_value(m[0], "learned-per-class");
  ASSERT_NE(v, nullptr);
  const GstStructure* per = gst_value_get_structure(v);
  EXPECT_EQ(gst_structure_n_fields(per), 3);
  for (const char* label : kLabels) {
    ASSERT_TRUE(gst_structure_get_uint64(per, label, &n)) << label;
    EXPECT_EQ(n, 2u) << label;
  }
  for (GstStructure* s : m) gst_structure_free(s);
}

// Classify or self-train without a model fails at start, before any sequence (issue #14).
TEST_F(Ipca, ClassifyWithoutAModelFailsAtStart) {
  g_object_set(element_, "model-location", (tmp_dir() + "/none.mimic").c_str(), nullptr);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  EXPECT_EQ(gst_element_set_state(element_, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  const std::string err = error_text();
  EXPECT_NE(err.find("the model does not exist; mode=classify starts from a learned model"),
            std::string::npos)
      << err;
}

// The off-line start's recordings: `rounds` rounds of the three classes, one after another, each
// performance kFrames frames 0.2 s apart with its label on every frame.
MarkerFile recording(int rounds, std::mt19937& rng) {
  MarkerFile f;
  f.header.layout = kLayout;
  f.header.fps = 5.0;
  double t = 0.0;
  for (int r = 0; r < rounds; ++r)
    for (int c = 0; c < 3; ++c) {
      const Sequence s = make_sequence(c, rng, true);
      for (int j = 0; j < kFrames; ++j, t += 0.2) {
        Frame fr;
        fr.time = t;
        fr.label = s.label;
        for (int m = 0; m < 2; ++m)
          fr.markers.push_back(Marker::at(s.X(2 * m, j), s.X(2 * m + 1, j)));
        f.frames.push_back(fr);
      }
    }
  return f;
}

PrepareConfig stream_preparation() {
  PrepareConfig p = default_preparation(kLayout);
  p.frames = kFrames;
  return p;
}

std::string prepared_caps() {
  GstCaps* c = gst::sequence_caps(kLayout, stream_preparation());
  gchar* s = gst_caps_to_string(c);
  std::string out = s;
  g_free(s);
  gst_caps_unref(c);
  return out;
}

TEST_F(Ipca, OfflineStartGivesCoresModel) {
  // initial-location: the stream's model is core's start_offline() of the same recordings (cut
  // and prepared as the caps say) followed by the same on-line updates, to rounding.
  const std::string dir = tmp_dir();
  const std::string csv = dir + "/initial.csv", path = dir + "/started.mimic";
  std::filesystem::remove(path);
  std::mt19937 rng(5);
  write_marker_file(csv, recording(3, rng));
  std::vector<Sequence> stream;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 3; ++c) stream.push_back(make_sequence(c, rng, true));

  g_object_set(element_, "initial-location", csv.c_str(), "model-location", path.c_str(), "k", 3u,
               nullptr);
  start(prepared_caps());
  for (std::size_t i = 0; i < stream.size(); ++i) {
    GstBuffer* out = roundtrip(stream[i], int(i));
    ASSERT_NE(out, nullptr);
    gst_buffer_unref(out);
  }
  auto started = element_messages("ipca-offline-start");
  ASSERT_EQ(started.size(), 1u);
  guint64 n = 0;
  EXPECT_TRUE(gst_structure_get_uint64(started[0], "sequences", &n));
  EXPECT_EQ(n, 9u);  // 3 rounds of 3 classes
  for (GstStructure* m : started) gst_structure_free(m);
  ASSERT_TRUE(gst_harness_push_event(h_, gst_event_new_eos()));
  ASSERT_TRUE(std::filesystem::exists(path));

  Config config = default_model_config();
  config.k = 3;  // d = 4 here
  IncrementalPca want(config);
  want.set_layout(kLayout);
  want.set_preparation(stream_preparation());
  const InitialSet set = initial_set(read_initial_recordings(csv), kLayout, stream_preparation());
  ASSERT_EQ(set.sequences.size(), 9u);
  want.start_offline(set.sequences);
  for (const Sequence& q : stream) want.update(q);

  IncrementalPca got = IncrementalPca::load(path);
  EXPECT_EQ(got.updates(), 21u);
  ASSERT_EQ(got.updates(), want.updates());
  EXPECT_LT((got.mean() - want.mean()).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::VectorXd ge = got.eigenvalues(), we = want.eigenvalues();
  ASSERT_EQ(ge.size(), we.size());
  EXPECT_LT((ge - we).cwiseAbs().maxCoeff(), 1e-9 * we(0));
  const Eigen::MatrixXd gb = got.basis(), wb = want.basis();
  ASSERT_EQ(gb.cols(), wb.cols());
  for (Eigen::Index j = 0; j < gb.cols(); ++j)  // eigenvectors up to their sign
    EXPECT_GT(std::abs(gb.col(j).dot(wb.col(j))), 1.0 - 1e-9) << "eigen behaviour " << j;
  // The eq. (7) bookkeeping is the off-line start's (every initial sample projected exactly into
  // the batch eigenspace): the paper's on-line error matches, where the same sequences learned
  // on-line from the first give another one (so the check tells the two starts apart).
  const double err = want.method_reconstruction_error();
  EXPECT_NEAR(got.method_reconstruction_error(), err, 1e-9 * (1 + err));
  IncrementalPca online(config);
  for (const Sequence& q : set.sequences) online.update(q);
  for (const Sequence& q : stream) online.update(q);
  EXPECT_GT(std::abs(online.method_reconstruction_error() - err), 1e-6 * (1 + err));
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, OfflineStartClassifiesWithoutAModelFile) {
  // mode=classify with only initial-location: the initial set is the model.
  const std::string dir = tmp_dir();
  const std::string csv = dir + "/initial.csv";
  std::mt19937 rng(9);
  write_marker_file(csv, recording(4, rng));
  g_object_set(element_, "initial-location", csv.c_str(), "k", 3u, nullptr);
  gst_util_set_object_arg(G_OBJECT(element_), "mode", "classify");
  start(prepared_caps());
  for (int c = 0; c < 3; ++c) {
    GstBuffer* out = roundtrip(make_sequence(c, rng, false), c);
    ASSERT_NE(out, nullptr) << error_text();
    const auto cls = gst::get_classification_meta(out);
    ASSERT_TRUE(cls.has_value());
    EXPECT_EQ(cls->label, kLabels[c]);
    gst_buffer_unref(out);
  }
  std::filesystem::remove_all(dir);
}

TEST_F(Ipca, OfflineStartRefusesALearnedModelAndAMissingFileAtStart) {
  const std::string dir = tmp_dir();
  g_object_set(element_, "initial-location", (dir + "/none.csv").c_str(), nullptr);
  EXPECT_EQ(gst_element_set_state(element_, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  std::string err = error_text();
  EXPECT_NE(err.find("initial-location"), std::string::npos) << err;
  EXPECT_NE(err.find("none.csv"), std::string::npos) << err;
  gst_element_set_state(element_, GST_STATE_NULL);

  // A model that has learned: the off-line start would be lost in it, so it is refused.
  const std::string path = dir + "/learned.mimic", csv = dir + "/initial.csv";
  std::mt19937 rng(3);
  write_marker_file(csv, recording(2, rng));
  Config config = default_model_config();
  config.k = 3;
  IncrementalPca m(config);
  for (int c = 0; c < 3; ++c) m.update(make_sequence(c, rng, true));
  m.save(path);
  g_object_set(element_, "initial-location", csv.c_str(), "model-location", path.c_str(), nullptr);
  EXPECT_EQ(gst_element_set_state(element_, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  err = error_text();
  EXPECT_NE(err.find("has already learned 3 sequences; the off-line start begins a new model"),
            std::string::npos)
      << err;
  gst_element_set_state(element_, GST_STATE_NULL);
  std::filesystem::remove_all(dir);
}

}  // namespace
