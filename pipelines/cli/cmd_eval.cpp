// mimic eval classify --train PATH... --test PATH... [options] [--json FILE]: trains the
// incremental PCA on labelled marker files and reports accuracy (overall, per class, confusion
// matrix). mimic eval msr-action3d DIR [options] [--json FILE]: the cross-subject protocol of Li,
// Zhang & Liu (CVPR workshops 2010) on subsets AS1-AS3 of MSR Action3D, per subset and mean. Both
// go through core/evaluate.hpp, i.e. prepare() as seqbuffer uses it (docs/evaluation.md).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/defaults.hpp"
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
  std::string root_reference = "frame";
  std::string classify_by = "nearest-neighbour";
  double warp_window = 0, warp_velocity = 0, warp_displacement = 0, warp_mirror = 0,
         unknown_distance = 0, unknown_recon = 0;
  int warp_shortlist_rows = 0, warp_shortlist_classes = 2;
  std::size_t store = 0;
  bool k_set = false;  // --k given: refused above the frame dimension, not made min(k, d)
  bool loso = false;
  bool mirror_test = false;
  bool self_train = false;
  bool unknown_analysis = false;
  std::vector<int> labelled_subjects{1};
  Gate gate;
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
  c->add_option("--k", o.k, "Eigen behaviours k (by default at most the frame dimension)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000))
      ->each([&o](const std::string&) { o.k_set = true; });
  c->add_option("--frames", o.frames, "Frames q each sequence is resampled to")
      ->capture_default_str()
      ->check(CLI::Range(2, 100000));
  c->add_option("--normalise", o.normalise,
                "auto (= centroid-scale: centred on the markers' centroid, divided by their "
                "spread; none for one marker), none, root, root-scale, centroid-scale")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "none", "root", "root-scale", "centroid-scale"}));
  c->add_option("--root", o.root, "Root marker for --normalise root|root-scale");
  c->add_option("--scale", o.scale, "\"a,b\": body length markers for --normalise root-scale");
  o.root_reference = to_string(auto_normalise(msr::layout(2)).reference);
  c->add_option("--root-reference", o.root_reference,
                "first (the first frame's root or centroid: the body's travel is kept) or "
                "frame (each frame's own)")
      ->capture_default_str()
      ->check(CLI::IsMember({"frame", "first"}));
  o.classify_by = to_string(d.model.classify_by);
  c->add_option("--classify-by", o.classify_by, "warped-neighbour, nearest-neighbour or class-mean")
      ->capture_default_str()
      ->check(CLI::IsMember({"warped-neighbour", "nearest-neighbour", "class-mean"}));
  o.warp_window = d.model.warp.window;
  o.warp_velocity = d.model.warp.velocity;
  o.warp_displacement = d.model.warp.displacement;
  o.warp_mirror = d.model.warp.mirror;
  o.warp_shortlist_rows = d.model.warp.shortlist_rows;
  o.warp_shortlist_classes = d.model.warp.shortlist_classes;
  o.store = d.model.store_per_class;
  o.unknown_distance = d.model.unknown_distance.value;
  o.unknown_recon = d.model.unknown.value;
  c->add_option("--warp-window", o.warp_window,
                "warped-neighbour: band radius as a fraction of the frames (0: no warping)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--warp-velocity", o.warp_velocity,
                "warped-neighbour: weight of the coefficient velocity features (0: none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--warp-displacement", o.warp_displacement,
                "warped-neighbour: weight of the motion from the initial pose (each frame's "
                "coefficients minus the first frame's) appended to each frame's (0: none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--warp-mirror", o.warp_mirror,
                "warped-neighbour: take the mirrored sequence's decision when its distance is "
                "below this times the direct one (0: off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--warp-shortlist-rows", o.warp_shortlist_rows,
                "warped-neighbour: shortlist the nearest classes by the search over only this "
                "many leading feature rows, then search their exemplars in full (not exact; 0: "
                "off, the exact search)")
      ->capture_default_str()
      ->check(CLI::Range(0, kMaxK));
  c->add_option("--warp-shortlist-classes", o.warp_shortlist_classes,
                "warped-neighbour: classes the shortlist keeps (the runner-up is the second of "
                "them)")
      ->capture_default_str()
      ->check(CLI::Range(2, kMaxShortlistClasses));
  c->add_option("--store-per-class", o.store,
                "Training sequences kept per class as exemplars (reservoir sample beyond)")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t(1), std::size_t(1) << 20));
  c->add_option(
       "--unknown-distance", o.unknown_distance,
       "Unknown when the distance exceeds this times the reference spread: the within-class "
       "spread, at least the between-class spread (0: never)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c->add_option("--unknown-recon", o.unknown_recon,
                "Unknown when the reconstruction error exceeds this times the learned samples' "
                "mean (0: never)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  o.max_gap = d.prepare.max_gap;
  o.max_missing = d.prepare.max_missing;
  c->add_option("--max-gap", o.max_gap, "Longest gap of a marker filled, seconds; inf = every gap")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            double x = 0;
            return CLI::detail::lexical_cast(v, x) && x >= 0 ? std::string()
                                                             : "must be a number >= 0 or inf";
          },
          "NONNEGATIVE|inf"));
  c->add_option("--max-missing", o.max_missing, "Largest fraction of missing marker samples")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--json", o.json, "Write the results as JSON to FILE");
}

