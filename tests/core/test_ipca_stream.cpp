// ipca's stream policy without GStreamer (core/ipca_stream.hpp): what refuses a run before it
// starts, the model file's writer lock and checkpoints (with and without a follower), whether a
// stream fits the model, the off-line start, what a sequence does in each mode (train, classify,
// self-train through the gate), new training's freeze, the per-class count, and the saves.
// tests/elements/test_ipca.cpp checks the same through the element.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "base/error.hpp"
#include "core/initial_set.hpp"
#include "core/ipca_stream.hpp"
#include "core_test_support.hpp"
#include "synth_test_data.hpp"

using namespace mimic;
using synth_test::Figure;

namespace {

Layout figure_layout() { return Layout::from_strings("m0,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10", 2, ""); }

Config small(Method method = Method::nonincremental_online) {
  Config c;
  c.k = 4;
  c.method = method;
  return c;
}

bool on_disk(const std::string& path) { return std::filesystem::exists(path); }

IpcaStart start_of(IpcaMode mode, const std::string& location, const Config& c,
                   unsigned save_interval = 0) {
  IpcaStart s;
  s.mode = mode;
  s.model_location = location;
  s.config = c;
  s.save_interval = save_interval;
  return s;
}

std::optional<IpcaStream> open(const IpcaStart& start, IpcaProblem* p,
                               std::string* warning = nullptr) {
  return IpcaStream::open(start, on_disk, p, warning);
}

IpcaStream open_ok(const IpcaStart& start, std::string* warning = nullptr) {
  IpcaProblem p{};
  auto s = open(start, &p, warning);
  EXPECT_TRUE(s) << p.message;
  return std::move(*s);
}
IpcaStream open_ok(IpcaMode mode, const std::string& location, const Config& c,
                   unsigned save_interval = 0) {
  return open_ok(start_of(mode, location, c, save_interval));
}

std::vector<Sequence> performances(int reps, unsigned seed) {
  std::mt19937 rng(seed);
  return Figure().training(reps, 16, rng);
}

}  // namespace

