// mimic eval classify --train PATH... --test PATH... [options] [--json FILE]: trains the
// incremental PCA on labelled marker files and reports accuracy (overall, per class, confusion
// matrix). mimic eval msr-action3d DIR [options] [--json FILE]: the cross-subject protocol of Li,
// Zhang & Liu (CVPR workshops 2010) on subsets AS1-AS3 of MSR Action3D, per subset and mean. Both
// go through core/evaluate.hpp, i.e. prepare() as seqbuffer uses it (docs/evaluation.md).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/evaluate.hpp"
#include "core/marker_csv.hpp"
#include "core/msr_action3d.hpp"
#include "pipelines/cli/command.hpp"

namespace mimic::cli {

namespace {

struct EvalOptions {
  std::vector<std::string> train, test;
  std::string dir;
  std::string space;
  int k = 0;
  std::size_t frames = 0;
  std::string normalise = "auto";
  std::string root;
  std::string scale;
  std::string classify_by = "nearest-neighbour";
  bool velocity = false;
  double max_gap = 0, max_missing = 0;
  std::string json;
};

std::string pct(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100.0 * v);
  return buf;
}

void add_common(CLI::App* c, EvalOptions& o, const EvalConfig& d) {
  o.k = d.model.k;
  o.frames = d.prepare.frames;
  c->add_option("--k", o.k, "Eigen behaviours k")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  c->add_option("--frames", o.frames, "Frames q each sequence is resampled to")
      ->capture_default_str()
      ->check(CLI::Range(2, 100000));
  c->add_option("--normalise", o.normalise,
                "auto (body-centred, length-normalised when the layout names a hip centre and a "
                "neck), none, root, root-scale")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "none", "root", "root-scale"}));
  c->add_option("--root", o.root, "Root marker for --normalise root|root-scale");
  c->add_option("--scale", o.scale, "\"a,b\": body length markers for --normalise root-scale");
  c->add_option("--classify-by", o.classify_by, "nearest-neighbour or class-mean")
      ->capture_default_str()
      ->check(CLI::IsMember({"nearest-neighbour", "class-mean"}));
  o.max_gap = d.prepare.max_gap;
  o.max_missing = d.prepare.max_missing;
  c->add_option("--max-gap", o.max_gap,
                "Longest gap of a marker filled, seconds; inf = every gap (seqbuffer: 0.2)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--max-missing", o.max_missing,
                "Largest fraction of missing marker samples (seqbuffer: 0.2)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  c->add_flag("--velocity", o.velocity, "Append the temporal derivative of every coordinate");
  c->add_option("--json", o.json, "Write the results as JSON to FILE");
}

// The configuration for one layout and one sample space.
EvalConfig make_config(const EvalOptions& o, const Layout& layout, SampleSpace space) {
  EvalConfig c = default_eval_config();
  c.prepare.frames = o.frames;
  c.prepare.max_gap = o.max_gap;
  c.prepare.max_missing = o.max_missing;
  c.model.k = o.k;
  c.model.space = space;
  c.model.classify_by = parse_classify_by(o.classify_by, "--classify-by");
  c.velocity = o.velocity;
  if (o.normalise == "auto") {
    c.prepare.normalise = auto_normalise(layout);
  } else if (o.normalise != "none") {
    c.prepare.normalise.mode =
        o.normalise == "root" ? Normalisation::root : Normalisation::root_scale;
    if (o.root.empty()) throw Error("--normalise " + o.normalise + " needs --root");
    c.prepare.normalise.root = o.root;
    if (c.prepare.normalise.mode == Normalisation::root_scale) {
      const auto comma = o.scale.find(',');
      if (comma == std::string::npos) throw Error("--normalise root-scale needs --scale a,b");
      c.prepare.normalise.scale_a = o.scale.substr(0, comma);
      c.prepare.normalise.scale_b = o.scale.substr(comma + 1);
    }
  }
  validate(layout, c.prepare);
  return c;
}

std::vector<SampleSpace> spaces_of(const std::string& s) {
  if (s == "both") return {SampleSpace::kSpatial, SampleSpace::kSpatiotemporal};
  return {parse_sample_space(s, "--space")};
}