// The configuration for one layout and one sample space.
EvalConfig make_config(const EvalOptions& o, const Layout& layout, SampleSpace space) {
  EvalConfig c = default_eval_config();
  c.prepare.frames = o.frames;
  c.prepare.max_gap = o.max_gap;
  c.prepare.max_missing = o.max_missing;
  c.model.k = o.k;
  c.model.k_at_most_dimension = !o.k_set;
  c.model.space = space;
  c.model.classify_by = parse_classify_by(o.classify_by, "--classify-by");
  c.model.warp.window = o.warp_window;
  c.model.warp.velocity = o.warp_velocity;
  c.model.warp.displacement = o.warp_displacement;
  c.model.warp.mirror = o.warp_mirror;
  c.model.warp.shortlist_rows = o.warp_shortlist_rows;
  c.model.warp.shortlist_classes = o.warp_shortlist_classes;
  c.model.store_per_class = o.store;
  c.model.unknown_distance.value = o.unknown_distance;
  c.model.unknown.value = o.unknown_recon;
  NormaliseConfig& n = c.prepare.normalise;
  n = NormaliseConfig{};
  if (o.normalise == "auto") {
    n = auto_normalise(layout);
  } else if (o.normalise == "centroid-scale") {
    n.mode = Normalisation::centroid_scale;
  } else if (o.normalise != "none") {
    n.mode = o.normalise == "root" ? Normalisation::root : Normalisation::root_scale;
    if (o.root.empty()) throw Error("--normalise " + o.normalise + " needs --root");
    n.root = o.root;
    if (n.mode == Normalisation::root_scale) {
      const auto comma = o.scale.find(',');
      if (comma == std::string::npos) throw Error("--normalise root-scale needs --scale a,b");
      n.scale_a = o.scale.substr(0, comma);
      n.scale_b = o.scale.substr(comma + 1);
    }
  }
  n.reference = o.root_reference == "first" ? RootReference::first : RootReference::frame;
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
    auto make = [&](const std::vector<MarkerFile>& raw, const std::vector<std::string>& files,
                    std::vector<std::string>* kept) {
      std::vector<Sequence> out;
      for (std::size_t i = 0; i < raw.size(); ++i) {
        Prepared p = make_sequence(*layout, raw[i].frames, cfg, recording_label(raw[i]));
        if (p.ok()) {
          out.push_back(std::move(*p.sequence));
          if (kept) kept->push_back(files[i]);
        } else {
          std::cerr << "mimic: note: " << files[i] << ": dropped (" << to_string(p.reason) << ": "
                    << p.message << ")\n";
          dropped.push_back(
              {{"file", files[i]}, {"reason", to_string(p.reason)}, {"message", p.message}});
        }
      }
      return out;
    };
    std::vector<std::string> test_kept;
    const std::vector<Sequence> train = make(train_raw, train_files, nullptr);
    const std::vector<Sequence> test = make(test_raw, test_files, &test_kept);
    Progress progress("evaluating " + to_string(space), train.size() + test.size());
    const EvalResult r = evaluate(train, test, cfg, *layout,
                                  [&](std::size_t d, std::size_t) { progress.update(d); });
    progress.finish();
    // A test recording that could not be prepared is no decision: an error.
    const double all =
        test_files.empty() ? 0.0 : double(r.confusion.correct()) / double(test_files.size());
    std::size_t unknown = 0;
    nlohmann::json decisions = nlohmann::json::array();
    for (std::size_t i = 0; i < r.decisions.size(); ++i) {
      const Classification& c = r.decisions[i];
      unknown += c.unknown;
      decisions.push_back({{"file", test_kept[i]},
                           {"truth", test[i].label},
                           {"label", c.label},
                           {"unknown", c.unknown},
                           {"mirrored", c.mirrored},
                           {"distance", c.distance}});
    }
    std::printf("%s: accuracy %s (%zu of %zu; trained on %zu, k %d, %s; %zu found unknown)\n",
                to_string(space).c_str(), pct(all).c_str(), r.confusion.correct(),
                test_files.size(), r.train, r.k, describe(cfg.prepare).c_str(), unknown);
    print_result(r);
    nlohmann::json s = describe(r);
    s["dropped"] = dropped;
    s["accuracy_dropped_as_errors"] = all;
    s["unknown"] = unknown;
    s["decisions"] = decisions;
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
std::vector<MsrItem> read_msr(const std::string& dir, bool train_subjects_only) {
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
  if (train_subjects_only)
    std::erase_if(entries,
                  [](const msr::DatasetEntry& e) { return !msr::is_train_subject(e.id.subject); });
  // Read and parsed on every core (most of the run's work is here; the files are independent),
  // kept in the listing's order; the first failing file in that order is the one reported.
  items.resize(entries.size());
  std::vector<std::exception_ptr> failed(entries.size());
  std::atomic<std::size_t> next{0}, done{0};
  Progress progress("reading", double(entries.size()));
  auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < entries.size();) {
      try {
        MsrItem& it = items[i];
        it.entry = entries[i];
        if (imported) {
          it.file = read_marker_file(entries[i].path);
          it.all_zero = it.file.header.get("glitch") == std::optional<std::string>("all-zero");
        } else {
          msr::SkeletonFile s = msr::read_skeleton_file(entries[i].path, 2);
          it.file = std::move(s.file);
          it.all_zero = s.stats.all_zero;
        }
      } catch (...) {
        failed[i] = std::current_exception();
      }
      progress.update(double(done.fetch_add(1) + 1), entries[i].id.stem());
    }
  };
  const std::size_t threads =
      std::clamp<std::size_t>(std::thread::hardware_concurrency(), 1, 8) - 1;
  std::vector<std::thread> pool;
  for (std::size_t t = 0; t < std::min(threads, entries.size()); ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  progress.finish();
  for (const std::exception_ptr& e : failed)
    if (e) std::rethrow_exception(e);
  return items;
}

