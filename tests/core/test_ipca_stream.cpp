// ipca's stream policy without GStreamer (core/ipca_stream.hpp): what refuses a run before it
// starts, whether a stream fits the model, what a sequence does in each mode (train, classify,
// self-train through the gate), new training's freeze, the per-class count, and the saves.
// tests/elements/test_ipca.cpp checks the same through the element.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "core/error.hpp"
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

IpcaStream open_ok(IpcaMode mode, const std::string& location, bool exists, const Config& c,
                   unsigned save_interval = 0) {
  IpcaProblem p{};
  auto s = IpcaStream::open(mode, location, exists, c, save_interval, &p);
  EXPECT_TRUE(s) << p.message;
  return std::move(*s);
}

std::vector<Sequence> performances(int reps, unsigned seed) {
  std::mt19937 rng(seed);
  return Figure().training(reps, 16, rng);
}

}  // namespace

TEST(IpcaStream, RefusesToStartWithoutAModelOrAFolderToSaveIn) {
  const auto dir = core_test::fresh_dir("ipca-stream", "refusals");
  IpcaProblem p{};
  EXPECT_FALSE(IpcaStream::open(IpcaMode::classify, "", false, small(), 0, &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::no_model);
  EXPECT_EQ(p.message,
            "ipca mode=classify needs a model: set model-location to a model learned with "
            "mode=train");
  const std::string missing = (dir / "none.mimic").string();
  EXPECT_FALSE(IpcaStream::open(IpcaMode::self_train, missing, false, small(), 0, &p));
  EXPECT_EQ(p.message, "ipca model-location \"" + missing +
                           "\": the model does not exist; mode=self-train starts from a learned "
                           "model (train one with mode=train, or fix the path)");
  const std::string nofolder = (dir / "no" / "m.mimic").string();
  EXPECT_FALSE(IpcaStream::open(IpcaMode::train, nofolder, false, small(), 0, &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::no_folder);
  EXPECT_EQ(p.message, "ipca model-location \"" + nofolder + "\": the folder \"" +
                           (dir / "no").string() +
                           "\" does not exist, so the model could not be saved at the end "
                           "(create it, or fix the path)");
  const std::string junk = (dir / "junk.mimic").string();
  std::ofstream(junk) << "not a model";
  EXPECT_FALSE(IpcaStream::open(IpcaMode::classify, junk, true, small(), 0, &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::unreadable);
  EXPECT_EQ(p.message, "Could not load the model \"" + junk + "\".");
  EXPECT_FALSE(p.detail.empty());
  Config bad = small();
  bad.k = 0;
  EXPECT_FALSE(IpcaStream::open(IpcaMode::train, "", false, bad, 0, &p));
  EXPECT_EQ(p.kind, IpcaProblem::Kind::bad_settings);
  EXPECT_EQ(p.message, "Invalid ipca settings: ipca: k must be at least 1 (got 0)");
}

TEST(IpcaStream, TheStreamMustFitTheModel) {
  IpcaStream s = open_ok(IpcaMode::train, "", false, small());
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
  IpcaStream s = open_ok(IpcaMode::train, "", false, small());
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
  IpcaStream s = open_ok(IpcaMode::train, "", false, small(Method::new_training));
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
  IpcaStream s = open_ok(IpcaMode::train, path, false, small(), 4);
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
  IpcaStream again = open_ok(IpcaMode::classify, path, true, small());
  EXPECT_TRUE(again.loaded());
  EXPECT_EQ(again.model().updates(), 6u);
  EXPECT_FALSE(again.set_stream(figure_layout(), 16, std::nullopt));
  // Loaded and classified only: nothing to save.
  again.take(seqs[0], IpcaMode::classify, {});
  EXPECT_FALSE(again.save());
}