nlohmann::json describe(const EvalResult& r) {
  nlohmann::json j;
  j["train"] = r.train;
  j["test"] = r.test;
  j["k"] = r.k;
  j["correct"] = r.confusion.correct();
  j["accuracy"] = r.confusion.accuracy();
  j["labels"] = r.confusion.labels();
  nlohmann::json pc = nlohmann::json::object();
  const std::vector<double> per = r.confusion.per_class();
  for (std::size_t i = 0; i < per.size(); ++i)
    pc[r.confusion.labels()[i]] =
        std::isnan(per[i]) ? nlohmann::json(nullptr) : nlohmann::json(per[i]);
  j["per_class"] = pc;
  nlohmann::json m = nlohmann::json::array();
  for (Eigen::Index i = 0; i < r.confusion.counts().rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < r.confusion.counts().cols(); ++c)
      row.push_back(r.confusion.counts()(i, c));
    m.push_back(row);
  }
  j["confusion"] = m;
  return j;
}

void print_result(const EvalResult& r) {
  const auto& labels = r.confusion.labels();
  const std::vector<double> per = r.confusion.per_class();
  std::size_t w = 5;
  for (const auto& l : labels) w = std::max(w, l.size());
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (std::isnan(per[i])) continue;
    std::printf("  %-*s %6s  ", int(w), labels[i].c_str(), pct(per[i]).c_str());
    for (Eigen::Index c = 0; c < r.confusion.counts().cols(); ++c)
      std::printf(" %3d", r.confusion.counts()(Eigen::Index(i), c));
    std::printf("\n");
  }
}

void write_json(const std::string& path, const nlohmann::json& j) {
  if (!path.empty()) write_file_atomically(path, j.dump(2) + "\n");
}

// Files named on the command line, or the .csv files of a folder (sorted).
std::vector<std::string> expand(const std::vector<std::string>& paths) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<std::string> found;
      for (const auto& e : fs::directory_iterator(p, ec))
        if (e.path().extension() == ".csv") found.push_back(e.path().string());
      if (ec) throw Error(p + ": cannot read the folder: " + ec.message());
      if (found.empty()) throw Error(p + ": no .csv marker file in the folder");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else if (fs::exists(p, ec)) {
      out.push_back(p);
    } else {
      throw Error(p + ": no such file or folder");
    }
  }
  return out;
}

struct Loaded {
  std::vector<Sequence> seqs;
  nlohmann::json dropped = nlohmann::json::array();
};

void run_classify(const EvalOptions& o) {
  const std::vector<std::string> train_files = expand(o.train), test_files = expand(o.test);
  // Read everything first: the layout must be one.
  std::vector<MarkerFile> train_raw, test_raw;
  std::optional<Layout> layout;
  std::string layout_from;
  Progress reading("reading", train_files.size() + test_files.size());
  std::size_t done = 0;
  auto read = [&](const std::vector<std::string>& files, std::vector<MarkerFile>& out) {
    for (const std::string& f : files) {
      reading.update(done++, f);
      MarkerFile m = read_marker_file(f);
      if (!layout) {
        layout = m.header.layout;
        layout_from = f;
      } else if (!(m.header.layout == *layout)) {
        throw Error(f + ": its layout differs from that of " + layout_from);
      }
      if (recording_label(m).empty()) throw Error(f + ": no label (label column or metadata)");
      out.push_back(std::move(m));
    }
  };
  read(train_files, train_raw);
  read(test_files, test_raw);
  reading.finish();

  nlohmann::json j;
  j["train_files"] = train_files.size();
  j["test_files"] = test_files.size();
  for (SampleSpace space : spaces_of(o.space.empty() ? "spatial" : o.space)) {
    const EvalConfig cfg = make_config(o, *layout, space);
    nlohmann::json dropped = nlohmann::json::array();
    auto make = [&](const std::vector<MarkerFile>& raw, const std::vector<std::string>& files) {
      std::vector<Sequence> out;
      for (std::size_t i = 0; i < raw.size(); ++i) {
        Prepared p = make_sequence(*layout, raw[i].frames, cfg, recording_label(raw[i]));
        if (p.ok()) {
          out.push_back(std::move(*p.sequence));
        } else {
          std::cerr << "mimic: note: " << files[i] << ": dropped (" << to_string(p.reason) << ": "
                    << p.message << ")\n";
          dropped.push_back(
              {{"file", files[i]}, {"reason", to_string(p.reason)}, {"message", p.message}});
        }
      }
      return out;
    };
    const std::vector<Sequence> train = make(train_raw, train_files);
    const std::vector<Sequence> test = make(test_raw, test_files);
    Progress progress("evaluating " + to_string(space), train.size() + test.size());
    const EvalResult r =
        evaluate(train, test, cfg.model, [&](std::size_t d, std::size_t) { progress.update(d); });
    progress.finish();
    std::printf("%s: accuracy %s (%zu of %zu; trained on %zu, k %d, q %zu)\n",
                to_string(space).c_str(), pct(r.confusion.accuracy()).c_str(),
                r.confusion.correct(), r.test, r.train, r.k, cfg.prepare.frames);
    print_result(r);
    nlohmann::json s = describe(r);
    s["dropped"] = dropped;
    j["spaces"][to_string(space)] = s;
  }
  write_json(o.json, j);
  set_exit(0);
}

