// The synthesis core on real data: MSR Action3D skeletons with 2D screen coordinates
// (W. Li, Z. Zhang, Z. Liu, "Action Recognition Based on A Bag of 3D Points", CVPR workshops 2010),
// read from ../shared/data/msr-action3d-2d (never copied into the repository). Skipped when absent.
//
// Action set AS1 (a02 a03 a05 a06 a10 a13 a18 a20), the "clean" sequences of the CVPR'12 list,
// each resampled to 16 frames and moved so the hip centre of its first frame is at the origin.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/lda.hpp"
#include "core/playback.hpp"
#include "core/relative_trace.hpp"

using namespace mimic;

namespace {

const std::filesystem::path kDir = std::filesystem::path(MIMIC_SHARED_DIR) / "data/msr-action3d-2d";

// A minimal reader for this test only (the project's importer lives elsewhere): 20 lines of
// "u v d c" per frame. Returns false for sequences with untracked (0, 0) or garbage joints.
bool read_msr(const std::filesystem::path& file, Sequence& out) {
  std::ifstream in(file);
  std::vector<double> uv;
  double u, v, d, c;
  while (in >> u >> v >> d >> c) {
    if ((u == 0 && v == 0) || u < -1000 || u > 1000 || v < -1000 || v > 1000) return false;
    uv.push_back(u);
    uv.push_back(v);
  }
  if (uv.size() < 40 * 2 || uv.size() % 40 != 0) return false;
  const Eigen::Index frames = Eigen::Index(uv.size() / 40);
  out.X = Eigen::Map<Eigen::MatrixXd>(uv.data(), 40, frames);
  out.t_begin = 0;
  out.t_end = double(frames - 1) / 15.0;
  return true;
}

}  // namespace

TEST(SynthMsr, As1DecompositionAndRankingOnRealData) {
  if (!std::filesystem::exists(kDir / "README.txt"))
    GTEST_SKIP() << "MSR Action3D 2D data not found at " << kDir.string()
                 << " (the real-data check needs ../shared/data/msr-action3d-2d)";
  std::set<std::string> clean;
  {
    std::ifstream list(kDir / "files_used_in_cvpr12_paper.txt");
    std::string id;
    while (list >> id) clean.insert(id);
  }
  const std::vector<std::string> as1 = {"a02", "a03", "a05", "a06", "a10", "a13", "a18", "a20"};
  std::vector<Sequence> seqs;
  for (const auto& entry : std::filesystem::directory_iterator(kDir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() < 11 || name.find("_skeleton.txt") == std::string::npos) continue;
    const std::string id = name.substr(0, 11), action = name.substr(0, 3);
    if (!clean.count(id) || std::find(as1.begin(), as1.end(), action) == as1.end()) continue;
    Sequence s;
    if (!read_msr(entry.path(), s)) continue;
    s = resample(s, 16, -1.0, Interpolation::kLinear);
    const Eigen::Vector2d hip = s.X.block(12, 0, 2, 1);  // joint 7, hip centre
    for (Eigen::Index k = 0; k < 20; ++k) s.X.middleRows(2 * k, 2).colwise() -= hip;
    s.label = action;
    seqs.push_back(std::move(s));
  }
  std::sort(seqs.begin(), seqs.end(),
            [](const Sequence& a, const Sequence& b) { return a.label < b.label; });
  ASSERT_GT(seqs.size(), 100u) << "too few readable AS1 sequences";

  LdaModel model;
  for (const auto& s : seqs) model.add(s);
  ASSERT_EQ(model.classes(), 8u);

  // S = S_wc + S_B against the batch scatter of all samples.
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(40, 16);
  for (const auto& s : seqs) m += s.X;
  m /= double(seqs.size());
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(40, 40);
  for (const auto& s : seqs) S += (s.X - m) * (s.X - m).transpose();
  EXPECT_LT((model.total_scatter() - S).norm() / S.norm(), 1e-9);

  // Every 4-subset: the scalar relative trace against S_B(P) and S_p(P) formed from the samples.
  const ClassScalars sc = ClassScalars::from_model(model);
  const auto ranking = rank_subsets(sc, 4);
  ASSERT_EQ(ranking.size(), 70u);
  for (const SubsetScore& r : ranking) {
    std::vector<const Sequence*> in;
    for (const auto& s : seqs)
      if (r.mask & (std::uint64_t(1) << *model.index_of(s.label))) in.push_back(&s);
    Eigen::MatrixXd mP = Eigen::MatrixXd::Zero(40, 16);
    for (const auto* s : in) mP += s->X;
    mP /= double(in.size());
    double total = 0;
    for (const auto* s : in) total += (s->X - mP).squaredNorm();
    double between = 0;
    for (std::size_t i : r.members()) {
      const auto& c = model.class_statistics(i);
      between += double(c.n) * (c.mean - mP).squaredNorm();
    }
    EXPECT_NEAR(r.relative_trace, between / total, 1e-9 * between / total);
  }
  std::printf(
      "[ synth ] MSR Action3D AS1, %zu sequences: most dissimilar 4 = %s (J = %.4f), "
      "least = %s (J = %.4f)\n",
      seqs.size(), subset_name(sc, ranking.front().mask).c_str(), ranking.front().relative_trace,
      subset_name(sc, ranking.back().mask).c_str(), ranking.back().relative_trace);
}