TEST(IpcaStream, RefusesToStartWithoutAModelOrAFolderToSaveIn) {
  const auto dir = core_test::fresh_dir("ipca-stream", "refusals");
  IpcaProblem p{};
  EXPECT_FALSE(open(start_of(IpcaMode::classify, "", small()), &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::no_model);
  EXPECT_EQ(p.message,
            "ipca mode=classify needs a model: set model-location to a model learned with "
            "mode=train (or initial-location to labelled recordings)");
  const std::string missing = (dir / "none.mimic").string();
  EXPECT_FALSE(open(start_of(IpcaMode::self_train, missing, small()), &p));
  EXPECT_EQ(p.message, "ipca model-location \"" + missing +
                           "\": the model does not exist; mode=self-train starts from a learned "
                           "model (train one with mode=train, or fix the path)");
  const std::string nofolder = (dir / "no" / "m.mimic").string();
  EXPECT_FALSE(open(start_of(IpcaMode::train, nofolder, small()), &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::no_folder);
  EXPECT_EQ(p.message, "ipca model-location \"" + nofolder + "\": the folder \"" +
                           (dir / "no").string() +
                           "\" does not exist, so the model could not be saved at the end "
                           "(create it, or fix the path)");
  const std::string junk = (dir / "junk.mimic").string();
  std::ofstream(junk) << "not a model";
  EXPECT_FALSE(open(start_of(IpcaMode::classify, junk, small()), &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::unreadable);
  EXPECT_EQ(
      p.message.rfind(
          "ipca model-location \"" + junk + "\": the model cannot be loaded: " + junk + ": ", 0),
      0u)
      << p.message;
  EXPECT_EQ(p.message,
            "ipca model-location \"" + junk + "\": " +
                refuse_unreadable_model(p.message.substr(p.message.find(junk + ": "))).reason);
  Config bad = small();
  bad.k = 0;
  EXPECT_FALSE(open(start_of(IpcaMode::train, "", bad), &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::bad_settings);
  EXPECT_EQ(p.message, "Invalid ipca settings: ipca: k must be at least 1 (got 0)");
}

// The refusal `mimic run` checks before start (pipelines/spec/preflight.cpp) is the element's.
TEST(IpcaStream, TheRefusalWithoutAModelIsOneTextForTheElementAndMimicRun) {
  IpcaStart s = start_of(IpcaMode::classify, "", small());
  auto r = refuse_without_model(s, false);
  ASSERT_TRUE(r);
  EXPECT_STREQ(r->property, "mode");
  EXPECT_EQ(r->reason,
            "mode=classify needs a model: set model-location to a model learned with mode=train "
            "(or initial-location to labelled recordings)");
  IpcaProblem p{};
  EXPECT_FALSE(open(s, &p));
  EXPECT_EQ(p.message, "ipca " + r->reason);

  s = start_of(IpcaMode::self_train, "nowhere/none.mimic", small());
  r = refuse_without_model(s, false, "'nowhere/none.mimic'");
  ASSERT_TRUE(r);
  EXPECT_STREQ(r->property, "model-location");
  EXPECT_EQ(r->reason,
            "the model 'nowhere/none.mimic' does not exist; mode=self-train starts from a learned "
            "model (train one with mode=train, or fix the path)");
  EXPECT_FALSE(open(s, &p));
  EXPECT_EQ(p.message, "ipca model-location \"nowhere/none.mimic\": " +
                           refuse_without_model(s, false)->reason);

  // Nothing to refuse: training (it makes the model), a model that is there, the off-line start.
  EXPECT_FALSE(refuse_without_model(start_of(IpcaMode::train, "", small()), false));
  EXPECT_FALSE(refuse_without_model(s, true));
  s.initial_location = "takes/";
  EXPECT_FALSE(refuse_without_model(s, false));
}

// The other refusals `mimic run` makes before start in the element's words: when each applies.
TEST(IpcaStream, TheRefusalsMimicRunSharesSayWhenAndWhy) {
  EXPECT_FALSE(frames_mismatch(16, 16));
  EXPECT_FALSE(frames_mismatch(16, 0));  // a model that learned nothing takes the stream's
  EXPECT_EQ(frames_mismatch(16, 32, "'m.mimic'"),
            "sequences of frames=16, but the model 'm.mimic' was trained with frames=32: set "
            "seqbuffer frames=32");
  IpcaStart s = start_of(IpcaMode::train, "m.mimic", small());
  EXPECT_FALSE(refuse_initial_location(s, 5));  // no off-line start
  s.initial_location = "takes/";
  EXPECT_FALSE(refuse_initial_location(s, 0));  // a model that has learned nothing
  auto r = refuse_initial_location(s, 1, "'m.mimic'");
  ASSERT_TRUE(r);
  EXPECT_STREQ(r->property, "initial-location");
  EXPECT_EQ(r->reason,
            "the model 'm.mimic' has already learned 1 sequence; the off-line start begins a new "
            "model (unset initial-location, or name a new model-location)");
  const IpcaRefusal u = refuse_unreadable_model("m.mimic: not a mimic model file");
  EXPECT_STREQ(u.property, "model-location");
  EXPECT_EQ(u.reason, "the model cannot be loaded: m.mimic: not a mimic model file");
}

TEST(IpcaStream, TheStreamMustFitTheModel) {
  IpcaStream s = open_ok(IpcaMode::train, "", small());
  EXPECT_FALSE(s.set_stream(figure_layout(), 16, std::nullopt));
  for (const Sequence& q : performances(1, 3)) s.take(q, IpcaMode::train, {});
  auto p = s.set_stream(figure_layout(), 8, std::nullopt);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->message,
            "Input sequences of frames=8, but the model was trained with frames=16: set seqbuffer "
            "frames=16.");
  EXPECT_EQ(p->detail, "input: markers=m0,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10 dims=2 frames=8");
  p = s.set_stream(Layout::from_strings("a,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10", 2, ""), 16,
                   std::nullopt);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->message,
            "Input sequences do not match the model: other markers (the model's: "
            "m0,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10, 2 D).");
  // The preparation: recorded by the first stream that says it, then required.
  PrepareConfig centroid = default_preparation(figure_layout());
  EXPECT_FALSE(s.set_stream(figure_layout(), 16, centroid));
  ASSERT_TRUE(s.model().preparation());
  EXPECT_TRUE(same_preparation(*s.model().preparation(), centroid));
  PrepareConfig raw = centroid;
  raw.normalise.mode = Normalisation::none;
  p = s.set_stream(figure_layout(), 16, raw);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->message.rfind("Input sequences are prepared otherwise than the model was trained "
                             "with: ",
                             0),
            0u)
      << p->message;
  EXPECT_NE(p->message.find("normalise"), std::string::npos) << p->message;
}

// Train learns the labelled sequences (and classifies unlabelled ones once there are classes);
// classify never learns and never shows the true label; self-train learns what the gate lets
// through, as the class it decided.
TEST(IpcaStream, WhatASequenceDoesInEachMode) {
  IpcaStream s = open_ok(IpcaMode::train, "", small());
  ASSERT_FALSE(s.set_stream(figure_layout(), 16, std::nullopt));
  Sequence unlabelled = performances(1, 4)[0];
  unlabelled.label.clear();
  EXPECT_FALSE(s.take(unlabelled, IpcaMode::train, {}).classification);  // nothing learned yet
  for (const Sequence& q : performances(3, 5)) {
    const auto o = s.take(q, IpcaMode::train, {});
    EXPECT_TRUE(o.learned);
    EXPECT_EQ(o.learned_as, q.label);
    EXPECT_FALSE(o.classification);
  }
  EXPECT_EQ(s.learned_per_class().at("M4"), 3u);
  EXPECT_EQ(s.model().updates(), 18u);
  const auto train_unlabelled = s.take(unlabelled, IpcaMode::train, {});
  ASSERT_TRUE(train_unlabelled.classification);
  EXPECT_FALSE(train_unlabelled.learned);

  const std::vector<Sequence> fresh = performances(1, 6);
  int right = 0;
  for (const Sequence& q : fresh) {
    const auto o = s.take(q, IpcaMode::classify, {});
    ASSERT_TRUE(o.classification);
    EXPECT_FALSE(o.learned);
    right += o.classification->label == q.label;
  }
  EXPECT_GE(right, 5);  // of 6: the figure's behaviours are far apart
  EXPECT_EQ(s.model().updates(), 18u);

  Gate strict;
  strict.min_margin = 1e300;  // nothing is sure enough
  const auto refused = s.take(fresh[0], IpcaMode::self_train, strict);
  ASSERT_TRUE(refused.classification);
  EXPECT_FALSE(refused.learned);
  const auto taken = s.take(fresh[1], IpcaMode::self_train, Gate{});
  ASSERT_TRUE(taken.classification);
  EXPECT_TRUE(taken.learned);
  EXPECT_EQ(taken.learned_as, taken.classification->label);
  EXPECT_EQ(s.model().updates(), 19u);
  EXPECT_EQ(s.learned_per_class().at(taken.learned_as), 4u);
}

TEST(IpcaStream, NewTrainingFreezesBeforeAnythingButTraining) {
  IpcaStream s = open_ok(IpcaMode::train, "", small(Method::new_training));
  ASSERT_FALSE(s.set_stream(figure_layout(), 16, std::nullopt));
  Sequence first = performances(1, 8)[0];
  s.take(first, IpcaMode::classify, {});  // nothing learned yet: nothing to freeze
  EXPECT_FALSE(s.model().frozen());
  for (const Sequence& q : performances(1, 9)) s.take(q, IpcaMode::train, {});
  EXPECT_FALSE(s.model().frozen());
  s.take(first, IpcaMode::self_train, Gate{});
  EXPECT_TRUE(s.model().frozen());
}

TEST(IpcaStream, SavesEverySaveIntervalAndAtTheEndOnlyWhatChanged) {
  const auto dir = core_test::fresh_dir("ipca-stream", "saves");
  const std::string path = (dir / "m.mimic").string();
  IpcaStream s = open_ok(IpcaMode::train, path, small(), 4);
  ASSERT_FALSE(s.set_stream(figure_layout(), 16, std::nullopt));
  EXPECT_FALSE(s.save());  // nothing learned
  const std::vector<Sequence> seqs = performances(1, 10);
  for (std::size_t i = 0; i < seqs.size(); ++i) {
    const auto o = s.take(seqs[i], IpcaMode::train, {});
    EXPECT_EQ(o.save_now, i == 3) << i;
    if (o.save_now) {
      EXPECT_TRUE(s.save());
    }
  }
  EXPECT_TRUE(s.save());   // the two learned since
  EXPECT_FALSE(s.save());  // nothing new
  IpcaStream again = open_ok(IpcaMode::classify, path, small());
  EXPECT_TRUE(again.loaded());
  EXPECT_EQ(again.model().updates(), 6u);
  EXPECT_FALSE(again.set_stream(figure_layout(), 16, std::nullopt));
  // Loaded and classified only: nothing to save.
  again.take(seqs[0], IpcaMode::classify, {});
  EXPECT_FALSE(again.save());
}

// The model file is held from open to the stream's end: a second writer is refused at once, a
// reader (classify) is not. Each save is the next checkpoint of the file's series.
TEST(IpcaStream, HoldsTheModelFileAndNumbersItsCheckpoints) {
  const auto dir = core_test::fresh_dir("ipca-stream", "lock");
  const std::string path = (dir / "m.mimic").string();
  IpcaStream s = open_ok(IpcaMode::train, path, small());
  IpcaProblem p{};
  EXPECT_FALSE(open(start_of(IpcaMode::train, path, small()), &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::locked);
  EXPECT_EQ(p.message.rfind("ipca model-location \"" + path + "\": ", 0), 0u) << p.message;
  EXPECT_NE(p.message.find("being written by another process"), std::string::npos) << p.message;
  ASSERT_FALSE(s.set_stream(figure_layout(), 16, std::nullopt));
  const std::vector<Sequence> seqs = performances(1, 11);
  s.take(seqs[0], IpcaMode::train, {});
  const auto first = s.save();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->generation, 1u);
  EXPECT_FALSE(s.take_unannounced());  // no follower: nothing to announce
  s.take(seqs[1], IpcaMode::train, {});
  const auto second = s.save();
  ASSERT_TRUE(second);
  EXPECT_EQ(second->generation, 2u);
  EXPECT_EQ(second->lineage, first->lineage);
  EXPECT_EQ(IncrementalPca::checkpoint_of(read_file(path, kModelFileKind)), *second);
  // A classify run only reads: it takes no lock while the writer holds it, and saves nothing.
  IpcaStream reader = open_ok(IpcaMode::classify, path, small());
  EXPECT_EQ(reader.model().updates(), 2u);
  EXPECT_FALSE(reader.save());
}

// With a follower (lda-synth's state saved as the same checkpoints), each checkpoint names it in
// a PAIR record and is to be announced once; at the next start, a checkpoint the follower never
// reached is taken back before loading.
TEST(IpcaStream, LeadsAPairOfCheckpointsAndTakesBackOneTheFollowerMissed) {
  const auto dir = core_test::fresh_dir("ipca-stream", "pair");
  const std::string path = (dir / "m.mimic").string();
  const std::string follower = (dir / "s.lda").string();
  IpcaStart start = start_of(IpcaMode::train, path, small());
  start.follower = follower;
  {
    IpcaStream s = open_ok(start);
    EXPECT_EQ(s.leader(), leader_path(path));
    EXPECT_EQ(leader_path(path), std::filesystem::absolute(path).lexically_normal().string());
    ASSERT_FALSE(s.set_stream(figure_layout(), 16, std::nullopt));
    for (const Sequence& q : performances(1, 12)) s.take(q, IpcaMode::train, {});
    const auto id = s.save();
    ASSERT_TRUE(id);
    EXPECT_EQ(s.take_unannounced(), *id);
    EXPECT_FALSE(s.take_unannounced());  // once
    EXPECT_EQ(partner_in(read_file(path, kModelFileKind), "MIMICPCA", path), follower);
  }
  // The follower never saved checkpoint 1 (no state file): the model that save created goes.
  std::string said;
  IpcaStream again = open_ok(start, &said);
  EXPECT_EQ(said, path + " was removed: its first checkpoint 1 never reached " + follower +
                      " (the run before stopped between their two saves)");
  EXPECT_FALSE(again.loaded());
  EXPECT_EQ(again.model().updates(), 0u);
  EXPECT_FALSE(std::filesystem::exists(path));
}

namespace {

// `seqs` as one labelled marker recording at 10 frames per second.
MarkerFile recording_of(const std::vector<Sequence>& seqs) {
  MarkerFile f;
  f.header.layout = figure_layout();
  f.header.fps = 10.0;
  double t = 0.0;
  for (const Sequence& s : seqs)
    for (Eigen::Index j = 0; j < s.X.cols(); ++j, t += 0.1) {
      Frame fr;
      fr.time = t;
      fr.label = s.label;
      for (int m = 0; m < Figure::kMarkers; ++m)
        fr.markers.push_back(Marker::at(s.X(2 * m, j), s.X(2 * m + 1, j)));
      f.frames.push_back(fr);
    }
  return f;
}

}  // namespace

// The off-line start: the recordings cut at their labels and prepared as the stream's sequences,
// learned by core's start_offline once the stream says how they are prepared; refused for a model
// that has learned; a classify run may start from it alone.
TEST(IpcaStream, OfflineStartLearnsTheRecordingsOnceTheStreamIsKnown) {
  const auto dir = core_test::fresh_dir("ipca-stream", "offline");
  const std::string path = (dir / "m.mimic").string();
  const MarkerFile rec = recording_of(performances(2, 13));
  IpcaStart start = start_of(IpcaMode::train, path, small());
  start.initial_location = "initial.csv";
  IpcaStream s = open_ok(start);
  EXPECT_EQ(s.initial_location(), "initial.csv");
  s.set_initial({rec}, {});
  ASSERT_FALSE(s.check_stream(figure_layout(), 16));
  EXPECT_EQ(s.model().updates(), 0u);  // not before the preparation is known
  const PrepareConfig prep = default_preparation(figure_layout());
  ASSERT_FALSE(s.set_preparation(prep));
  const auto o = s.take_offline_start();
  ASSERT_TRUE(o);
  EXPECT_FALSE(s.take_offline_start());  // once

  PrepareConfig p = prep;
  p.frames = 16;
  const InitialSet set = initial_set({rec}, figure_layout(), p);
  IncrementalPca want(small());
  want.set_layout(figure_layout());
  want.start_offline(set.sequences);
  EXPECT_EQ(o->sequences, set.sequences.size());
  EXPECT_EQ(o->refused, set.dropped);
  EXPECT_EQ(o->per_class.size(), 6u);
  ASSERT_EQ(s.model().updates(), want.updates());
  EXPECT_LT((s.model().mean() - want.mean()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(s.learned_per_class().empty());  // the summary counts the stream's only
  EXPECT_TRUE(s.save());                       // the started model is written

  // Now the model has learned: another off-line start into it is refused at open.
  IpcaProblem problem{};
  start.model_location = (dir / "other.mimic").string();
  s.model().save(start.model_location);
  EXPECT_FALSE(open(start, &problem));
  EXPECT_EQ(problem.kind, IpcaProblem::Kind::bad_settings);
  EXPECT_EQ(problem.message, "ipca initial-location \"initial.csv\": the model \"" +
                                 start.model_location + "\" has already learned " +
                                 std::to_string(want.updates()) +
                                 " sequences; the off-line start begins a new model (unset "
                                 "initial-location, or name a new model-location)");

  // classify without a model file: the recordings stand in for it; nothing is written.
  IpcaStart classify = start_of(IpcaMode::classify, "", small());
  classify.initial_location = "initial.csv";
  IpcaStream c = open_ok(classify);
  c.set_initial({rec}, {});
  ASSERT_FALSE(c.set_stream(figure_layout(), 16, std::nullopt));  // not said: raw, 16 frames
  ASSERT_TRUE(c.take_offline_start());
  EXPECT_EQ(c.model().updates(), want.updates());
  const Sequence probe = performances(1, 14)[2];
  const auto r = c.take(probe, IpcaMode::classify, {});
  ASSERT_TRUE(r.classification);
  EXPECT_EQ(r.classification->label, probe.label);
  EXPECT_FALSE(c.save());

  // Recordings of other markers: the stream does not start, naming initial-location.
  IpcaStream bad = open_ok(classify);
  MarkerFile other = rec;
  other.header.layout = Layout::from_strings("a,m1,m2,m3,m4,m5,m6,m7,m8,m9,m10", 2, "");
  bad.set_initial({other}, {});
  const auto refused = bad.set_stream(figure_layout(), 16, std::nullopt);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->kind, IpcaProblem::Kind::bad_settings);
  EXPECT_EQ(refused->message.rfind("ipca initial-location \"initial.csv\": ", 0), 0u)
      << refused->message;
}
