// `mimic reproduce --quick`, run as a user would: files, CSVs, PNGs, report.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "run_test_util.hpp"

namespace fs = std::filesystem;
using mimic_run_test::mimic;
using mimic_run_test::slurp;

namespace {

// Rows of a CSV: header first; every data field after the first (or the label columns) numeric.
std::vector<std::vector<std::string>> csv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& line : mimic_run_test::lines(slurp(p))) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    rows.push_back(f);
  }
  return rows;
}

bool numeric(const std::string& s) {
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

bool is_png(const fs::path& p) {
  const std::string b = slurp(p);
  return b.size() > 100 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

// The Figure 4 claims recomputed here from the JSON's own rows (x = 1..7: strictly below; x >= 8:
// the largest on-line / off-line ratio, errors floored at 1e-9 of the trace), to be compared
// with what the command decided.
struct Recomputed {
  int online_better = 0, offline_better = 0, small = 0;
  double nonincremental_ratio = 0, incremental_ratio = 0;
};

Recomputed recompute(const nlohmann::json& j, const std::string& update) {
  Recomputed r;
  const double floor = 1e-9 * j["trace"].get<double>();
  auto below = [&](double a, double b) { return a < b - 1e-9 * std::max(b, floor); };
  for (const auto& row : j["figure4"]) {
    const auto& on = row[update];
    const double ni = on["nonincremental_online"], inc = on["incremental_online"];
    const double nio = row["nonincremental_offline"], inco = row["incremental_offline"];
    if (row["k"].get<int>() >= 8) {
      r.nonincremental_ratio =
          std::max(r.nonincremental_ratio, std::max(ni, floor) / std::max(nio, floor));
      r.incremental_ratio =
          std::max(r.incremental_ratio, std::max(inc, floor) / std::max(inco, floor));
    } else {
      ++r.small;
      r.online_better += below(inc, ni);
      r.offline_better += below(inco, nio);
    }
  }
  return r;
}

void expect_claims_follow_the_rows(const nlohmann::json& j) {
  for (const std::string u : {"reconstructed", "exact"}) {
    SCOPED_TRACE(u);
    const Recomputed r = recompute(j, u);
    const auto& c = j["claims_by_update"][u];
    EXPECT_EQ(c["small_k_values"].get<int>(), r.small);
    EXPECT_EQ(c["online_better_at"].get<int>(), r.online_better);
    EXPECT_EQ(c["offline_better_at"].get<int>(), r.offline_better);
    EXPECT_EQ(c["incremental_better_small_k"].get<bool>(),
              r.small > 0 && r.online_better == r.small && r.offline_better == r.small);
    if (r.nonincremental_ratio > 0) {
      EXPECT_NEAR(c["nonincremental_max_ratio"].get<double>(), r.nonincremental_ratio, 1e-9);
      EXPECT_NEAR(c["incremental_max_ratio"].get<double>(), r.incremental_ratio, 1e-9);
      const double close = j["reading"]["close"];
      EXPECT_EQ(c["online_close_to_offline"].get<bool>(),
                r.nonincremental_ratio <= 1 + close && r.incremental_ratio <= 1 + close);
    }
  }
}

}  // namespace

TEST(ReproduceCli, QuickHumanoidRunWritesEverything) {
  if (std::system("gnuplot --version >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "gnuplot not installed (install gnuplot-nox)";
  const fs::path dir = mimic_run_test::temp_dir("reproduce-quick");
  const auto r = mimic({"reproduce", "--quick", "-o", "out", "--json", "r.json"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path out = dir / "out";
  for (const char* f : {"fig4.csv", "fig5.csv", "fig5-confusion.csv", "fig7.csv", "fig7-motion.csv",
                        "fig4.gp", "fig4-exact.gp", "fig5.gp", "fig7.gp", "report.md"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  for (const char* f : {"fig4.png", "fig4-exact.png", "fig5.png", "fig7.png"})
    EXPECT_TRUE(is_png(out / f)) << f;

  const auto f4 = csv(out / "fig4.csv");
  ASSERT_EQ(f4.size(), 9u);  // header + k = 1..8
  ASSERT_EQ(f4[0].size(), 13u);
  EXPECT_EQ(f4[0][2], "paper_nonincremental_online");
  EXPECT_EQ(f4[0][6], "exact_nonincremental_online");
  EXPECT_EQ(f4[0][9], "nonincremental_offline");
  for (std::size_t i = 1; i < f4.size(); ++i) {
    ASSERT_EQ(f4[i].size(), 13u);
    EXPECT_EQ(f4[i][0], std::to_string(i));
    for (const auto& x : f4[i]) EXPECT_TRUE(numeric(x)) << x;
    // The batch optimum (column 9) is never above an on-line method with the same k.
    EXPECT_LE(std::stod(f4[i][9]), std::stod(f4[i][2]) * (1 + 1e-9));
    EXPECT_LE(std::stod(f4[i][9]), std::stod(f4[i][6]) * (1 + 1e-9));
    // x is the start: the incremental methods reach at least x.
    EXPECT_GE(std::stoi(f4[i][4]), int(i));
    EXPECT_GE(std::stoi(f4[i][11]), int(i));
  }
  const auto f5 = csv(out / "fig5.csv");
  ASSERT_EQ(f5.size(), 6u);  // five combinations
  EXPECT_EQ(f5[2][0], "M2+M5");
  for (std::size_t i = 1; i < f5.size(); ++i)
    for (std::size_t j = 1; j < f5[i].size() - 1; ++j) EXPECT_TRUE(numeric(f5[i][j]));
  const auto f7 = csv(out / "fig7.csv");
  ASSERT_EQ(f7.size(), 16u);  // 15 choices of 4 of 6
  EXPECT_EQ(f7[1][5], "1");
  for (std::size_t i = 2; i < f7.size(); ++i) {
    EXPECT_EQ(f7[i][5], "0");
    EXPECT_GE(std::stod(f7[i - 1][4]), std::stod(f7[i][4]));
    // J recomputed from the raw sequences agrees.
    EXPECT_NEAR(std::stod(f7[i][6]), std::stod(f7[i][4]), 1e-7);
  }

  const std::string md = slurp(out / "report.md");
  for (const char* claim :
       {"on-line close to off-line for k = 8..d", "incremental better for small k",
        "the largest relative trace for the most dissimilar behaviours", "![Figure 4](fig4.png)",
        "![Figure 4, exact scatter](fig4-exact.png)", "![Figure 5](fig5.png)",
        "![Figure 7](fig7.png)", "Quick setting", "Confusion", "Sensitivity to the within-class",
        "the starting dimension"})
    EXPECT_NE(md.find(claim), std::string::npos) << claim;
  std::ifstream in(dir / "r.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["reading"]["fig4_axis"], "start");
  EXPECT_EQ(j["reading"]["online_update"], "reconstructed");
  EXPECT_EQ(j["reading"]["start"], "offline");
  EXPECT_DOUBLE_EQ(j["reading"]["threshold"].get<double>(), 0.01);
  EXPECT_TRUE(j["claims"]["incremental_better_small_k"].is_boolean());
  EXPECT_TRUE(j["claims_by_update"]["exact"]["incremental_better_small_k"].is_boolean());
  EXPECT_TRUE(j["claims"]["chosen_is_most_dissimilar_by_eq12"].get<bool>());
  EXPECT_EQ(j["figure5_confusion"].size(), 5u);
  expect_claims_follow_the_rows(j);
}

// #16's "done when": on the humanoid data under the default reading (x = the starting dimension,
// the paper's on-line update, the off-line start, threshold 0.01) the paper's Figure 4 claim
// holds: incremental below non-incremental at every x = 1..7, for the on-line pair and for the
// off-line pair, and the JSON says under which reading and on-line update. The full default run
// (30 + 120 sequences, x = 1..22; about 2.5 s of CPU), not the quick setting (too few sequences
// for growth to reach 8: 6 of 7 there).
TEST(ReproduceCli, DefaultHumanoidRunHoldsThePapersFigure4Claim) {
  if (std::system("gnuplot --version >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "gnuplot not installed (install gnuplot-nox)";
  const fs::path dir = mimic_run_test::temp_dir("reproduce-default");
  const auto r = mimic({"reproduce", "-q", "-o", "out", "--json", "r.json"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(dir / "r.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["reading"]["fig4_axis"], "start");
  EXPECT_EQ(j["reading"]["online_update"], "reconstructed");
  EXPECT_EQ(j["claims"]["online_update"], "reconstructed");
  EXPECT_EQ(j["reading"]["start"], "offline");
  EXPECT_EQ(j["initial"].get<int>(), 30);
  EXPECT_EQ(j["online"].get<int>(), 120);
  ASSERT_EQ(j["figure4"].size(), 22u);
  EXPECT_TRUE(j["claims"]["incremental_better_small_k"].get<bool>());
  EXPECT_EQ(j["claims"]["online_better_at"].get<int>(), 7);
  EXPECT_EQ(j["claims"]["offline_better_at"].get<int>(), 7);
  EXPECT_TRUE(j["claims_by_update"]["exact"]["incremental_better_small_k"].get<bool>());
  // Started at x = 1 the incremental methods grow to where the paper's curves meet (8).
  EXPECT_GE(j["figure4"][0]["reconstructed"]["incremental_online_k"].get<int>(), 8);
  EXPECT_GE(j["figure4"][0]["incremental_offline_k"].get<int>(), 8);
  expect_claims_follow_the_rows(j);
  EXPECT_NE(slurp(dir / "out/report.md")
                .find("| incremental better for small k | error below "
                      "the non-incremental method's at 7 of 7 x in "
                      "1..7 on-line, 7 of 7 off-line | yes |"),
            std::string::npos);
}

// The cap reading and the other settings are recorded; the incremental methods then never pass x.
TEST(ReproduceCli, CapReadingAndSettingsAreRecorded) {
  if (std::system("gnuplot --version >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "gnuplot not installed (install gnuplot-nox)";
  const fs::path dir = mimic_run_test::temp_dir("reproduce-cap");
  const auto r =
      mimic({"reproduce", "--quick", "--fig4-axis", "cap", "--threshold", "0.05", "--online-update",
             "exact", "--start", "online", "-q", "-o", "out", "--json", "r.json"},
            dir);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(dir / "r.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["reading"]["fig4_axis"], "cap");
  EXPECT_EQ(j["reading"]["online_update"], "exact");
  EXPECT_EQ(j["reading"]["start"], "online");
  EXPECT_EQ(j["claims"]["online_update"], "exact");
  for (const auto& row : j["figure4"]) {
    EXPECT_LE(row["exact"]["incremental_online_k"].get<int>(), row["k"].get<int>());
    EXPECT_LE(row["incremental_offline_k"].get<int>(), row["k"].get<int>());
  }
  // Capped at x, the incremental off-line method is batch PCA with at most x eigen behaviours:
  // never below the non-incremental off-line one (batch PCA with x), so the claim cannot hold.
  EXPECT_EQ(j["claims"]["offline_better_at"].get<int>(), 0);
  EXPECT_FALSE(j["claims"]["incremental_better_small_k"].get<bool>());
  expect_claims_follow_the_rows(j);
  EXPECT_NE(slurp(dir / "out/report.md").find("a cap"), std::string::npos);
  const auto bad = mimic({"reproduce", "--quick", "--threshold", "2", "-o", "out"}, dir);
  EXPECT_EQ(bad.code, 2);
}

TEST(ReproduceCli, BadDataIsAUsageError) {
  const fs::path dir = mimic_run_test::temp_dir("reproduce-bad");
  const auto r = mimic({"reproduce", "--data", "mocap", "-o", "out"}, dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("mocap"), std::string::npos) << r.err;
}

TEST(ReproduceCli, MissingMsrFolderIsNamed) {
  const fs::path dir = mimic_run_test::temp_dir("reproduce-nomsr");
  const auto r =
      mimic({"reproduce", "--data", "msr-action3d", "--msr-dir", "nowhere", "-o", "out"}, dir);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("nowhere"), std::string::npos) << r.err;
}

TEST(ReproduceCli, QuickMsrRun) {
  const fs::path msr = fs::path(MIMIC_SHARED_DIR) / "data/msr-action3d-2d";
  if (!fs::exists(msr / "README.txt"))
    GTEST_SKIP() << "MSR Action3D 2D data not found at " << msr.string();
  if (std::system("gnuplot --version >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "gnuplot not installed (install gnuplot-nox)";
  const fs::path dir = mimic_run_test::temp_dir("reproduce-msr");
  const auto r = mimic(
      {"reproduce", "--data", "msr-action3d", "--msr-dir", msr.string(), "--quick", "-o", "out"},
      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(is_png(dir / "out/fig4.png"));
  EXPECT_TRUE(is_png(dir / "out/fig7.png"));
  EXPECT_FALSE(fs::exists(dir / "out/fig5.csv"));
  EXPECT_EQ(csv(dir / "out/fig7.csv").size(), 71u);  // 4 of AS1's 8 actions
  EXPECT_NE(slurp(dir / "out/report.md").find("Not applicable"), std::string::npos);
}
