// Generations of a state file and the previous one kept beside it (base/checkpoint.hpp).
#include <gtest/gtest.h>

#include <fstream>

#include "base/checkpoint.hpp"
#include "base/error.hpp"
#include "base_test_util.hpp"

namespace fs = std::filesystem;
using mimic::CheckpointId;

namespace {
constexpr mimic::FileKind kKind{"a test state", 1u << 20};

std::string file(CheckpointId id, const std::string& body) {
  mimic::ContainerWriter w("MIMICTST", id);
  w.record("BODY", 1).str(body);
  return w.finish();
}

std::string body_of(const std::string& bytes, const char* magic = "MIMICTST") {
  const auto c = mimic::Container::parse(bytes, magic, "test state", "t", {"BODY"});
  auto r = c.require("BODY");
  return r.str(1000, "body");
}
}  // namespace

TEST(Checkpoint, EachSaveKeepsThePreviousGenerationBesideIt) {
  const fs::path d = mimic::test::fresh_dir("gen");
  const std::string path = (d / "s.bin").string();
  const std::uint64_t L = mimic::new_lineage();
  EXPECT_NE(L, 0u);
  auto lock = mimic::WriterLock::acquire(path, "test");
  EXPECT_FALSE(mimic::load_generation(path, kKind, "MIMICTST"));
  mimic::save_generation(lock, file({1, L}, "one"), "MIMICTST");
  EXPECT_FALSE(fs::exists(mimic::previous_generation_path(path)));
  mimic::save_generation(lock, file({2, L}, "two"), "MIMICTST");
  mimic::save_generation(lock, file({3, L}, "three"), "MIMICTST");
  EXPECT_EQ(mimic::peek_generation(path, kKind, "MIMICTST"), (CheckpointId{3, L}));
  EXPECT_EQ(mimic::peek_generation(mimic::previous_generation_path(path), kKind, "MIMICTST"),
            (CheckpointId{2, L}));

  // The partner is at 3: the current file. At 2: the previous one. Another lineage: the current.
  auto at3 = mimic::load_generation(path, kKind, "MIMICTST", CheckpointId{3, L});
  ASSERT_TRUE(at3);
  EXPECT_EQ(body_of(at3->bytes), "three");
  auto at2 = mimic::load_generation(path, kKind, "MIMICTST", CheckpointId{2, L});
  ASSERT_TRUE(at2);
  EXPECT_EQ(body_of(at2->bytes), "two");
  EXPECT_EQ(at2->path, mimic::previous_generation_path(path));
  EXPECT_EQ(at2->id, (CheckpointId{2, L}));
  auto other = mimic::load_generation(path, kKind, "MIMICTST", CheckpointId{1, L + 1});
  EXPECT_EQ(body_of(other->bytes), "three");
  // Two behind: the previous generation does not reach back that far; the current file is taken.
  auto at1 = mimic::load_generation(path, kKind, "MIMICTST", CheckpointId{1, L});
  EXPECT_EQ(body_of(at1->bytes), "three");

  // After going back to 2, the next save is 3 again: PATH (the abandoned 3) is not kept as the
  // previous generation, which stays 2.
  mimic::save_generation(lock, file({3, L}, "three again"), "MIMICTST");
  EXPECT_EQ(body_of(mimic::read_file(path, kKind)), "three again");
  EXPECT_EQ(body_of(mimic::read_file(mimic::previous_generation_path(path), kKind)), "two");
  fs::remove_all(d);
}

TEST(Checkpoint, ASaveRemovesWhatAKilledWriterLeft) {
  const fs::path d = mimic::test::fresh_dir("stale");
  const std::string path = (d / "s.bin").string();
  std::ofstream(d / ".s.bin.tmp-Ab12Cd") << "half";
  std::ofstream(d / ".s.bin.prev.tmp-link00") << "";
  auto lock = mimic::WriterLock::acquire(path, "test");
  mimic::save_generation(lock, file({1, 5}, "one"), "MIMICTST");
  mimic::save_generation(lock, file({2, 5}, "two"), "MIMICTST");
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(d)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{".s.bin.lock", "s.bin", "s.bin.prev"}));
  fs::remove_all(d);
}

