// The off-line start's initial set from labelled recordings (core/initial_set.hpp): cut at the
// label boundaries as seqbuffer mode=labels cuts (rest skipped, too short runs refused), prepared
// as asked, and the errors that name the file.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/initial_set.hpp"
#include "core/preparation.hpp"
#include "core_test_support.hpp"

using namespace mimic;

namespace {

const Layout kTwo({"a", "b"}, 2, {{0, 1}});

// Runs of `labels`, each `n` frames 0.1 s apart: marker a moves along x, b stays 1 to the right.
MarkerFile recording(const std::vector<std::string>& labels, int n, double t0 = 0.0) {
  MarkerFile f;
  f.header.layout = kTwo;
  f.header.fps = 10.0;
  double t = t0;
  for (const std::string& label : labels)
    for (int j = 0; j < n; ++j, t += 0.1) {
      Frame fr;
      fr.time = t;
      fr.label = label;
      fr.markers = {Marker::at(t, 0.5 * t), Marker::at(t + 1.0, 0.0)};
      f.frames.push_back(fr);
    }
  return f;
}

PrepareConfig plain(std::size_t q) {
  PrepareConfig p = default_preparation(kTwo);
  p.frames = q;
  p.normalise = {};
  return p;
}

}  // namespace

TEST(InitialSet, CutsAtLabelsSkipsRestAndPreparesEachRun) {
  // wave (1 s), rest, kick (1 s), a 0.3 s bow (shorter than min-duration 0.5 s: refused).
  MarkerFile f = recording({"wave", "rest", "kick"}, 10);
  const MarkerFile bow = recording({"bow"}, 3, 3.0);
  f.frames.insert(f.frames.end(), bow.frames.begin(), bow.frames.end());
  const InitialSet set = initial_set({f}, kTwo, plain(5));
  ASSERT_EQ(set.sequences.size(), 2u);
  EXPECT_EQ(set.sequences[0].label, "wave");
  EXPECT_EQ(set.sequences[1].label, "kick");
  EXPECT_EQ(set.dropped, 1u);
  EXPECT_EQ(set.segments, 3u);
  // Each run resampled to q = 5 frames between its first and last frame (0 .. 0.9 s for wave).
  const Sequence& w = set.sequences[0];
  ASSERT_EQ(w.X.cols(), 5);
  EXPECT_NEAR(w.X(0, 0), 0.0, 1e-12);
  EXPECT_NEAR(w.X(0, 4), 0.9, 1e-12);
  EXPECT_NEAR(w.X(1, 2), 0.5 * 0.45, 1e-12);
  // The stream's normalisation is applied: centroid-scale makes the first frame's centroid 0.
  PrepareConfig n = plain(5);
  n.normalise = auto_normalise(kTwo);
  const Sequence c = initial_set({f}, kTwo, n).sequences[0];
  EXPECT_NEAR(0.5 * (c.X(0, 0) + c.X(2, 0)), 0.0, 1e-12);
  EXPECT_GT(std::abs(c.X(0, 0) - w.X(0, 0)), 0.5);  // a: 0 px, about -1 body spread
}

TEST(InitialSet, RangesLabelRecordingsWithoutLabels) {
  MarkerFile f = recording({"", ""}, 10);
  EXPECT_EQ(
      core_test::error_of([&] { initial_set({f}, kTwo, plain(4)); }),
      "the off-line start needs labelled behaviours, and the initial set has none (0 labelled "
      "runs, 0 refused)");
  const InitialSet set =
      initial_set({f}, kTwo, plain(4), {{0.0, 0.95, "wave", 1}, {0.95, 2.0, "kick", 2}});
  ASSERT_EQ(set.sequences.size(), 2u);
  EXPECT_EQ(set.sequences[1].label, "kick");
}

TEST(InitialSet, ReadsAFolderInNameOrderAndNamesWhatDoesNotFit) {
  const auto dir = core_test::fresh_dir("initial-set", "folder");
  write_marker_file((dir / "2.csv").string(), recording({"kick"}, 10));
  write_marker_file((dir / "1.csv").string(), recording({"wave"}, 10));
  const auto recs = read_initial_recordings(dir.string());
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_EQ(initial_set(recs, kTwo, plain(4)).sequences[0].label, "wave");  // 1.csv first

  // Another layout than the stream's, in the set or between two files.
  const Layout other({"a", "c"}, 2, {{0, 1}});
  EXPECT_EQ(core_test::error_of([&] { initial_set(recs, other, plain(4)); }),
            "the initial set has markers a,b (2 D), the stream a,c (2 D)");
  MarkerFile odd = recording({"bow"}, 10);
  odd.header.layout = other;
  write_marker_file((dir / "3.csv").string(), odd);
  EXPECT_NE(core_test::error_of([&] {
              read_initial_recordings(dir.string());
            }).find("3.csv: markers a,c (2 D), but"),
            std::string::npos);

  const auto empty = core_test::fresh_dir("initial-set", "empty");
  EXPECT_EQ(core_test::error_of([&] { read_initial_recordings(empty.string()); }),
            empty.string() + ": the folder has no .csv marker file");
  EXPECT_EQ(core_test::error_of([&] { read_initial_recordings((empty / "none.csv").string()); }),
            (empty / "none.csv").string() + ": no such file or folder");
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(empty);
}