// The paper's scenario on MSR Action3D: per subset, the labelled subjects' sequences are learned
// with their labels, the other training subjects' arrive unlabelled (subject after subject, each
// performing every action once per repetition) and are self-trained under the gate, then the test
// subjects are classified. With --loso: each training subject not labelled is held out in turn
// and tested, the remaining ones are the stream (the test subjects are never read).
nlohmann::json run_msr_self_train(const EvalOptions& o, const std::vector<MsrItem>& items,
                                  const std::vector<std::optional<Sequence>>& seqs,
                                  const EvalConfig& cfg) {
  const Layout& layout = msr::layout(2);
  auto labelled_subject = [&](int s) {
    return std::find(o.labelled_subjects.begin(), o.labelled_subjects.end(), s) !=
           o.labelled_subjects.end();
  };
  nlohmann::json js;
  double sum_initial = 0, sum_final = 0;
  std::size_t accepted = 0, wrong = 0, offered = 0;
  for (int subset = 1; subset <= 3; ++subset) {
    const std::span<const int> actions = msr::action_subset(subset);
    std::vector<std::size_t> in_subset;
    for (std::size_t i = 0; i < items.size(); ++i)
      if (seqs[i] &&
          std::find(actions.begin(), actions.end(), items[i].entry.id.action) != actions.end())
        in_subset.push_back(i);
    // Stream order: subject after subject; within a subject repetition after repetition, each
    // time every action of the subset.
    std::sort(in_subset.begin(), in_subset.end(), [&](std::size_t a, std::size_t b) {
      const auto &x = items[a].entry.id, &y = items[b].entry.id;
      return std::tie(x.subject, x.repetition, x.action) <
             std::tie(y.subject, y.repetition, y.action);
    });
    std::vector<int> held;  // subjects tested in turn
    if (o.loso) {
      for (int s : msr::kTrainSubjects)
        if (!labelled_subject(s)) held.push_back(s);
    } else {
      held.push_back(0);  // 0: the test subjects
    }
    SelfTrainEval total;
    std::size_t usable = 0;
    for (int h : held) {
      std::vector<Sequence> labelled, stream, test;
      for (std::size_t i : in_subset) {
        const int subject = items[i].entry.id.subject;
        const bool is_test = h == 0 ? !msr::is_train_subject(subject) : subject == h;
        if (is_test)
          test.push_back(*seqs[i]);
        else if (!msr::is_train_subject(subject))
          continue;
        else if (labelled_subject(subject))
          labelled.push_back(*seqs[i]);
        else
          stream.push_back(*seqs[i]);
      }
      for (std::size_t i = 0; i < items.size(); ++i) {
        const auto& id = items[i].entry.id;
        if (std::find(actions.begin(), actions.end(), id.action) == actions.end()) continue;
        if ((h == 0 ? !msr::is_train_subject(id.subject) : id.subject == h) && !items[i].all_zero)
          ++usable;
      }
      const SelfTrainEval r = evaluate_self_training(labelled, stream, test, cfg, layout, o.gate);
      total.labelled += r.labelled;
      total.stream += r.stream;
      total.accepted += r.accepted;
      total.accepted_wrong += r.accepted_wrong;
      total.unknown += r.unknown;
      total.decisions.add(r.decisions);
      total.initial.add(r.initial);
      total.test.add(r.test);
    }
    const double initial = usable ? double(total.initial.correct()) / double(usable) : 0.0;
    const double final_ = usable ? double(total.test.correct()) / double(usable) : 0.0;
    std::printf(
        "  AS%d  labelled only %6s, after self-training %6s  (%zu labelled; %zu of %zu stream "
        "sequences learned, %zu of them wrong; %zu unknown; stream decisions %s right)\n",
        subset, pct(initial).c_str(), pct(final_).c_str(), total.labelled, total.accepted,
        total.stream, total.accepted_wrong, total.unknown, pct(total.decisions.accuracy()).c_str());
    sum_initial += initial;
    sum_final += final_;
    accepted += total.accepted;
    wrong += total.accepted_wrong;
    offered += total.stream;
    nlohmann::json s;
    s["labelled"] = total.labelled;
    s["stream"] = total.stream;
    s["accepted"] = total.accepted;
    s["accepted_wrong"] = total.accepted_wrong;
    s["unknown"] = total.unknown;
    s["stream_accuracy"] = total.decisions.accuracy();
    s["accuracy_labelled_only"] = initial;
    s["accuracy"] = final_;
    s["test"] = usable;
    js["AS" + std::to_string(subset)] = s;
  }
  std::printf("  mean labelled only %6s, after self-training %6s; %zu of %zu learned, %zu wrong\n",
              pct(sum_initial / 3).c_str(), pct(sum_final / 3).c_str(), accepted, offered, wrong);
  js["mean_labelled_only"] = sum_initial / 3;
  js["mean"] = sum_final / 3;
  js["gate"] = {
      {"min_margin", o.gate.min_margin},
      {"min_relative_margin", o.gate.min_relative_margin},
      {"max_distance", std::isfinite(o.gate.max_distance) ? nlohmann::json(o.gate.max_distance)
                                                          : nlohmann::json("inf")}};
  nlohmann::json subjects = o.labelled_subjects;
  js["labelled_subjects"] = subjects;
  return js;
}