struct MsrItem {
  msr::DatasetEntry entry;
  MarkerFile file;
  bool all_zero = false;
};

// The raw skeleton files of DIR, or the marker files `mimic import msr-action3d` wrote there.
std::vector<MsrItem> read_msr(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<MsrItem> items;
  std::vector<msr::DatasetEntry> entries;
  bool imported = false;
  try {
    entries = msr::list_dataset(dir);
  } catch (const Error&) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      if (e.path().extension() != ".csv") continue;
      if (auto id = msr::parse_file_name(e.path().stem().string() + "_skeleton.txt"))
        entries.push_back({*id, e.path().string(), false});
    }
    if (entries.empty()) throw;
    std::sort(entries.begin(), entries.end(),
              [](const auto& a, const auto& b) { return a.id < b.id; });
    imported = true;
  }
  Progress progress("reading", entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    progress.update(i, entries[i].id.stem());
    MsrItem it;
    it.entry = entries[i];
    if (imported) {
      it.file = read_marker_file(entries[i].path);
      it.all_zero = it.file.header.get("glitch") == std::optional<std::string>("all-zero");
    } else {
      msr::SkeletonFile s = msr::read_skeleton_file(entries[i].path, 2);
      it.file = std::move(s.file);
      it.all_zero = s.stats.all_zero;
    }
    items.push_back(std::move(it));
  }
  progress.finish();
  return items;
}

