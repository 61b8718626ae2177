// mimic reproduce [--data humanoid|msr-action3d] -o DIR: the paper's Figures 4, 5 and 7 as CSV,
// gnuplot PNGs (script kept in DIR) and a Markdown report with a claims table (docs/reproduce.md).
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/humanoid.hpp"
#include "core/reproduce.hpp"
#include "pipelines/cli/command.hpp"

namespace mimic::cli {

namespace {

namespace fs = std::filesystem;
using namespace mimic::reproduce;

struct Options {
  std::string data = "humanoid";
  std::string msr_dir;
  int repetitions = 0;  // on-line sequences per behaviour (humanoid) / 0 = default
  std::uint64_t seed = 1;
  bool quick = false;
  std::string axis = "start";
  double threshold = Fig4Options{}.threshold;
  int incremental_start = 1;
  std::string online_update = "reconstructed";
  std::string start = "offline";
  double close = 0.10;
  bool quiet = false;
  std::string out, json;
};

std::string num(double v, int precision = 6) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

bool gnuplot_available() { return std::system("gnuplot --version >/dev/null 2>&1") == 0; }

std::string terminal() {
  const int rc = std::system("gnuplot -e \"set terminal\" 2>&1 | grep -q pngcairo");
  return rc == 0 ? "pngcairo size 800,520 font 'sans,10'" : "png size 800,520";
}

void run_gnuplot(const fs::path& script) {
  const std::string cmd = "gnuplot " + shell_quote(script.string()) + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw Error("cannot run gnuplot for " + script.string());
  std::string msg;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p)) msg += buf;
  const int st = pclose(p);
  if (st != 0 || (!msg.empty() && msg.find("rror") != std::string::npos))
    throw Error("gnuplot failed on " + script.string() + ": " + msg.substr(0, msg.find('\n')));
}

std::string default_msr_dir() {
  if (const char* e = std::getenv("MIMIC_MSR_DIR")) return e;
  return "../shared/data/msr-action3d-2d";
}

std::string yes_no(bool b) { return b ? "yes" : "no"; }

const char* update_title(OnlineUpdate u) {
  return u == OnlineUpdate::reconstructed ? "the paper's on-line update (from reconstructions)"
                                          : "the exact scatter";
}

// The gnuplot script of Figure 4 for one on-line update: columns of fig4.csv for New Training,
// Non-incremental and Incremental On-line (the off-line ones are columns 10 and 11).
std::string fig4_script(const std::string& term, const std::string& png, const std::string& title,
                        const std::string& xlabel, int nt, int ni, int inc, double trace, int k0,
                        int k1) {
  std::ostringstream g;
  g << "# Figure 4: written by mimic reproduce; run `gnuplot " << png.substr(0, png.size() - 4)
    << ".gp` in this folder\n"
    << "set terminal " << term << "\nset termoption noenhanced\nset output '" << png << "'\n"
    << "set datafile separator ','\nset title \"" << title << "\"\n"
    << "set xlabel \"" << xlabel << "\"\n"
    << "set ylabel 'total reconstruction error (log scale; below 1e-6 of the trace not shown)'\n"
    << "set logscale y\nset yrange [" << num(trace * 1e-6, 6) << ":*]\n"
    << "set key top right box opaque\nset grid\nset xrange [" << k0 - 0.5 << ":" << k1 + 0.5
    << "]\nset xtics " << (k1 - k0 > 25 ? 5 : 1) << "\nset mxtics " << (k1 - k0 > 25 ? 5 : 1)
    << "\n"
    << "floor = " << num(trace * 1e-6, 6) << "\n"
    << "plot 'fig4.csv' every ::1 using 1:($" << nt << ">=floor?$" << nt
    << ":NaN) with linespoints lw 2 pt 4 lc rgb '#7f7f7f' title 'New Training', \\\n"
    << "  '' every ::1 using 1:($" << ni << ">=floor?$" << ni
    << ":NaN) with linespoints lw 2 pt 6 lc rgb '#1f77b4' title 'Non-incremental On-line', \\\n"
    << "  '' every ::1 using 1:($" << inc << ">=floor?$" << inc
    << ":NaN) with linespoints lw 2 pt 7 lc rgb '#d62728' title 'Incremental On-line', \\\n"
    << "  '' every ::1 using 1:($10>=floor?$10:NaN) with linespoints lw 2 dt 2 pt 8 lc rgb "
       "'#2ca02c' title 'Non-incremental Off-line', \\\n"
    << "  '' every ::1 using 1:($11>=floor?$11:NaN) with linespoints lw 2 dt 2 pt 9 lc rgb "
       "'#ff7f0e' title 'Incremental Off-line'\n";
  return g.str();
}