// Unknown detection's evidence: every class of every subset left out in turn (see
// collect_unknown_samples), over the --loso folds or the protocol's split; the share of known
// sequences found unknown and of novel ones found unknown at thresholds of either criterion.
nlohmann::json run_msr_unknown(const EvalOptions& o, const std::vector<msr::DatasetEntry>& entries,
                               std::map<std::string, std::size_t>& index,
                               const std::vector<std::optional<Sequence>>& seqs,
                               const EvalConfig& cfg) {
  UnknownSamples u;
  for (int subset = 1; subset <= 3; ++subset) {
    std::vector<MsrSplit> splits;
    if (o.loso)
      splits = msr_leave_one_subject_out(entries, subset);
    else
      splits.push_back(msr_cross_subject(entries, subset));
    for (const MsrSplit& split : splits) {
      std::vector<Sequence> train, test;
      for (const auto& e : split.train)
        if (auto& s = seqs[index[e.id.stem()]]) train.push_back(*s);
      for (const auto& e : split.test)
        if (auto& s = seqs[index[e.id.stem()]]) test.push_back(*s);
      collect_unknown_samples(train, test, cfg, msr::layout(2), u);
    }
  }
  auto above = [](const std::vector<double>& v, double t) {
    std::size_t n = 0;
    for (double x : v) n += x > t;
    return v.empty() ? 0.0 : double(n) / double(v.size());
  };
  nlohmann::json js;
  std::printf("  %zu known and %zu novel test sequences (each class left out in turn)\n",
              u.known_distance.size(), u.novel_distance.size());
  std::printf("  %-28s %-12s %s\n", "threshold", "known: unk.", "novel: unk.");
  for (double t : {0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0}) {
    const double fa = above(u.known_distance, t), hit = above(u.novel_distance, t);
    std::printf("  distance_relative > %-7g %6s       %6s\n", t, pct(fa).c_str(), pct(hit).c_str());
    js["distance"].push_back({{"threshold", t}, {"known_unknown", fa}, {"novel_unknown", hit}});
  }
  for (double t : {2.0, 3.0, 5.0, 10.0, 20.0}) {
    const double fa = above(u.known_recon, t), hit = above(u.novel_recon, t);
    std::printf("  recon_relative > %-10g %6s       %6s\n", t, pct(fa).c_str(), pct(hit).c_str());
    js["recon"].push_back({{"threshold", t}, {"known_unknown", fa}, {"novel_unknown", hit}});
  }
  // The configuration's own criteria together, as classify() applies them.
  auto flagged = [&](const std::vector<double>& d, const std::vector<double>& r) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < d.size(); ++i)
      n += (cfg.model.unknown_distance.value > 0 && d[i] > cfg.model.unknown_distance.value) ||
           (cfg.model.unknown.value > 0 && r[i] > cfg.model.unknown.value);
    return d.empty() ? 0.0 : double(n) / double(d.size());
  };
  const double fa = flagged(u.known_distance, u.known_recon),
               hit = flagged(u.novel_distance, u.novel_recon);
  std::printf("  this configuration (distance > %g or recon > %g): known %s, novel %s unknown\n",
              cfg.model.unknown_distance.value, cfg.model.unknown.value, pct(fa).c_str(),
              pct(hit).c_str());
  js["configured"] = {{"unknown_distance", cfg.model.unknown_distance.value},
                      {"unknown_recon", cfg.model.unknown.value},
                      {"known_unknown", fa},
                      {"novel_unknown", hit}};
  return js;
}

