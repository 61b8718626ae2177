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

#include "core/atomic_file.hpp"
#include "core/error.hpp"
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
  return rc == 0 ? "pngcairo size 720,480 font 'sans,10'" : "png size 720,480";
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

void run(const Options& o) {
  if (o.data != "humanoid" && o.data != "msr-action3d")
    throw Error("--data: unknown value '" + o.data + "' (expected humanoid or msr-action3d)");
  const bool humanoid = o.data == "humanoid";
  fs::create_directories(o.out);
  const fs::path dir(o.out);

  // Data.
  Dataset data;
  std::size_t dropped = 0;
  std::vector<Sequence> actual;
  const std::vector<std::string> combos = {"M1+M4", "M2+M5", "M3+M6", "M1+M5", "M2+M4"};
  int perf_reps = 0;
  if (humanoid) {
    HumanoidOptions ho;
    ho.seed = o.seed;
    ho.online_per_class = o.repetitions > 0 ? o.repetitions : (o.quick ? 2 : 20);
    data = humanoid_dataset(ho);
    perf_reps = o.quick ? 2 : 10;
    actual = humanoid_performances(combos, perf_reps, ho.frames, ho.variation, o.seed * 31 + 5);
  } else {
    MsrOptions mo;
    mo.dir = o.msr_dir.empty() ? default_msr_dir() : o.msr_dir;
    if (!fs::exists(mo.dir))
      throw Error("--msr-dir " + mo.dir + ": no such folder (MSR Action3D 2D skeletons)");
    if (o.quick) mo.max_per_action = 6;
    if (o.repetitions > 0) mo.max_per_action = o.repetitions;
    data = msr_dataset(mo, &dropped);
  }
  if (!gnuplot_available())
    throw Error("gnuplot not found: install gnuplot-nox (apt-get install gnuplot-nox)");
  const int d = int(data.dimension());

  // Figure 4.
  Progress prog("figure 4", std::size_t(d));
  Fig4Options fo;
  if (o.quick && d > 8) fo.k_max = 8;
  const Fig4 f4 =
      figure4(data, fo, [&](int k) { prog.update(std::size_t(k - 1), "k " + std::to_string(k)); });
  prog.finish();
  {
    std::ostringstream c;
    c << "k,new_training,nonincremental_online,incremental_online,nonincremental_offline,"
         "incremental_offline,optimal,incremental_online_k,incremental_offline_k\n";
    for (const auto& r : f4.rows)
      c << r.k << ',' << num(r.new_training, 10) << ',' << num(r.nonincremental_online, 10) << ','
        << num(r.incremental_online, 10) << ',' << num(r.nonincremental_offline, 10) << ','
        << num(r.incremental_offline, 10) << ',' << num(r.optimal, 10) << ','
        << r.incremental_online_k << ',' << r.incremental_offline_k << '\n';
    write_file_atomically((dir / "fig4.csv").string(), c.str());
  }
  // Figure 5.
  std::vector<Fig5Row> f5;
  if (humanoid) {
    f5 = figure5(data, actual);
    std::ostringstream c;
    c << "combination,performances,accuracy,accuracy_min,accuracy_max,displacement_accuracy\n";
    for (const auto& r : f5)
      c << r.combination << ',' << r.performances << ',' << fixed(r.accuracy, 8) << ','
        << fixed(r.accuracy_min, 8) << ',' << fixed(r.accuracy_max, 8) << ','
        << fixed(r.displacement_accuracy, 8) << '\n';
    write_file_atomically((dir / "fig5.csv").string(), c.str());
  }
  // Figure 7.
  const std::size_t p = 4;
  const Fig7 f7 = figure7(data, p);
  {
    std::ostringstream c;
    c << "rank,subset,between_trace,total_trace,relative_trace,chosen\n";
    for (std::size_t i = 0; i < f7.ranking.size(); ++i) {
      const auto& s = f7.ranking[i];
      c << i + 1 << ',' << subset_name(f7.scalars, s.mask) << ',' << num(s.between_trace, 10) << ','
        << num(s.total_trace, 10) << ',' << fixed(s.relative_trace, 8) << ',' << (i == 0 ? 1 : 0)
        << '\n';
    }
    write_file_atomically((dir / "fig7.csv").string(), c.str());
  }

  // Plots.
  const std::string term = terminal();
  {
    std::ostringstream g;
    g << "# Figure 4: written by mimic reproduce; run `gnuplot fig4.gp` in this folder\n"
      << "set terminal " << term << "\nset output 'fig4.png'\nset datafile separator ','\n"
      << "set title 'Figure 4: total reconstruction error (" << data.name << ", d = " << d
      << ", n = " << f4.samples << ")'\n"
      << "set xlabel 'eigenspace dimension k (incremental methods: cap k_{max})'\n"
      << "set ylabel 'total reconstruction error (log; below 1e-6 of the trace not shown)'\n"
      << "set logscale y\nset yrange [" << num(f4.trace * 1e-6, 3) << ":*]\nset key bottom left\n"
      << "set grid\nset xrange [" << f4.rows.front().k - 0.5 << ":" << f4.rows.back().k + 0.5
      << "]\n"
      << "plot 'fig4.csv' every ::1 using 1:($2>0?$2:NaN) with linespoints title 'New Training', "
         "\\\n"
      << "  '' every ::1 using 1:($3>0?$3:NaN) with linespoints title 'Non-incremental On-line', "
         "\\\n"
      << "  '' every ::1 using 1:($4>0?$4:NaN) with linespoints title 'Incremental On-line', \\\n"
      << "  '' every ::1 using 1:($5>0?$5:NaN) with linespoints dt 2 title 'Non-incremental "
         "Off-line', \\\n"
      << "  '' every ::1 using 1:($6>0?$6:NaN) with linespoints dt 2 title 'Incremental "
         "Off-line'\n";
    write_file_atomically((dir / "fig4.gp").string(), g.str());
  }
  if (humanoid) {
    std::ostringstream g;
    g << "# Figure 5: written by mimic reproduce; run `gnuplot fig5.gp` in this folder\n"
      << "set terminal " << term << "\nset output 'fig5.png'\nset datafile separator ','\n"
      << "set title 'Figure 5: synthesis accuracy of combinations (humanoid)'\n"
      << "set style data histogram\nset style histogram clustered gap 1\n"
      << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset yrange [0:1.2]\nset ytics "
         "0,0.2,1\n"
      << "set ylabel 'accuracy'\nset key top center horizontal\nset grid ytics\n"
      << "plot 'fig5.csv' every ::1 using 3:xtic(1) title '1 - ||A-S||/||A|| (paper)', \\\n"
      << "  '' every ::1 using 6 title 'on displacements from rest'\n";
    write_file_atomically((dir / "fig5.gp").string(), g.str());
  }
  {
    std::ostringstream g;
    const std::size_t shown = std::min<std::size_t>(f7.ranking.size(), 20);
    g << "# Figure 7: written by mimic reproduce; run `gnuplot fig7.gp` in this folder\n"
      << "set terminal " << term << "\nset output 'fig7.png'\nset datafile separator ','\n"
      << "set title 'Figure 7: relative trace of " << p << " of " << f7.scalars.classes()
      << " behaviours (" << data.name << (shown < f7.ranking.size() ? ", best 20" : "")
      << "; chosen in red)'\n"
      << "set style fill solid 0.8 border -1\nset boxwidth 0.8\n"
      << "set yrange [" << num(std::max(0.0, f7.ranking[shown - 1].relative_trace - 0.01), 4) << ":"
      << num(std::min(1.0, f7.ranking.front().relative_trace + 0.005), 4) << "]\n"
      << "set ylabel 'relative trace J'\nset xtics rotate by -45 font ',8'\nunset key\n"
      << "set grid ytics\nset bmargin 6\n"
      << "plot 'fig7.csv' every ::1::" << shown
      << " using ($1-1):5:($6==1?0xcc2222:0x4477aa):xtic(2) with boxes lc rgb variable\n";
    write_file_atomically((dir / "fig7.gp").string(), g.str());
  }
  {
    // gnuplot reads the CSVs relative to its working folder: run it from DIR.
    const fs::path cwd = fs::current_path();
    fs::current_path(dir);
    try {
      run_gnuplot("fig4.gp");
      if (humanoid) run_gnuplot("fig5.gp");
      run_gnuplot("fig7.gp");
    } catch (...) {
      fs::current_path(cwd);
      throw;
    }
    fs::current_path(cwd);
  }

  // Claims.
  // 1. On-line close to off-line for k = 8..22: (E_online - E_offline) / trace(S) <= 1%.
  double worst = 0;
  int worst_k = 0;
  bool any8 = false;
  for (const auto& r : f4.rows)
    if (r.k >= 8) {
      any8 = true;
      const double g = (r.nonincremental_online - r.nonincremental_offline) / f4.trace;
      if (g >= worst) worst = g, worst_k = r.k;
    }
  const bool claim1 = any8 && worst <= 0.01;
  // 2. Incremental better for small k (k = 1..7): incremental on-line error below the
  // non-incremental on-line error at every such k.
  int small = 0, better = 0;
  for (const auto& r : f4.rows)
    if (r.k <= 7) {
      ++small;
      if (r.incremental_online < r.nonincremental_online) ++better;
    }
  const bool claim2 = small > 0 && better == small;
  // 3. The largest relative trace picks the most dissimilar behaviours.
  const std::string chosen = subset_name(f7.scalars, f7.ranking.front().mask);
  const std::string paper = "M1-M2-M4-M5";
  const bool claim3 = humanoid ? chosen == paper : false;
  // Which subset has the largest between-class trace (spread of the class means alone).
  std::size_t spread_best = 0;
  for (std::size_t i = 1; i < f7.ranking.size(); ++i)
    if (f7.ranking[i].between_trace > f7.ranking[spread_best].between_trace) spread_best = i;
  const std::string spread_name = subset_name(f7.scalars, f7.ranking[spread_best].mask);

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
     << "\n\n## Figure 4: reconstruction error against k\n\n![Figure 4](fig4.png)\n\n"
     << "Incremental methods start at k = 1 and grow by criterion 1 (relative threshold "
     << fo.threshold << "), capped at the x value; the k they reached is in fig4.csv. "
     << "Total scatter trace (error at k = 0): " << num(f4.trace) << ".\n\n"
     << "| k | New Training | Non-inc On-line | Inc On-line (k reached) | Non-inc Off-line | Inc "
        "Off-line (k reached) |\n| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : f4.rows)
    md << "| " << r.k << " | " << num(r.new_training, 4) << " | " << num(r.nonincremental_online, 4)
       << " | " << num(r.incremental_online, 4) << " (" << r.incremental_online_k << ") | "
       << num(r.nonincremental_offline, 4) << " | " << num(r.incremental_offline, 4) << " ("
       << r.incremental_offline_k << ") |\n";
  md << "\n## Figure 5: synthesis accuracy of combinations\n\n";
  if (humanoid) {
    md << "![Figure 5](fig5.png)\n\nLDA model from all " << data.initial.size() + data.online.size()
       << " single-behaviour sequences; each combination synthesised as rest + the displacements "
          "of its parts (core/blend.hpp) and compared with "
       << perf_reps << " actual performances of it by the humanoid.\n\n"
       << "| combination | accuracy (paper's measure, mean [min, max]) | accuracy on "
          "displacements |\n| --- | --- | --- |\n";
    for (const auto& r : f5)
      md << "| " << r.combination << " | " << fixed(r.accuracy, 4) << " ["
         << fixed(r.accuracy_min, 4) << ", " << fixed(r.accuracy_max, 4) << "] | "
         << fixed(r.displacement_accuracy, 4) << " |\n";
  } else {
    md << "Not applicable: MSR Action3D has no recorded combinations of its actions, so there is "
          "no ground truth to compare a synthesised combination with.\n";
  }
  md << "\n## Figure 7: relative trace of " << p << " of " << f7.scalars.classes()
     << "\n\n![Figure 7](fig7.png)\n\n| rank | subset | tr S_B | tr S_p | J |\n| --- | --- | --- "
        "| --- | --- |\n";
  for (std::size_t i = 0; i < f7.ranking.size() && i < 20; ++i) {
    const auto& s = f7.ranking[i];
    md << "| " << i + 1 << " | " << subset_name(f7.scalars, s.mask) << (i == 0 ? " (chosen)" : "")
       << " | " << num(s.between_trace, 4) << " | " << num(s.total_trace, 4) << " | "
       << fixed(s.relative_trace, 4) << " |\n";
  }
  if (f7.ranking.size() > 20) md << "\n(best 20 of " << f7.ranking.size() << "; all in fig7.csv)\n";
  md << "\nLargest between-class trace alone (spread of the class means): " << spread_name
     << ".\n\n## Claims\n\n| claim | measured evidence | holds |\n| --- | --- | --- |\n"
     << "| on-line close to off-line for k = 8..22 | max over k >= 8 of (non-incremental on-line "
        "- off-line error) / total trace = "
     << fixed(100 * worst, 3) << "% (at k = " << worst_k << "); criterion: <= 1% | "
     << (any8 ? (claim1 ? "yes" : "no") : "not measured (k < 8 only)") << " |\n"
     << "| incremental better for small k | incremental on-line error below non-incremental "
        "on-line at "
     << better << " of " << small << " k in 1..7 | " << (claim2 ? "yes" : "no") << " |\n"
     << "| the largest relative trace for the most dissimilar behaviours | chosen " << chosen
     << " (J = " << fixed(f7.ranking.front().relative_trace, 4) << ")"
     << (humanoid ? "; the paper's choice " + paper : std::string("; no paper choice to compare"))
     << "; largest spread of means " << spread_name << " | "
     << (humanoid ? (claim3 ? "yes" : "no") : "n/a") << " |\n";
  write_file_atomically((dir / "report.md").string(), md.str());

  std::cout << "wrote " << (dir / "report.md").string() << " (fig4/fig5/fig7 .csv .png .gp)\n"
            << "claims: on-line close to off-line " << (claim1 ? "yes" : "no")
            << "; incremental better for small k " << (claim2 ? "yes" : "no")
            << "; most dissimilar chosen " << chosen << (humanoid ? (claim3 ? " yes" : " no") : "")
            << "\n";
  if (!o.json.empty()) {
    nlohmann::json j;
    j["data"] = data.name;
    j["dimension"] = d;
    j["samples"] = f4.samples;
    j["trace"] = f4.trace;
    j["claims"] = {{"online_close_to_offline", claim1},
                   {"online_offline_max_gap", worst},
                   {"incremental_better_small_k", claim2},
                   {"chosen_subset", chosen},
                   {"chosen_is_paper", claim3}};
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& r : f4.rows)
      rows.push_back({{"k", r.k},
                      {"new_training", r.new_training},
                      {"nonincremental_online", r.nonincremental_online},
                      {"incremental_online", r.incremental_online},
                      {"nonincremental_offline", r.nonincremental_offline},
                      {"incremental_offline", r.incremental_offline},
                      {"optimal", r.optimal}});
    j["figure4"] = rows;
    nlohmann::json r5 = nlohmann::json::array();
    for (const auto& r : f5)
      r5.push_back({{"combination", r.combination},
                    {"accuracy", r.accuracy},
                    {"displacement_accuracy", r.displacement_accuracy}});
    j["figure5"] = r5;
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
  s->add_option("-o,--output", o->out, "folder to write into")->required();
  s->add_option("--json", o->json, "also write the numbers and the claims as JSON");
  s->callback([o] { run(*o); });
});

}  // namespace mimic::cli