nlohmann::json claims_json(const Fig4Claims& c) {
  return {{"online_close_to_offline", c.close},
          {"nonincremental_close", c.nonincremental_close},
          {"incremental_close", c.incremental_close},
          {"nonincremental_max_ratio", c.nonincremental_ratio},
          {"nonincremental_max_ratio_k", c.nonincremental_ratio_k},
          {"incremental_max_ratio", c.incremental_ratio},
          {"incremental_max_ratio_k", c.incremental_ratio_k},
          {"incremental_better_small_k", c.better_small},
          {"incremental_better_small_k_online", c.online_small},
          {"incremental_better_small_k_offline", c.offline_small},
          {"small_k_values", c.small},
          {"online_better_at", c.online_better},
          {"offline_better_at", c.offline_better}};
}

void run(const Options& o) {
  if (o.data != "humanoid" && o.data != "msr-action3d")
    throw Error("--data: unknown value '" + o.data + "' (expected humanoid or msr-action3d)");
  const bool humanoid = o.data == "humanoid";
  const OnlineUpdate claims_update = parse_online_update(o.online_update, "--online-update");
  if (o.start != "offline" && o.start != "online")
    throw Error("--start: unknown value '" + o.start + "' (expected offline or online)");
  if (!(o.threshold >= 0) || !std::isfinite(o.threshold))
    throw Error("--threshold must be a finite number >= 0");
  if (!(o.close >= 0) || !std::isfinite(o.close))
    throw Error("--close must be a finite number >= 0");
  if (!gnuplot_available())
    throw Error("gnuplot not found: install gnuplot-nox (apt-get install gnuplot-nox)");
  fs::create_directories(o.out);
  const fs::path dir(o.out);

  // Data.
  Dataset data, motion;
  std::size_t dropped = 0;
  std::vector<Sequence> actual;
  const std::vector<std::string> combos = {"M1+M4", "M2+M5", "M3+M6", "M1+M5", "M2+M4"};
  int perf_reps = 0;
  HumanoidOptions ho;
  if (humanoid) {
    ho.seed = o.seed;
    ho.online_per_class = o.repetitions > 0 ? o.repetitions : (o.quick ? 2 : 20);
    data = humanoid_dataset(ho);
    perf_reps = o.quick ? 2 : 10;
    actual = humanoid_performances(combos, perf_reps, ho.frames, ho.variation, o.seed * 31 + 5);
    // Figure 7's sensitivity to the within-class noise model: the same performer and seed, its
    // variation applied to the motion only.
    HumanoidOptions hm = ho;
    hm.variation_model = humanoid::VariationModel::motion;
    motion = humanoid_dataset(hm);
  } else {
    MsrOptions mo;
    mo.dir = o.msr_dir.empty() ? default_msr_dir() : o.msr_dir;
    if (!fs::exists(mo.dir))
      throw Error("--msr-dir " + mo.dir + ": no such folder (MSR Action3D 2D skeletons)");
    if (o.quick) mo.max_per_action = 6;
    if (o.repetitions > 0) mo.max_per_action = o.repetitions;
    data = msr_dataset(mo, &dropped);
  }
  const int d = int(data.dimension());

  // Figure 4.
  Fig4Options fo;
  if (o.quick && d > 8) fo.k_max = 8;
  fo.axis = parse_fig4_axis(o.axis);
  fo.threshold = o.threshold;
  fo.incremental_start = o.incremental_start;
  fo.offline_start = o.start == "offline";
  const std::size_t fig4_total = std::size_t(fo.k_max > 0 ? fo.k_max : d) * 8;
  Fig4 f4;
  {
    Progress prog("figure 4: models", fig4_total);
    f4 = figure4(data, fo, [&](std::size_t done, std::size_t) {
      if (!o.quiet) prog.update(done);
    });
    prog.finish();
  }
  const Fig4Claims claims = figure4_claims(f4, claims_update, o.close);
  const Fig4Claims claims_paper = figure4_claims(f4, OnlineUpdate::reconstructed, o.close);
  const Fig4Claims claims_exact = figure4_claims(f4, OnlineUpdate::exact, o.close);
  {
    std::ostringstream c;
    c << "k,paper_new_training,paper_nonincremental_online,paper_incremental_online,"
         "paper_incremental_online_k,exact_new_training,exact_nonincremental_online,"
         "exact_incremental_online,exact_incremental_online_k,nonincremental_offline,"
         "incremental_offline,incremental_offline_k,optimal\n";
    for (const auto& r : f4.rows) {
      c << r.k;
      for (const Fig4Online* on : {&r.paper, &r.exact})
        c << ',' << num(on->new_training, 10) << ',' << num(on->nonincremental, 10) << ','
          << num(on->incremental, 10) << ',' << on->incremental_k;
      c << ',' << num(r.nonincremental_offline, 10) << ',' << num(r.incremental_offline, 10) << ','
        << r.incremental_offline_k << ',' << num(r.optimal, 10) << '\n';
    }
    write_file_atomically((dir / "fig4.csv").string(), c.str());
  }

  // Figure 5.
  std::vector<Fig5Row> f5;
  Fig5Confusion conf;
  if (humanoid) {
    f5 = figure5(data, actual);
    conf = figure5_confusion(data, actual);
    std::ostringstream c;
    c << "combination,performances,accuracy,accuracy_min,accuracy_max,displacement_accuracy,"
         "nearest_actual\n";
    for (std::size_t i = 0; i < f5.size(); ++i) {
      const auto& r = f5[i];
      c << r.combination << ',' << r.performances << ',' << fixed(r.accuracy, 8) << ','
        << fixed(r.accuracy_min, 8) << ',' << fixed(r.accuracy_max, 8) << ','
        << fixed(r.displacement_accuracy, 8) << ',' << conf.combinations[conf.nearest[i]] << '\n';
    }
    write_file_atomically((dir / "fig5.csv").string(), c.str());
    std::ostringstream cc;
    cc << "synthesised";
    for (const auto& a : conf.combinations) cc << ",rms_" << a;
    for (const auto& a : conf.combinations) cc << ",nearest_of_" << a;
    cc << '\n';
    for (Eigen::Index i = 0; i < conf.rms.rows(); ++i) {
      cc << conf.combinations[std::size_t(i)];
      for (Eigen::Index j = 0; j < conf.rms.cols(); ++j) cc << ',' << fixed(conf.rms(i, j), 4);
      for (Eigen::Index j = 0; j < conf.counts.rows(); ++j) cc << ',' << conf.counts(j, i);
      cc << '\n';
    }
    write_file_atomically((dir / "fig5-confusion.csv").string(), cc.str());
  }

  // Figure 7.
  const std::size_t p = 4;
  const Fig7 f7 = figure7(data, p);
  std::vector<std::uint64_t> masks;
  for (const auto& s : f7.ranking) masks.push_back(s.mask);
  const std::vector<double> direct = relative_traces_direct(data, f7.scalars.labels, masks);
  double direct_gap = 0;
  std::size_t direct_best = 0;
  for (std::size_t i = 0; i < direct.size(); ++i) {
    direct_gap = std::max(direct_gap, std::abs(direct[i] - f7.ranking[i].relative_trace));
    if (direct[i] > direct[direct_best]) direct_best = i;
  }
  // The chosen subset is the most dissimilar by eq. (12) when J computed from the raw sequences
  // is largest for it (beyond rounding).
  const bool claim3 = direct_best == 0 || direct[direct_best] - direct[0] <= 1e-12;
  const std::string paper = "M1-M2-M4-M5";
  std::uint64_t paper_mask = 0;
  if (humanoid)
    for (std::size_t i = 0; i < f7.scalars.labels.size(); ++i)
      if (paper.find(f7.scalars.labels[i]) != std::string::npos) paper_mask |= 1ull << i;
  auto rank_of = [&](const std::vector<SubsetScore>& r, std::uint64_t mask) {
    for (std::size_t i = 0; i < r.size(); ++i)
      if (r[i].mask == mask) return i + 1;
    return std::size_t(0);
  };
  {
    std::ostringstream c;
    c << "rank,subset,between_trace,total_trace,relative_trace,chosen,relative_trace_direct,"
         "determinant,determinant_rank,paper\n";
    for (std::size_t i = 0; i < f7.ranking.size(); ++i) {
      const auto& s = f7.ranking[i];
      const std::size_t dr = rank_of(f7.determinant, s.mask);
      c << i + 1 << ',' << subset_name(f7.scalars, s.mask) << ',' << num(s.between_trace, 10) << ','
        << num(s.total_trace, 10) << ',' << fixed(s.relative_trace, 8) << ',' << (i == 0 ? 1 : 0)
        << ',' << fixed(direct[i], 8) << ',' << num(f7.determinant[dr - 1].determinant, 8) << ','
        << dr << ',' << (s.mask == paper_mask ? 1 : 0) << '\n';
    }
    write_file_atomically((dir / "fig7.csv").string(), c.str());
  }
  const std::string chosen = subset_name(f7.scalars, f7.ranking.front().mask);
  const std::string det_chosen = subset_name(f7.scalars, f7.determinant.front().mask);
  std::size_t spread_best = 0;
  for (std::size_t i = 1; i < f7.ranking.size(); ++i)
    if (f7.ranking[i].between_trace > f7.ranking[spread_best].between_trace) spread_best = i;
  const std::string spread_name = subset_name(f7.scalars, f7.ranking[spread_best].mask);
  Fig7 f7m, f7s;
  std::string motion_chosen;
  if (humanoid) {
    f7m = figure7(motion, p);
    f7s = figure7_motion_scaled(data, p);
    motion_chosen = subset_name(f7m.scalars, f7m.ranking.front().mask);
    std::ostringstream c;
    c << "rank,subset,between_trace,total_trace,relative_trace,determinant_rank\n";
    for (std::size_t i = 0; i < f7m.ranking.size(); ++i) {
      const auto& s = f7m.ranking[i];
      c << i + 1 << ',' << subset_name(f7m.scalars, s.mask) << ',' << num(s.between_trace, 10)
        << ',' << num(s.total_trace, 10) << ',' << fixed(s.relative_trace, 8) << ','
        << rank_of(f7m.determinant, s.mask) << '\n';
    }
    write_file_atomically((dir / "fig7-motion.csv").string(), c.str());
  }

  // Plots.
  const std::string term = terminal();
  const std::string axis_label =
      fo.axis == Fig4Axis::start
          ? "number of input eigenvalues x (incremental methods start at k = x and grow)"
          : "eigenspace dimension x (incremental methods start at k = " +
                std::to_string(fo.incremental_start) + " and grow up to x)";
  const int k0 = f4.rows.front().k, k1 = f4.rows.back().k;
  const std::string what =
      data.name + ", d = " + std::to_string(d) + ", n = " + std::to_string(f4.samples);
  write_file_atomically(
      (dir / "fig4.gp").string(),
      fig4_script(term, "fig4.png",
                  "Figure 4: total reconstruction error, the paper's on-line update (" + what + ")",
                  axis_label, 2, 3, 4, f4.trace, k0, k1));
  write_file_atomically(
      (dir / "fig4-exact.gp").string(),
      fig4_script(term, "fig4-exact.png",
                  "Figure 4: total reconstruction error, on-line methods on the exact scatter (" +
                      what + ")",
                  axis_label, 6, 7, 8, f4.trace, k0, k1));
  if (humanoid) {
    std::ostringstream g;
    g << "# Figure 5: written by mimic reproduce; run `gnuplot fig5.gp` in this folder\n"
      << "set terminal " << term << "\nset termoption noenhanced\nset output 'fig5.png'\n"
      << "set datafile separator ','\n"
      << "set title 'Figure 5: synthesis accuracy of combinations (humanoid)'\n"
      << "set style data histogram\nset style histogram clustered gap 1\n"
      << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset yrange [0:1.15]\n"
      << "set ytics 0,0.2,1\nset ylabel 'accuracy'\nset key top center horizontal\n"
      << "set grid ytics\n"
      << "plot 'fig5.csv' every ::1 using 3:xtic(1) lc rgb '#1f77b4' title "
         "'1 - ||A-S||/||A|| (paper)', \\\n"
      << "  '' every ::1 using 6 lc rgb '#ff7f0e' title 'on displacements from rest'\n";
    write_file_atomically((dir / "fig5.gp").string(), g.str());
  }
  {
    // Horizontal bars, best at the top, so that long subset names stay readable; J from 0, so
    // that bar lengths compare as the values do, and each bar's value written at its end (the
    // differences are small: the numbers, not the lengths, tell them apart). The chosen subset
    // and the paper's are named beside their values, not told by colour alone (Okabe-Ito
    // vermillion and blue on grey, readable with any colour vision).
    std::ostringstream g;
    const std::size_t shown = std::min<std::size_t>(f7.ranking.size(), 20);
    std::size_t longest = 0;
    for (std::size_t i = 0; i < shown; ++i)
      longest = std::max(longest, subset_name(f7.scalars, f7.ranking[i].mask).size());
    const double left = std::min(0.6, 0.04 + 0.0075 * double(longest));
    g << "# Figure 7: written by mimic reproduce; run `gnuplot fig7.gp` in this folder\n"
      << "set terminal " << term << "\nset termoption noenhanced\nset output 'fig7.png'\n"
      << "set datafile separator ','\n"
      << "set title \"Figure 7: relative trace J of " << p << " of " << f7.scalars.classes()
      << " behaviours\\n(" << data.name << (shown < f7.ranking.size() ? ", best 20" : "")
      << "; the chosen subset in vermillion" << (humanoid ? ", the paper's choice in blue" : "")
      << ")\"\n"
      << "set style fill solid 0.85 border -1\nset xrange [0:1.25]\nset yrange [" << shown + 0.5
      << ":0.5]\n"
      << "set xlabel 'relative trace J = tr S_B / tr S_p (eq. 12)'\nset ytics font ',8' nomirror\n"
      << "set xtics 0,0.1,1 nomirror\nunset key\nset grid xtics\nset lmargin at screen "
      << fixed(left, 3) << "\n"
      << "plot 'fig7.csv' every ::1::" << shown
      << " using (0.5*$5):1:(0.5*$5):(0.4):($6==1?0xd55e00:($10==1?0x0072b2:0xbbbbbb)):ytic(2) "
         "with boxxyerror lc rgb variable, \\\n"
      << "  '' every ::1::" << shown
      << " using 5:1:(sprintf(\"%.4f%s\", $5, $6==1?\", chosen\":($10==1?\", the paper's\":\"\"))) "
         "with labels left offset 0.5,0 font ',8'\n";
    write_file_atomically((dir / "fig7.gp").string(), g.str());
  }
  {
    // gnuplot reads the CSVs relative to its working folder: run it from DIR.
    const fs::path cwd = fs::current_path();
    fs::current_path(dir);
    try {
      run_gnuplot("fig4.gp");
      run_gnuplot("fig4-exact.gp");
      if (humanoid) run_gnuplot("fig5.gp");
      run_gnuplot("fig7.gp");
    } catch (...) {
      fs::current_path(cwd);
      throw;
    }
    fs::current_path(cwd);
  }

  // Report.
  const std::string reading =
      std::string("x axis: ") +
      (fo.axis == Fig4Axis::start
           ? "the starting dimension (the paper's \"number of input eigenvalues\"; the "
             "incremental methods start at k = x and grow by criterion 1 up to d)"
           : "a cap (the incremental methods start at k = " + std::to_string(fo.incremental_start) +
                 " and grow up to k = x)") +
      "; criterion 1 relative threshold " + num(fo.threshold) + "; " +
      (fo.offline_start ? "off-line start (batch PCA of the initial labelled set, then on-line)"
                        : "on-line start (the initial set learned on-line too)") +
      "; claims decided under " + update_title(claims_update) + "; \"close\" = within " +
      num(100 * o.close) + "% of the off-line error at each x";
  std::ostringstream md;
  md << "# mimic reproduce: " << data.name << "\n\n"
     << "Data: " << data.name << ", " << data.layout.size() << " markers in 2D (d = " << d << "), "
     << data.classes.size() << " behaviours, " << data.initial.size()
     << " initial labelled sequences + " << data.online.size()
     << " added on-line, q = 16 frames, spatial form.";
  if (!humanoid)
    md << " MSR Action3D 2D skeletons (W. Li, Z. Zhang, Z. Liu, CVPR workshops 2010); " << dropped
       << " sequences dropped by prepare() (missing joints).";
  md << (o.quick ? " **Quick setting** (small data, k up to " + std::to_string(f4.rows.back().k) +
                       "): not the full run."
                 : "")
     << "\n\nReading: " << reading << ".\n\n"
     << "## Figure 4: reconstruction error against x\n\n"
     << "![Figure 4](fig4.png)\n\n![Figure 4, exact scatter](fig4-exact.png)\n\n"
     << "On-line methods under the paper's update (from the new sample and the reconstructions "
        "of the old ones, fig4.png) and on the exact scatter (fig4-exact.png); the off-line "
        "methods keep their raw samples in both. Total scatter trace (error at k = 0): "
     << num(f4.trace) << ". (k) = the dimension the incremental method reached.\n\n"
     << "| x | paper: New Training | paper: Non-inc On-line | paper: Inc On-line (k) | exact: New "
        "Training | exact: Non-inc On-line | exact: Inc On-line (k) | Non-inc Off-line | Inc "
        "Off-line (k) |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : f4.rows) {
    md << "| " << r.k;
    for (const Fig4Online* on : {&r.paper, &r.exact})
      md << " | " << num(on->new_training, 4) << " | " << num(on->nonincremental, 4) << " | "
         << num(on->incremental, 4) << " (" << on->incremental_k << ")";
    md << " | " << num(r.nonincremental_offline, 4) << " | " << num(r.incremental_offline, 4)
       << " (" << r.incremental_offline_k << ") |\n";
  }
  auto claim_rows = [&](const Fig4Claims& c) {
    std::ostringstream s;
    s << "max on-line / off-line error over x >= 8: non-incremental "
      << fixed(c.nonincremental_ratio, 3) << " (x = " << c.nonincremental_ratio_k
      << "), incremental " << fixed(c.incremental_ratio, 3) << " (x = " << c.incremental_ratio_k
      << ")";
    return s.str();
  };
  md << "\n### The Figure 4 claims under each on-line update\n\n"
     << "| claim | the paper's update | the exact scatter |\n| --- | --- | --- |\n"
     << "| on-line close to off-line for x = 8..d (within " << num(100 * o.close)
     << "% at each x, both pairs) | " << claim_rows(claims_paper) << ": "
     << (claims_paper.measured_close ? yes_no(claims_paper.close) : "not measured") << " | "
     << claim_rows(claims_exact) << ": "
     << (claims_exact.measured_close ? yes_no(claims_exact.close) : "not measured") << " |\n"
     << "| incremental better for small x (1..7), on-line pair | below at "
     << claims_paper.online_better << " of " << claims_paper.small << ": "
     << yes_no(claims_paper.online_small) << " | below at " << claims_exact.online_better << " of "
     << claims_exact.small << ": " << yes_no(claims_exact.online_small) << " |\n"
     << "| incremental better for small x (1..7), off-line pair | below at "
     << claims_paper.offline_better << " of " << claims_paper.small << ": "
     << yes_no(claims_paper.offline_small) << " | (the same off-line models) |\n";

  md << "\n## Figure 5: synthesis accuracy of combinations\n\n";
  if (humanoid) {
    md << "![Figure 5](fig5.png)\n\nLDA model from all " << data.initial.size() + data.online.size()
       << " single-behaviour sequences; each combination synthesised as rest + the displacements "
          "of its parts (core/blend.hpp) and compared with "
       << perf_reps << " actual performances of it by the humanoid.\n\n"
       << "| combination | accuracy (paper's measure, mean [min, max]) | accuracy on "
          "displacements | nearest actual combination |\n| --- | --- | --- | --- |\n";
    for (std::size_t i = 0; i < f5.size(); ++i) {
      const auto& r = f5[i];
      md << "| " << r.combination << " | " << fixed(r.accuracy, 4) << " ["
         << fixed(r.accuracy_min, 4) << ", " << fixed(r.accuracy_max, 4) << "] | "
         << fixed(r.displacement_accuracy, 4) << " | " << conf.combinations[conf.nearest[i]]
         << " |\n";
    }
    md << "\nConfusion: RMS distance (pixels per marker and frame) between each synthesised "
          "combination (rows) and the actual performances of each combination (columns, mean "
          "over its performances); the nearest in bold. Then, for the performances of each "
          "actual combination (rows), how many have each synthesis (columns) as their "
          "nearest.\n\n| synthesised \\ actual |";
    for (const auto& a : conf.combinations) md << ' ' << a << " |";
    md << "\n| ---";
    for (std::size_t j = 0; j < conf.combinations.size(); ++j) md << " | ---";
    md << " |\n";
    for (Eigen::Index i = 0; i < conf.rms.rows(); ++i) {
      md << "| " << conf.combinations[std::size_t(i)];
      for (Eigen::Index j = 0; j < conf.rms.cols(); ++j) {
        const bool b = std::size_t(j) == conf.nearest[std::size_t(i)];
        md << " | " << (b ? "**" : "") << fixed(conf.rms(i, j), 2) << (b ? "**" : "");
      }
      md << " |\n";
    }
    md << "\n| actual \\ nearest synthesis |";
    for (const auto& a : conf.combinations) md << ' ' << a << " |";
    md << "\n| ---";
    for (std::size_t j = 0; j < conf.combinations.size(); ++j) md << " | ---";
    md << " |\n";
    for (Eigen::Index j = 0; j < conf.counts.rows(); ++j) {
      md << "| " << conf.combinations[std::size_t(j)];
      for (Eigen::Index i = 0; i < conf.counts.cols(); ++i) md << " | " << conf.counts(j, i);
      md << " |\n";
    }
  } else {
    md << "Not applicable: MSR Action3D has no recorded combinations of its actions, so there is "
          "no ground truth to compare a synthesised combination with.\n";
  }
  md << "\n## Figure 7: relative trace of " << p << " of " << f7.scalars.classes()
     << "\n\n![Figure 7](fig7.png)\n\n| rank | subset | tr S_B | tr S_p | J | determinant "
        "criterion (rank) |\n| --- | --- | --- | --- | --- | --- |\n";
  for (std::size_t i = 0; i < f7.ranking.size() && i < 20; ++i) {
    const auto& s = f7.ranking[i];
    const std::size_t dr = rank_of(f7.determinant, s.mask);
    md << "| " << i + 1 << " | " << subset_name(f7.scalars, s.mask) << (i == 0 ? " (chosen)" : "")
       << (s.mask == paper_mask ? " (the paper's)" : "") << " | " << num(s.between_trace, 4)
       << " | " << num(s.total_trace, 4) << " | " << fixed(s.relative_trace, 4) << " | "
       << num(f7.determinant[dr - 1].determinant, 4) << " (" << dr << ") |\n";
  }
  if (f7.ranking.size() > 20) md << "\n(best 20 of " << f7.ranking.size() << "; all in fig7.csv)\n";
  md << "\nJ recomputed from the raw sequences (relative_traces_direct) differs from the ranking "
        "by at most "
     << num(direct_gap, 3) << " and is largest for " << subset_name(f7.scalars, masks[direct_best])
     << ". Largest between-class trace alone (spread of the class means): " << spread_name
     << ". The determinant criterion ln |S_p| / |S_wc| chooses " << det_chosen << ".\n\n"
     << "Per behaviour (all sequences): n, within-class trace tr S_i, squared distance of its "
        "mean from the grand mean ||m_i - m||^2, and the ratio of the two per sequence "
        "(tr S_i / n_i) / ||m_i - m||^2.\n\n"
     << "| behaviour | n | tr S_i | ||m_i - m||^2 | spread / offset |\n| --- | --- | --- | --- | "
        "--- |\n";
  for (std::size_t i = 0; i < f7.scalars.classes(); ++i) {
    const auto ii = Eigen::Index(i);
    md << "| " << f7.scalars.labels[i] << " | " << num(f7.scalars.n(ii), 4) << " | "
       << num(f7.scalars.within_trace(ii), 4) << " | " << num(f7.scalars.gram(ii, ii), 4) << " | "
       << num(f7.scalars.within_trace(ii) / f7.scalars.n(ii) / f7.scalars.gram(ii, ii), 3)
       << " |\n";
  }
  if (humanoid) {
    md << "\n### Sensitivity to the within-class noise model\n\n"
       << "Three within-class noise models: the default performer (its 10% variation of "
          "amplitude, speed and body, so every behaviour varies by about as many pixels); the "
          "same performer and seed with its variation applied to the motion only "
          "(humanoid::VariationModel::motion: amplitude and speed on the fixed base body; "
          "fig7-motion.csv); and the default data's class means with each class's scatter "
          "scaled so that its trace is proportional to the class's motion energy ||m_i - R||^2 "
          "(R the rest pose), the total within-class trace kept (figure7_motion_scaled).\n\n"
       << "| within-class variation | chosen by J | J | the paper's M1-M2-M4-M5: rank, J | "
          "chosen by the determinant |\n| --- | --- | --- | --- | --- |\n";
    for (const Fig7* f : std::initializer_list<const Fig7*>{&f7, &f7m, &f7s}) {
      const std::size_t pr = rank_of(f->ranking, paper_mask);
      md << "| "
         << (f == &f7    ? "body, amplitude, speed (default)"
             : f == &f7m ? "amplitude and speed only (motion performer)"
                         : "proportional to each class's motion, same means")
         << " | " << subset_name(f->scalars, f->ranking.front().mask) << " | "
         << fixed(f->ranking.front().relative_trace, 4) << " | " << pr << ", "
         << fixed(f->ranking[pr - 1].relative_trace, 4) << " | "
         << subset_name(f->scalars, f->determinant.front().mask) << " |\n";
    }
    md << "\nPer behaviour under the motion model:\n\n| behaviour | tr S_i | ||m_i - m||^2 | "
          "spread / offset |\n| --- | --- | --- | --- |\n";
    for (std::size_t i = 0; i < f7m.scalars.classes(); ++i) {
      const auto ii = Eigen::Index(i);
      md << "| " << f7m.scalars.labels[i] << " | " << num(f7m.scalars.within_trace(ii), 4) << " | "
         << num(f7m.scalars.gram(ii, ii), 4) << " | "
         << num(f7m.scalars.within_trace(ii) / f7m.scalars.n(ii) / f7m.scalars.gram(ii, ii), 3)
         << " |\n";
    }
  }

  md << "\n## Claims\n\nDecided under " << update_title(claims_update)
     << " (--online-update); the other update's are in the Figure 4 section.\n\n"
     << "| claim | measured evidence | holds |\n| --- | --- | --- |\n"
     << "| on-line close to off-line for k = 8..d (the paper: 8..22) | " << claim_rows(claims)
     << "; criterion: <= " << fixed(1 + o.close, 2) << " | "
     << (claims.measured_close ? yes_no(claims.close) : "not measured (x < 8 only)") << " |\n"
     << "| incremental better for small k | error below the non-incremental method's at "
     << claims.online_better << " of " << claims.small << " x in 1..7 on-line, "
     << claims.offline_better << " of " << claims.small << " off-line | "
     << yes_no(claims.better_small) << " |\n"
     << "| the largest relative trace for the most dissimilar behaviours | chosen " << chosen
     << " (J = " << fixed(f7.ranking.front().relative_trace, 4)
     << "); J from the raw sequences is largest for "
     << subset_name(f7.scalars, masks[direct_best]);
  if (humanoid)
    md << "; the paper's " << paper << " is rank " << rank_of(f7.ranking, paper_mask)
       << " here and the choice under the motion noise model is " << motion_chosen;
  md << " | " << yes_no(claim3) << " |\n";
  write_file_atomically((dir / "report.md").string(), md.str());

  std::cout << "wrote " << (dir / "report.md").string()
            << " (fig4, fig4-exact, fig5, fig7: .csv .png .gp)\n"
            << "claims (" << to_string(claims_update)
            << " on-line update, x = " << to_string(fo.axis) << "): on-line close to off-line "
            << yes_no(claims.close) << "; incremental better for small k "
            << yes_no(claims.better_small) << "; most dissimilar by eq. (12) " << chosen << ' '
            << yes_no(claim3) << "\n";
  if (!o.json.empty()) {
    nlohmann::json j;
    j["data"] = data.name;
    j["dimension"] = d;
    j["samples"] = f4.samples;
    j["initial"] = data.initial.size();
    j["online"] = data.online.size();
    j["trace"] = f4.trace;
    j["quick"] = o.quick;
    j["reading"] = {{"fig4_axis", to_string(fo.axis)},
                    {"threshold", fo.threshold},
                    {"incremental_start", fo.axis == Fig4Axis::cap ? fo.incremental_start : 0},
                    {"start", o.start},
                    {"online_update", to_string(claims_update)},
                    {"close", o.close},
                    {"small_k", {1, 7}}};
    nlohmann::json c = claims_json(claims);
    c["online_update"] = to_string(claims_update);
    c["chosen_subset"] = chosen;
    c["chosen_is_most_dissimilar_by_eq12"] = claim3;
    c["relative_trace_direct_max_difference"] = direct_gap;
    c["determinant_subset"] = det_chosen;
    if (humanoid) {
      c["chosen_is_paper"] = chosen == paper;
      c["paper_subset_rank"] = rank_of(f7.ranking, paper_mask);
      c["motion_noise_chosen_subset"] = motion_chosen;
      c["motion_noise_paper_subset_rank"] = rank_of(f7m.ranking, paper_mask);
      c["motion_scaled_chosen_subset"] = subset_name(f7s.scalars, f7s.ranking.front().mask);
      c["motion_scaled_paper_subset_rank"] = rank_of(f7s.ranking, paper_mask);
    }
    j["claims"] = c;
    j["claims_by_update"] = {{"reconstructed", claims_json(claims_paper)},
                             {"exact", claims_json(claims_exact)}};
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& r : f4.rows) {
      auto on = [](const Fig4Online& x) {
        return nlohmann::json{{"new_training", x.new_training},
                              {"nonincremental_online", x.nonincremental},
                              {"incremental_online", x.incremental},
                              {"incremental_online_k", x.incremental_k}};
      };
      rows.push_back({{"k", r.k},
                      {"reconstructed", on(r.paper)},
                      {"exact", on(r.exact)},
                      {"nonincremental_offline", r.nonincremental_offline},
                      {"incremental_offline", r.incremental_offline},
                      {"incremental_offline_k", r.incremental_offline_k},
                      {"optimal", r.optimal}});
    }
    j["figure4"] = rows;
    nlohmann::json r5 = nlohmann::json::array();
    for (std::size_t i = 0; i < f5.size(); ++i)
      r5.push_back({{"combination", f5[i].combination},
                    {"accuracy", f5[i].accuracy},
                    {"displacement_accuracy", f5[i].displacement_accuracy},
                    {"nearest_actual", conf.combinations[conf.nearest[i]]}});
    j["figure5"] = r5;
    if (humanoid) {
      nlohmann::json cm = nlohmann::json::array();
      for (Eigen::Index i = 0; i < conf.rms.rows(); ++i) {
        nlohmann::json row;
        row["synthesised"] = conf.combinations[std::size_t(i)];
        for (Eigen::Index jj = 0; jj < conf.rms.cols(); ++jj) {
          row["rms"][conf.combinations[std::size_t(jj)]] = conf.rms(i, jj);
          row["nearest_of"][conf.combinations[std::size_t(jj)]] = conf.counts(jj, i);
        }
        cm.push_back(row);
      }
      j["figure5_confusion"] = cm;
    }
    nlohmann::json r7 = nlohmann::json::array();
    for (std::size_t i = 0; i < f7.ranking.size(); ++i)
      r7.push_back({{"subset", subset_name(f7.scalars, f7.ranking[i].mask)},
                    {"relative_trace", f7.ranking[i].relative_trace},
                    {"determinant_rank", rank_of(f7.determinant, f7.ranking[i].mask)}});
    j["figure7"] = r7;
    write_file_atomically(o.json, j.dump(2) + "\n");
  }
}

}  // namespace