void run_msr(const EvalOptions& o) {
  const std::vector<MsrItem> items = read_msr(o.dir, o.loso);
  const Layout& layout = msr::layout(2);
  std::vector<msr::DatasetEntry> entries;
  for (const MsrItem& it : items) entries.push_back(it.entry);
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < items.size(); ++i) index[items[i].entry.id.stem()] = i;

  nlohmann::json j;
  j["dataset"] = "MSR Action3D (Li, Zhang & Liu, CVPR workshops 2010), 2D joints";
  j["protocol"] = o.loso ? "leave-one-subject-out among the training subjects 1,3,5,7,9"
                         : "cross-subject: subjects 1,3,5,7,9 train, 2,4,6,8,10 test";
  j["files"] = items.size();
  for (SampleSpace space : spaces_of(o.space.empty() ? "spatial" : o.space)) {
    const EvalConfig cfg = make_config(o, layout, space);
    // Every sequence prepared once per configuration.
    std::vector<std::optional<Sequence>> seqs(items.size());
    nlohmann::json dropped = nlohmann::json::array();
    for (std::size_t i = 0; i < items.size(); ++i) {
      const std::string stem = items[i].entry.id.stem();
      // Leave-one-subject-out never looks at the test subjects.
      if (o.loso && !msr::is_train_subject(items[i].entry.id.subject)) continue;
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
      if (space == spaces_of(o.space.empty() ? "spatial" : o.space).front())
        std::cerr << "mimic: note: " << d["sequence"].get<std::string>() << " dropped ("
                  << d["reason"].get<std::string>() << ")\n";
    std::printf("%s (k %d, %s; %s):\n", to_string(space).c_str(), cfg.model.k,
                to_string(cfg.model.classify_by).c_str(), describe(cfg.prepare).c_str());
    if (o.self_train) {
      j["spaces"][to_string(space)]["self_train"] = run_msr_self_train(o, items, seqs, cfg);
      continue;
    }
    if (o.unknown_analysis) {
      j["spaces"][to_string(space)]["unknown"] = run_msr_unknown(o, entries, index, seqs, cfg);
      continue;
    }
    nlohmann::json js;
    nlohmann::json decisions = nlohmann::json::array();
    double sum = 0, sum_all = 0;
    for (int subset = 1; subset <= 3; ++subset) {
      // The protocol's split, or (--loso) the five leave-one-subject-out folds of its training
      // subjects, whose results are summed.
      std::vector<MsrSplit> splits;
      if (o.loso)
        splits = msr_leave_one_subject_out(entries, subset);
      else
        splits.push_back(msr_cross_subject(entries, subset));
      EvalResult r;
      std::size_t subset_train = 0, subset_test = 0, usable = 0, unknown = 0;
      for (const MsrSplit& split : splits) {
        std::vector<Sequence> train, test;
        for (const auto& e : split.train)
          if (auto& s = seqs[index[e.id.stem()]]) train.push_back(*s);
        for (const auto& e : split.test)
          if (auto& s = seqs[index[e.id.stem()]]) test.push_back(*s);
        if (o.mirror_test) {  // left-handed performers, simulated: every test sequence mirrored
          const std::vector<std::size_t> map = mirror_map(layout);
          const auto root = layout.index_of(cfg.prepare.normalise.root);
          for (Sequence& t : test)
            t.X = mirror_sequence(t.X, layout.dims(), map, root ? int(*root) : -1);
        }
        Progress progress(to_string(space) + " AS" + std::to_string(subset),
                          train.size() + test.size());
        const EvalResult fold = evaluate(train, test, cfg, layout,
                                         [&](std::size_t d, std::size_t) { progress.update(d); });
        progress.finish();
        r.confusion.add(fold.confusion);
        std::size_t t = 0;
        for (const auto& e : split.test)
          if (seqs[index[e.id.stem()]]) {
            const Classification& c = fold.decisions[t++];
            decisions.push_back({{"sequence", e.id.stem()},
                                 {"subset", subset},
                                 {"truth", std::string(msr::action_label(e.id.action))},
                                 {"label", c.label},
                                 {"unknown", c.unknown},
                                 {"mirrored", c.mirrored},
                                 {"distance", c.distance},
                                 {"margin", std::isfinite(c.margin) ? nlohmann::json(c.margin)
                                                                    : nlohmann::json("inf")}});
            unknown += c.unknown;
          }
        r.train += fold.train;
        r.test += fold.test;
        r.k = fold.k;
        subset_train += split.train.size();
        subset_test += split.test.size();
        // Test sequences of the subset that could not be prepared count as errors (the all-zero
        // file excepted: it holds no data at all).
        for (const auto& e : split.test) usable += items[index[e.id.stem()]].all_zero ? 0 : 1;
      }
      std::printf("  AS%d  %6s  (%zu of %zu test sequences; %zu train; %zu + %zu in the subset)\n",
                  subset, pct(r.confusion.accuracy()).c_str(), r.confusion.correct(), r.test,
                  r.train, subset_train, subset_test);
      const double all = usable ? double(r.confusion.correct()) / double(usable) : 0.0;
      std::printf(
          "        %6s  counting the %zu dropped test sequences as errors; %zu found "
          "unknown\n",
          pct(all).c_str(), usable - r.test, unknown);
      sum += r.confusion.accuracy();
      sum_all += all;
      nlohmann::json s = describe(r);
      s["subset_train"] = subset_train;
      s["subset_test"] = subset_test;
      s["accuracy_dropped_as_errors"] = all;
      s["unknown"] = unknown;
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
    js["decisions"] = decisions;
    js["k"] = cfg.model.k;
    js["frames"] = cfg.prepare.frames;
    js["classify_by"] = to_string(cfg.model.classify_by);
    js["preparation"] = describe(cfg.prepare);
    js["warp"] = {{"window", cfg.model.warp.window},
                  {"velocity", cfg.model.warp.velocity},
                  {"displacement", cfg.model.warp.displacement},
                  {"mirror", cfg.model.warp.mirror},
                  {"shortlist_rows", cfg.model.warp.shortlist_rows},
                  {"shortlist_classes", cfg.model.warp.shortlist_classes}};
    js["store_per_class"] = cfg.model.store_per_class;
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
  s->add_option("--space", m->space, "spatial, spatiotemporal or both (default spatial)")
      ->check(CLI::IsMember({"spatial", "spatiotemporal", "both"}));
  s->add_flag("--loso", m->loso,
              "Leave-one-subject-out among the training subjects 1, 3, 5, 7, 9 only (the test "
              "subjects are not read): how the defaults were chosen");
  s->add_flag("--self-train", m->self_train,
              "The paper's scenario: the --labelled-subjects are learned with labels, the other "
              "training subjects arrive unlabelled and are self-trained under the gate, then the "
              "test subjects (with --loso: each unlabelled training subject in turn) are "
              "classified");
  s->add_option("--labelled-subjects", m->labelled_subjects,
                "--self-train: training subjects whose sequences are labelled")
      ->capture_default_str()
      ->check(CLI::IsMember({1, 3, 5, 7, 9}));
  m->gate = default_gate();
  s->add_option("--gate-min-relative-margin", m->gate.min_relative_margin,
                "--self-train: learn a decision only when its margin is at least this fraction of "
                "the runner-up's distance")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  s->add_option("--gate-min-margin", m->gate.min_margin, "--self-train: minimum absolute margin")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  s->add_flag("--unknown-analysis", m->unknown_analysis,
              "How well unknown behaviours are found: each class left out of training in turn");
  s->add_flag("--mirror-test", m->mirror_test,
              "Mirror every test sequence left to right (left-handed performers, simulated)");
  add_common(s, *m, d);
  add_quiet_flag(s);
  s->callback([m] { run_msr(*m); });
});

}  // namespace mimic::cli