namespace {
std::string gen_file(const char* magic, CheckpointId id, const std::string& body) {
  mimic::ContainerWriter w(magic, id);
  w.record("BODY", 1).str(body);
  return w.finish();
}
std::optional<CheckpointId> at(const std::string& p, const char* magic) {
  return mimic::peek_generation(p, kKind, magic);
}
}  // namespace

// ipca saves its model (the leader) first, then lda-synth its state (the follower), for every
// checkpoint. A run killed between the two leaves the model one checkpoint ahead; the next start
// puts the pair back together.
TEST(CheckpointPair, TheLeaderGoesBackWhenARunStoppedBetweenTheTwoSaves) {
  const fs::path d = mimic::test::fresh_dir("pair");
  const std::string model = (d / "m.mimic").string(), state = (d / "s.lda").string();
  {
    mimic::CheckpointFile lead(model, "MIMICPCA", "ipca");
    mimic::CheckpointFile follow(state, "MIMICLDA", "lda-synth");
    for (int g = 0; g < 3; ++g) {
      const CheckpointId id = lead.next();
      lead.save(gen_file("MIMICPCA", id, "model " + std::to_string(id.generation)), id);
      follow.save(gen_file("MIMICLDA", id, "state " + std::to_string(id.generation)), id);
    }
    // The fourth checkpoint: the model is saved, the run dies before the state is.
    const CheckpointId id = lead.next();
    lead.save(gen_file("MIMICPCA", id, "model 4"), id);
  }
  ASSERT_EQ(at(model, "MIMICPCA")->generation, 4u);
  ASSERT_EQ(at(state, "MIMICLDA")->generation, 3u);
  const std::string said = mimic::reconcile_pair(state, "MIMICLDA", model, "MIMICPCA", kKind);
  EXPECT_NE(said.find("went back from checkpoint 4 to 3"), std::string::npos) << said;
  EXPECT_EQ(at(model, "MIMICPCA"), at(state, "MIMICLDA"));
  EXPECT_EQ(body_of(mimic::read_file(model, kKind), "MIMICPCA"), "model 3");
  // Consistent now: nothing more to do; and the series goes on from 3.
  EXPECT_EQ(mimic::reconcile_pair(state, "MIMICLDA", model, "MIMICPCA", kKind), "");
  mimic::CheckpointFile lead(model, "MIMICPCA", "ipca");
  lead.continue_from(*at(model, "MIMICPCA"));
  const CheckpointId id = lead.next();
  EXPECT_EQ(id.generation, 4u);
  lead.save(gen_file("MIMICPCA", id, "model 4 again"), id);
  EXPECT_EQ(body_of(mimic::read_file(mimic::previous_generation_path(model), kKind), "MIMICPCA"),
            "model 3");
  fs::remove_all(d);
}

TEST(CheckpointPair, UnrelatedOrDivergedFilesAreLeftAlone) {
  const fs::path d = mimic::test::fresh_dir("pair-alone");
  const std::string model = (d / "m.mimic").string(), state = (d / "s.lda").string();
  {
    auto lm = mimic::WriterLock::acquire(model, "t");
    auto ls = mimic::WriterLock::acquire(state, "t");
    mimic::save_generation(lm, gen_file("MIMICPCA", {5, 1}, "m"), "MIMICPCA");
    mimic::save_generation(ls, gen_file("MIMICLDA", {2, 1}, "s"), "MIMICLDA");
  }
  // Same lineage, three checkpoints apart: the model learned on without the state.
  EXPECT_NE(mimic::reconcile_pair(state, "MIMICLDA", model, "MIMICPCA", kKind).find("saved apart"),
            std::string::npos);
  EXPECT_EQ(at(model, "MIMICPCA")->generation, 5u);
  {
    auto ls = mimic::WriterLock::acquire(state, "t");
    mimic::save_generation(ls, gen_file("MIMICLDA", {4, 2}, "other"), "MIMICLDA");
  }
  EXPECT_EQ(mimic::reconcile_pair(state, "MIMICLDA", model, "MIMICPCA", kKind), "");  // lineages
  EXPECT_EQ(mimic::reconcile_pair((d / "none").string(), "MIMICLDA", model, "MIMICPCA", kKind), "");
  fs::remove_all(d);
}

