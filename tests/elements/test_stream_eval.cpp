// One set of defaults for the stream and the evaluation (#13): the MSR Action3D sequences (Li,
// Zhang & Liu, CVPR workshops 2010; 2D skeletons) through markerparse ! seqbuffer ! ipca with the
// elements' default preparation and classifier give the same decisions as `mimic eval`'s core path
// (default_eval_config + evaluate) on the same recordings. Skips without the data
// (MIMIC_SHARED_DIR).
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/evaluate.hpp"
#include "core/marker_csv.hpp"
#include "core/msr_action3d.hpp"
#include "element_test_support.hpp"

using namespace mimic_test;
namespace fs = std::filesystem;

namespace {

struct Recording {
  std::string label;
  std::vector<mimic::Frame> frames;
};

// Action subset 1's cross-subject split, as `mimic eval msr-action3d` reads it (all-zero files
// left out, as it does).
bool load_split(const std::string& dir, std::vector<Recording>& train,
                std::vector<Recording>& test) {
  if (!fs::exists(dir)) return false;
  const mimic::MsrSplit split = mimic::msr_cross_subject(mimic::msr::list_dataset(dir), 1);
  auto read = [](const std::vector<mimic::msr::DatasetEntry>& entries,
                 std::vector<Recording>& out) {
    for (const mimic::msr::DatasetEntry& e : entries) {
      mimic::msr::SkeletonFile s = mimic::msr::read_skeleton_file(e.path, 2);
      if (s.stats.all_zero) continue;
      out.push_back({std::string(mimic::msr::action_label(e.id.action)), std::move(s.file.frames)});
    }
  };
  read(split.train, train);
  read(split.test, test);
  return true;
}

// The recordings one after another in one marker stream, each followed by one "rest" frame (a
// copy of its last pose) so that seqbuffer mode=labels cuts each one as a segment of its own.
std::vector<mimic::Frame> concatenate(const std::vector<Recording>& recs, double& t) {
  std::vector<mimic::Frame> out;
  for (const Recording& r : recs) {
    const double t0 = r.frames.front().time;
    for (const mimic::Frame& f : r.frames) {
      mimic::Frame g = f;
      g.time = t + (f.time - t0);
      g.label = r.label;
      out.push_back(std::move(g));
    }
    mimic::Frame rest = out.back();
    rest.time += 0.5;
    rest.label = "rest";
    out.push_back(std::move(rest));
    t = out.back().time + 0.5;
  }
  return out;
}

void push_text(GstHarness* h, const std::string& text) {
  GstBuffer* b = gst_buffer_new_allocate(nullptr, text.size(), nullptr);
  gst_buffer_fill(b, 0, text.data(), text.size());
  ASSERT_EQ(gst_harness_push(h, b), GST_FLOW_OK);
}

}  // namespace

