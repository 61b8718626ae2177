// `mimic model show` and `mimic model merge`, run as a user would.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "base/atomic_file.hpp"
#include "base/read_file.hpp"
#include "core/ipca.hpp"
#include "run_test_util.hpp"

namespace fs = std::filesystem;

namespace {

using CliRun = mimic_run_test::Result;

fs::path temp_dir(const std::string& name) { return mimic_run_test::temp_dir("model-cli-" + name); }

// Runs the built mimic in `dir` (its working directory), stdout and stderr captured.
CliRun run(const std::vector<std::string>& args, const fs::path& dir) {
  return mimic_run_test::mimic(args, dir);
}

mimic::Sequence sequence(std::mt19937_64& rng, int cls) {
  std::normal_distribution<double> n01;
  mimic::Sequence s;
  s.X = Eigen::MatrixXd::Constant(6, 8, 200.0);
  for (int i = 0; i < s.X.size(); ++i) s.X.data()[i] += 3.0 * n01(rng) + 10.0 * cls * (i % 5);
  s.label = "M" + std::to_string(cls + 1);
  return s;
}

mimic::Config config() {
  mimic::Config c;
  c.k = 3;
  c.method = mimic::Method::incremental_online;
  c.criterion = mimic::Criterion::sample;
  c.sample_threshold = {0.3, true};
  return c;
}

}  // namespace