TEST(CheckpointPair, TheFollowerGoesBackWhenItIsAhead) {
  const fs::path d = mimic::test::fresh_dir("pair-follower");
  const std::string model = (d / "m.mimic").string(), state = (d / "s.lda").string();
  {
    auto lm = mimic::WriterLock::acquire(model, "t");
    auto ls = mimic::WriterLock::acquire(state, "t");
    mimic::save_generation(lm, gen_file("MIMICPCA", {1, 7}, "m1"), "MIMICPCA");
    mimic::save_generation(ls, gen_file("MIMICLDA", {1, 7}, "s1"), "MIMICLDA");
    mimic::save_generation(ls, gen_file("MIMICLDA", {2, 7}, "s2"), "MIMICLDA");
  }
  EXPECT_NE(mimic::reconcile_pair(state, "MIMICLDA", model, "MIMICPCA", kKind)
                .find(state + " went back from checkpoint 2 to 1"),
            std::string::npos);
  EXPECT_EQ(body_of(mimic::read_file(state, kKind), "MIMICLDA"), "s1");
  fs::remove_all(d);
}

TEST(CheckpointPair, ThePartnerPathRidesInAnOptionalRecord) {
  mimic::ContainerWriter w("MIMICLDA", {1, 2});
  w.record("BODY", 1).str("x");
  mimic::write_pair_record(w, "/data/model.mimic");
  const std::string s = w.finish();
  // A reader that knows the record finds the path; one that does not skips it.
  EXPECT_EQ(mimic::pair_of(mimic::Container::parse(s, "MIMICLDA", "a test state", "t",
                                                   {"BODY", mimic::kPairTag})),
            "/data/model.mimic");
  EXPECT_EQ(mimic::pair_of(mimic::Container::parse(s, "MIMICLDA", "a test state", "t", {"BODY"})),
            "");
}

namespace {
// A leader file of checkpoint `id`; naming `follower` in its PAIR record when not empty.
std::string leader_file(CheckpointId id, const std::string& body, const std::string& follower) {
  mimic::ContainerWriter w("MIMICPCA", id);
  if (!follower.empty()) mimic::write_pair_record(w, follower);
  w.record("BODY", 1).str(body);
  return w.finish();
}
std::string leader_body(const std::string& path) {
  const std::string bytes = mimic::read_file(path, kKind);  // the container refers to it
  const auto c = mimic::Container::parse(bytes, "MIMICPCA", "t", path, {"BODY", mimic::kPairTag});
  return c.require("BODY").str(1000, "body");
}
struct LeaderPair {
  fs::path d;
  std::string model, state;
  explicit LeaderPair(const char* name)
      : d(mimic::test::fresh_dir(name)),
        model((d / "m.mimic").string()),
        state((d / "s.lda").string()) {}
  ~LeaderPair() { fs::remove_all(d); }
  void save_model(CheckpointId id, const std::string& body, bool names) {
    auto l = mimic::WriterLock::acquire(model, "t");
    mimic::save_generation(l, leader_file(id, body, names ? state : ""), "MIMICPCA");
  }
  void save_state(CheckpointId id) {
    auto l = mimic::WriterLock::acquire(state, "t");
    mimic::save_generation(l, gen_file("MIMICLDA", id, "s"), "MIMICLDA");
  }
  std::string rewind() {
    auto l = mimic::WriterLock::acquire(model, "ipca");
    return mimic::rewind_leader(l, "MIMICPCA", state, "MIMICLDA", kKind, [&](std::string_view b) {
      return mimic::pair_of(mimic::Container::parse(b, "MIMICPCA", "t", "t",
                                                    {"BODY", mimic::kPairTag})) == state;
    });
  }
};
}  // namespace