TEST(StreamEval, MsrAction3dDecisionsAreMimicEvals) {
  init_gst();
  const std::string dir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";
  std::vector<Recording> train, test;
  if (!load_split(dir, train, test))
    GTEST_SKIP() << "MSR Action3D (Li, Zhang & Liu, CVPR workshops 2010) not found at " << dir;
  const mimic::Layout& layout = mimic::msr::layout(2);

  // The core path of `mimic eval`: its defaults, each recording prepared whole.
  const mimic::EvalConfig cfg = mimic::default_eval_config(layout);
  auto prepare = [&](const std::vector<Recording>& recs, std::vector<std::string>* kept) {
    std::vector<mimic::Sequence> out;
    for (const Recording& r : recs) {
      mimic::Prepared p = mimic::make_sequence(layout, r.frames, cfg, r.label);
      if (!p.ok()) continue;
      out.push_back(std::move(*p.sequence));
      if (kept) kept->push_back(r.label);
    }
    return out;
  };
  std::vector<std::string> test_labels;
  const std::vector<mimic::Sequence> train_seqs = prepare(train, nullptr);
  const std::vector<mimic::Sequence> test_seqs = prepare(test, &test_labels);
  const mimic::EvalResult eval = mimic::evaluate(train_seqs, test_seqs, cfg, layout);
  ASSERT_EQ(eval.decisions.size(), test_seqs.size());

  // The stream: the elements' defaults, only the segmentation told to keep every recording whole
  // (mode=labels, no duration limits); ipca learns the training subjects, then classifies.
  GstHarness* h = gst_harness_new_parse(
      "markerparse ! seqbuffer mode=labels min-duration=0 max-duration=0 ! ipca name=learner "
      "mode=train post-messages=false");
  gst_harness_set_src_caps_str(h, "text/x-csv");
  GstElement* ipca = gst_bin_get_by_name(GST_BIN(h->element), "learner");
  ASSERT_NE(ipca, nullptr);
  // The defaults compared are session 11's (k 16, displacement, the shortlist): the element's
  // properties are the same definition's.
  {
    guint k = 0, rows = 0, classes = 0;
    double displacement = -1;
    g_object_get(ipca, "k", &k, "warp-shortlist-rows", &rows, "warp-shortlist-classes", &classes,
                 "warp-displacement", &displacement, nullptr);
    EXPECT_GT(cfg.model.warp.shortlist_rows, 0) << "the default is the shortlist";
    EXPECT_EQ(int(k), cfg.model.k);
    EXPECT_EQ(int(rows), cfg.model.warp.shortlist_rows);
    EXPECT_EQ(int(classes), cfg.model.warp.shortlist_classes);
    EXPECT_EQ(displacement, cfg.model.warp.displacement);
  }
  double t = 0;
  const std::vector<mimic::Frame> train_frames = concatenate(train, t);
  const std::vector<mimic::Frame> test_frames = concatenate(test, t);
  mimic::MarkerFileHeader header;
  header.layout = layout;
  header.fps = 15;
  header.frames = train_frames.size() + test_frames.size();
  std::string text = mimic::marker_csv_header(header);
  for (const mimic::Frame& f : train_frames) text += mimic::marker_csv_row(layout, f);
  push_text(h, text);
  std::vector<GstBuffer*> learned;  // each one is out once the next recording's rest frame is in
  while (GstBuffer* b = gst_harness_try_pull(h)) learned.push_back(b);
  EXPECT_EQ(learned.size(), train_seqs.size()) << "training sequences through seqbuffer";
  unref_all(learned);

  g_object_set(ipca, "mode", 1 /* classify */, nullptr);
  text.clear();
  for (const mimic::Frame& f : test_frames) text += mimic::marker_csv_row(layout, f);
  push_text(h, text);
  ASSERT_TRUE(gst_harness_push_event(h, gst_event_new_eos()));
  std::vector<GstBuffer*> decided = pull_all(h);
  ASSERT_EQ(decided.size(), test_seqs.size()) << "test sequences through seqbuffer";

  std::size_t same = 0, right_stream = 0, right_eval = 0;
  for (std::size_t i = 0; i < decided.size(); ++i) {
    const auto c = mimic::gst::get_classification_meta(decided[i]);
    ASSERT_TRUE(c) << "sequence " << i << " has no decision";
    EXPECT_EQ(mimic::gst::get_label_meta(decided[i]).value_or(""), test_labels[i]);
    const mimic::Classification& e = eval.decisions[i];
    EXPECT_EQ(c->label, e.label) << "sequence " << i << " (" << test_labels[i] << ")";
    EXPECT_EQ(c->unknown, e.unknown) << "sequence " << i;
    // The same numbers up to the times' rounding to nanoseconds in the stream.
    EXPECT_NEAR(c->distance, e.distance, 1e-6 * (1 + std::fabs(e.distance))) << "sequence " << i;
    same += c->label == e.label;
    right_stream += c->label == test_labels[i];
    right_eval += e.label == test_labels[i];
  }
  EXPECT_EQ(right_stream, right_eval);
  RecordProperty("test_sequences", int(decided.size()));
  RecordProperty("right_stream", int(right_stream));
  RecordProperty("right_eval", int(right_eval));
  std::printf(
      "AS1 cross-subject: %zu test sequences, stream %zu right, mimic eval %zu right, "
      "%zu identical decisions\n",
      decided.size(), right_stream, right_eval, same);
  unref_all(decided);
  gst_object_unref(ipca);
  gst_harness_teardown(h);
}