MIMIC_COMMAND(90, [](CLI::App& root) {
  auto o = std::make_shared<Options>();
  CLI::App* s = root.add_subcommand(
      "reproduce", "Reproduce the paper's Figures 4, 5 and 7 (CSV, gnuplot PNGs, report.md)");
  s->add_option("--data", o->data, "humanoid (built-in performer) or msr-action3d")
      ->check(CLI::IsMember({"humanoid", "msr-action3d"}));
  s->add_option("--msr-dir", o->msr_dir,
                "MSR Action3D 2D skeleton folder (default $MIMIC_MSR_DIR or "
                "../shared/data/msr-action3d-2d)");
  s->add_option("--repetitions", o->repetitions,
                "humanoid: on-line sequences per behaviour (default 20, quick 2); msr: at most "
                "this many sequences per action")
      ->check(CLI::Range(1, 1000));
  s->add_option("--seed", o->seed, "performer seed (humanoid)");
  s->add_flag("--quick", o->quick, "small setting (tests): few sequences, k up to 8");
  s->add_option("--fig4-axis", o->axis,
                "Figure 4's x for the incremental methods: start (the paper's: they start at "
                "k = x and grow) or cap (they start at --incremental-start and grow up to x)")
      ->check(CLI::IsMember({"start", "cap"}))
      ->capture_default_str();
  s->add_option("--threshold", o->threshold,
                "criterion 1's relative threshold (the fraction of a new sample's variance "
                "outside the eigenspace that makes it grow)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  s->add_option("--incremental-start", o->incremental_start,
                "--fig4-axis cap: where the incremental methods start")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  s->add_option("--online-update", o->online_update,
                "the on-line update the claims are decided under: reconstructed (the paper's) "
                "or exact (both are always run and reported)")
      ->check(CLI::IsMember({"reconstructed", "exact"}))
      ->capture_default_str();
  s->add_option("--start", o->start,
                "offline (the paper's: batch PCA of the initial labelled set, then on-line) or "
                "online (the initial set learned on-line too)")
      ->check(CLI::IsMember({"offline", "online"}))
      ->capture_default_str();
  s->add_option("--close", o->close,
                "\"on-line close to off-line\": the largest allowed relative excess of the "
                "on-line error over the off-line error at each x")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  s->add_flag("-q,--quiet", o->quiet, "no progress display");
  s->add_option("-o,--output", o->out, "folder to write into")->required();
  s->add_option("--json", o->json, "also write the numbers and the claims as JSON");
  s->callback([o] { run(*o); });
});

}  // namespace mimic::cli