TEST(ModelCli, ShowPrintsWhatTheModelHolds) {
  const fs::path dir = temp_dir("show");
  std::mt19937_64 rng(1);
  mimic::IncrementalPca m(config());
  m.set_layout(mimic::Layout({"head", "lhand", "rhand"}, 2));
  for (int i = 0; i < 40; ++i) m.update(sequence(rng, i % 2));
  const std::string file = (dir / "m.mimic").string();
  m.save(file);
  const CliRun r = run({"model", "show", file, "--json", (dir / "m.json").string()}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("format version 2, records PCA v2 WARP v1)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("prepared    not recorded"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("spatial: sample 6 x 8 (8 frames), scatter 6 x 6"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("incremental-online"), std::string::npos);
  EXPECT_NE(r.out.find("head,lhand,rhand (2D)"), std::string::npos);
  EXPECT_NE(r.out.find("learned     40 sequences"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("    M1  n 20"), std::string::npos) << r.out;
  const auto j =
      nlohmann::json::parse(mimic::read_file((dir / "m.json").string(), {"a JSON file", 1u << 26}));
  EXPECT_EQ(j["updates"].get<int>(), 40);
  EXPECT_EQ(j["k"].get<int>(), m.k());
  EXPECT_EQ(j["growth"].size(), m.growth_history().size());
  EXPECT_EQ(j["eigenvalues"].size(), 6u);
  EXPECT_EQ(j["classes"].size(), 2u);
  fs::remove_all(dir);
}

TEST(ModelCli, MergeWritesTheExactMerge) {
  const fs::path dir = temp_dir("merge");
  std::mt19937_64 rng(2);
  mimic::Config c = config();
  c.method = mimic::Method::nonincremental_online;
  mimic::IncrementalPca a(c), b(c), one(c);
  for (int i = 0; i < 50; ++i) {
    const auto s = sequence(rng, i % 3);
    (i < 20 ? a : b).update(s);
    one.update(s);
  }
  a.save((dir / "a.mimic").string());
  b.save((dir / "b.mimic").string());
  const std::string out = (dir / "c.mimic").string();
  const CliRun r = run(
      {"model", "merge", (dir / "a.mimic").string(), (dir / "b.mimic").string(), "-o", out}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("50 sequences"), std::string::npos) << r.out;
  mimic::IncrementalPca m = mimic::IncrementalPca::load(out);
  EXPECT_EQ(m.samples(), 50.0);
  EXPECT_LE((m.scatter() - one.scatter()).norm(), 1e-12 * one.scatter().norm());
  EXPECT_LE((m.mean() - one.mean()).norm(), 1e-13 * one.mean().norm());
  fs::remove_all(dir);
}

TEST(ModelCli, RefusesDamagedAndIncompatibleModels) {
  const fs::path dir = temp_dir("bad");
  std::mt19937_64 rng(3);
  mimic::IncrementalPca m(config());
  for (int i = 0; i < 10; ++i) m.update(sequence(rng, 0));
  const std::string file = (dir / "m.mimic").string();
  m.save(file);
  std::string bytes = mimic::read_file(file, mimic::kModelFileKind);
  bytes[bytes.size() / 3] ^= 1;
  mimic::write_file_atomically((dir / "bad.mimic").string(), bytes);
  CliRun r = run({"model", "show", (dir / "bad.mimic").string()}, dir);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("mimic: error: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bad.mimic: integrity check failed"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
  mimic::write_file_atomically((dir / "cut.mimic").string(), bytes.substr(0, 40));
  r = run({"model", "show", (dir / "cut.mimic").string()}, dir);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;

  mimic::Config other = config();
  other.space = mimic::SampleSpace::kSpatiotemporal;
  mimic::IncrementalPca st(other);
  for (int i = 0; i < 10; ++i) st.update(sequence(rng, 0));
  st.save((dir / "st.mimic").string());
  r = run({"model", "merge", file, (dir / "st.mimic").string(), "-o", (dir / "out.mimic").string()},
          dir);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("sample spaces differ"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.mimic"));

  r = run({"model", "merge", file}, dir);
  EXPECT_NE(r.code, 0);  // a usage error (CLI11's code, as main.cpp returns it), not a failure
  EXPECT_NE(r.code, 1);
  EXPECT_NE(r.err.find("required"), std::string::npos) << r.err;
  r = run({"model", "show", (dir / "missing.mimic").string()}, dir);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.mimic"), std::string::npos) << r.err;
  r = run({"model", "show", "--help"}, dir);
  EXPECT_EQ(r.code, 0);
  fs::remove_all(dir);
}

// Files written by mimic 0.1 (tests/core/data/mimic-0.1/README.md has what that version printed),
// and LDA states, which `model show` reads too.
TEST(ModelCli, ShowsFilesOfMimic01AndLdaStates) {
  const std::string dir = std::string(MIMIC_SOURCE_DIR) + "/tests/core/data/mimic-0.1";
  const std::string cmd = std::string(MIMIC_CLI) + " model show ";
  auto run = [](const std::string& c) {
    FILE* p = popen((c + " 2>&1").c_str(), "r");
    std::string out;
    char buf[4096];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
    return std::make_pair(pclose(p), out);
  };
  auto [st, out] = run(cmd + dir + "/model.mimic");
  EXPECT_EQ(st, 0) << out;
  EXPECT_NE(out.find("spatial: sample 6 x 4 (4 frames), scatter 6 x 6"), std::string::npos) << out;
  EXPECT_NE(out.find("learned     12 sequences"), std::string::npos) << out;
  EXPECT_NE(out.find("eigenvalues 1591.36 945.817 34.6882"), std::string::npos) << out;
  EXPECT_NE(out.find("    M1  n 6  trace 23.8  stored 2"), std::string::npos) << out;
  std::tie(st, out) = run(cmd + dir + "/model.lda");
  EXPECT_EQ(st, 0) << out;
  EXPECT_NE(out.find("LDA state " + dir + "/model.lda (674 bytes)"), std::string::npos) << out;
  EXPECT_NE(out.find("spatial: sample 6 x 4, scatter traces only"), std::string::npos) << out;
  EXPECT_NE(out.find("learned     12 sequences"), std::string::npos) << out;
  EXPECT_NE(out.find("    M1  n 6  trace 23.8"), std::string::npos) << out;
  EXPECT_NE(out.find("    M2  n 6  trace 23.7999"), std::string::npos) << out;
}