// ipca saves its model (the leader, naming lda-synth's state) first, then lda-synth its state as
// the same checkpoint. A run killed between the two leaves the model one checkpoint ahead: at the
// next start ipca goes back to the file that save replaced.
TEST(CheckpointLeader, ACheckpointTheFollowerNeverReachedIsTakenBack) {
  LeaderPair p("leader-ahead");
  const std::uint64_t L = mimic::new_lineage();
  for (std::uint64_t g = 1; g <= 3; ++g) {
    p.save_model({g, L}, "model " + std::to_string(g), true);
    p.save_state({g, L});
  }
  EXPECT_EQ(p.rewind(), "");  // consistent
  p.save_model({4, L}, "model 4", true);
  const std::string said = p.rewind();
  EXPECT_NE(said.find("went back from checkpoint 4"), std::string::npos) << said;
  EXPECT_EQ(leader_body(p.model), "model 3");
  EXPECT_EQ(at(p.model, "MIMICPCA"), at(p.state, "MIMICLDA"));
  EXPECT_EQ(p.rewind(), "");
}

TEST(CheckpointLeader, AnUnfinishedFirstCheckpointGoesBackToTheFileBeforeThePair) {
  {
    // The very first save of the model was the checkpoint: the model goes (nothing before it).
    LeaderPair p("leader-first");
    p.save_model({1, 9}, "model 1", true);
    const std::string said = p.rewind();
    EXPECT_NE(said.find("was removed"), std::string::npos) << said;
    EXPECT_FALSE(fs::exists(p.model));
    EXPECT_FALSE(fs::exists(mimic::previous_generation_path(p.model)));
  }
  {
    // A model learned without a follower (ipca alone, or mimic 0.1's plain save) was continued as
    // the first checkpoint of a pair: back to that model.
    LeaderPair p("leader-first-pair");
    p.save_model({0, 0}, "plain", false);
    p.save_model({1, 9}, "paired 1", true);
    EXPECT_NE(p.rewind().find("went back"), std::string::npos);
    EXPECT_EQ(leader_body(p.model), "plain");
    p.save_model({5, 3}, "alone 5", false);
    p.save_model({6, 3}, "paired 6", true);
    p.save_state({2, 7});  // a state of its own, saved apart before
    EXPECT_NE(p.rewind().find("went back"), std::string::npos);
    EXPECT_EQ(leader_body(p.model), "alone 5");
  }
}

TEST(CheckpointLeader, FilesSavedApartOrNotPairedAreLeftAlone) {
  LeaderPair p("leader-apart");
  p.save_model({4, 2}, "model 4", true);
  p.save_model({5, 2}, "model 5", true);
  p.save_state({2, 2});  // far behind: the model learned on without the state
  const std::string said = p.rewind();
  EXPECT_NE(said.find("saved apart"), std::string::npos) << said;
  EXPECT_EQ(leader_body(p.model), "model 5");
  p.save_model({6, 2}, "model 6", false);  // names no follower: not a pair's leader
  EXPECT_EQ(p.rewind(), "");
  EXPECT_EQ(leader_body(p.model), "model 6");
}

TEST(Checkpoint, ThePreviousFileIsAlwaysTheOneTheLastSaveReplaced) {
  const fs::path d = mimic::test::fresh_dir("prev");
  const std::string path = (d / "s.bin").string(), prev = mimic::previous_generation_path(path);
  {
    auto lock = mimic::WriterLock::acquire(path, "test");
    mimic::save_generation(lock, file({3, 1}, "a"), "MIMICTST");
    mimic::save_generation(lock, file({1, 2}, "b"),
                           "MIMICTST");  // another lineage: kept all the same
    EXPECT_EQ(body_of(mimic::read_file(prev, kKind)), "a");
    fs::remove(path);
    mimic::save_generation(lock, file({2, 2}, "c"), "MIMICTST");  // created: no previous file
    EXPECT_FALSE(fs::exists(prev));
  }
  fs::remove_all(d);
}