void run_msr(const EvalOptions& o) {
  const std::vector<MsrItem> items = read_msr(o.dir);
  const Layout& layout = msr::layout(2);
  std::vector<msr::DatasetEntry> entries;
  for (const MsrItem& it : items) entries.push_back(it.entry);
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < items.size(); ++i) index[items[i].entry.id.stem()] = i;

  nlohmann::json j;
  j["dataset"] = "MSR Action3D (Li, Zhang & Liu, CVPR workshops 2010), 2D joints";
  j["protocol"] = "cross-subject: subjects 1,3,5,7,9 train, 2,4,6,8,10 test";
  j["files"] = items.size();
  for (SampleSpace space : spaces_of(o.space.empty() ? "both" : o.space)) {
    const EvalConfig cfg = make_config(o, layout, space);
    // Every sequence prepared once per configuration.
    std::vector<std::optional<Sequence>> seqs(items.size());
    nlohmann::json dropped = nlohmann::json::array();
    for (std::size_t i = 0; i < items.size(); ++i) {
      const std::string stem = items[i].entry.id.stem();
      if (items[i].all_zero) {
        dropped.push_back({{"sequence", stem}, {"reason", "all-zero file"}});
        continue;
      }
      Prepared p = make_sequence(layout, items[i].file.frames, cfg,
                                 std::string(msr::action_label(items[i].entry.id.action)));
      if (p.ok())
        seqs[i] = std::move(*p.sequence);
      else
        dropped.push_back(
            {{"sequence", stem}, {"reason", to_string(p.reason)}, {"message", p.message}});
    }
    for (const auto& d : dropped)
      if (space == spaces_of(o.space.empty() ? "both" : o.space).front())
        std::cerr << "mimic: note: " << d["sequence"].get<std::string>() << " dropped ("
                  << d["reason"].get<std::string>() << ")\n";
    nlohmann::json js;
    double sum = 0, sum_all = 0;
    std::printf("%s (k %d, q %zu, %s%s):\n", to_string(space).c_str(), cfg.model.k,
                cfg.prepare.frames, to_string(cfg.model.classify_by).c_str(),
                cfg.velocity ? ", velocity" : "");
    for (int subset = 1; subset <= 3; ++subset) {
      const MsrSplit split = msr_cross_subject(entries, subset);
      std::vector<Sequence> train, test;
      for (const auto& e : split.train)
        if (auto& s = seqs[index[e.id.stem()]]) train.push_back(*s);
      for (const auto& e : split.test)
        if (auto& s = seqs[index[e.id.stem()]]) test.push_back(*s);
      Progress progress(to_string(space) + " AS" + std::to_string(subset),
                        train.size() + test.size());
      const EvalResult r =
          evaluate(train, test, cfg.model, [&](std::size_t d, std::size_t) { progress.update(d); });
      progress.finish();
      std::printf("  AS%d  %6s  (%zu of %zu test sequences; %zu train; %zu + %zu in the subset)\n",
                  subset, pct(r.confusion.accuracy()).c_str(), r.confusion.correct(), r.test,
                  r.train, split.train.size(), split.test.size());
      // Test sequences of the subset that could not be prepared counted as errors (the all-zero
      // file excepted: it holds no data at all).
      std::size_t usable = 0;
      for (const auto& e : split.test) usable += items[index[e.id.stem()]].all_zero ? 0 : 1;
      const double all = double(r.confusion.correct()) / double(usable);
      std::printf("        %6s  counting the %zu dropped test sequences as errors\n",
                  pct(all).c_str(), usable - r.test);
      sum += r.confusion.accuracy();
      sum_all += all;
      nlohmann::json s = describe(r);
      s["subset_train"] = split.train.size();
      s["subset_test"] = split.test.size();
      s["accuracy_dropped_as_errors"] = all;
      js["AS" + std::to_string(subset)] = s;
    }
    std::printf("  mean %6s  (%s counting dropped test sequences as errors)\n",
                pct(sum / 3).c_str(), pct(sum_all / 3).c_str());
    js["mean"] = sum / 3;
    js["mean_dropped_as_errors"] = sum_all / 3;
    js["max_gap"] = std::isfinite(cfg.prepare.max_gap) ? nlohmann::json(cfg.prepare.max_gap)
                                                       : nlohmann::json("inf");
    js["max_missing"] = cfg.prepare.max_missing;
    js["dropped"] = dropped;
    js["k"] = cfg.model.k;
    js["frames"] = cfg.prepare.frames;
    js["classify_by"] = to_string(cfg.model.classify_by);
    js["velocity"] = cfg.velocity;
    j["spaces"][to_string(space)] = js;
  }
  write_json(o.json, j);
  set_exit(0);
}

}  // namespace

MIMIC_COMMAND(60, [](CLI::App& root) {
  CLI::App& eval = group(root, "eval", "Evaluate classification accuracy");
  const EvalConfig d = default_eval_config();

  auto o = std::make_shared<EvalOptions>();
  CLI::App* c = eval.add_subcommand(
      "classify", "Train on labelled marker files, report accuracy on the test files");
  c->add_option("--train", o->train, "Labelled marker files or folders of .csv files")
      ->required()
      ->expected(1, -1);
  c->add_option("--test", o->test, "Labelled marker files or folders of .csv files")
      ->required()
      ->expected(1, -1);
  c->add_option("--space", o->space, "spatial, spatiotemporal or both (default spatial)")
      ->check(CLI::IsMember({"spatial", "spatiotemporal", "both"}));
  add_common(c, *o, d);
  add_quiet_flag(c);
  c->callback([o] { run_classify(*o); });

  auto m = std::make_shared<EvalOptions>();
  CLI::App* s = eval.add_subcommand(
      "msr-action3d",
      "Cross-subject accuracy on MSR Action3D AS1-AS3 (Li, Zhang & Liu, CVPR workshops 2010)");
  s->add_option("dir", m->dir, "Folder of aAA_sSS_eEE_skeleton.txt files (or an imported folder)")
      ->required();
  s->add_option("--space", m->space, "spatial, spatiotemporal or both (default both)")
      ->check(CLI::IsMember({"spatial", "spatiotemporal", "both"}));
  add_common(s, *m, d);
  add_quiet_flag(s);
  s->callback([m] { run_msr(*m); });
});

}  // namespace mimic::cli
