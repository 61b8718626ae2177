// mimic model show FILE [--json FILE]: what a model file holds.
// mimic model merge A B -o C: the exact merge of two models learned on different streams.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "base/atomic_file.hpp"
#include "base/container.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"
#include "core/ipca.hpp"
#include "core/lda.hpp"
#include "core/preparation.hpp"
#include "pipelines/cli/command.hpp"

namespace mimic::cli {

namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

nlohmann::json describe(IncrementalPca& m, const std::string& path) {
  const Config& c = m.config();
  nlohmann::json j;
  j["file"] = path;
  j["kind"] = "model";
  j["bytes"] = std::filesystem::file_size(path);
  // The file's container version and records as they are on disk (the model loaded, so they are
  // ones this mimic reads).
  {
    const std::string bytes = read_file(path, kModelFileKind);
    const Container file =
        Container::parse(bytes, "MIMICPCA", "model file", path, {"PCA ", "WARP", "PREP"}, "PCA ");
    j["container_version"] = file.version();
    nlohmann::json records = nlohmann::json::object();
    for (const auto& r : file.records()) records[r.tag] = r.version;
    j["records"] = records;
    j["format_version"] = records.value("PCA ", 0);  // the model record's version
  }
  j["space"] = to_string(c.space);
  j["method"] = to_string(c.method);
  j["solver"] = m.rows() == 0 ? to_string(c.solver) : (m.exact() ? "exact" : "truncated");
  j["lazy"] = c.lazy;
  j["keep_coefficients"] = c.keep_coefficients;
  j["rows"] = m.rows();
  j["cols"] = m.cols();
  j["frames"] = m.frames();
  j["dimension"] = m.dimension();
  j["k"] = m.k();
  j["k_initial"] = c.k;
  j["k_max"] = m.k_max();
  j["criterion"] = to_string(c.criterion);
  j["sample_threshold"] = {{"value", c.sample_threshold.value},
                           {"relative", c.sample_threshold.relative}};
  j["total_threshold"] = {{"value", c.total_threshold.value},
                          {"relative", c.total_threshold.relative}};
  j["unknown_threshold"] = {{"value", c.unknown.value}, {"relative", c.unknown.relative}};
  j["forgetting"] = c.forgetting;
  j["store_per_class"] = c.store_per_class;
  j["classify_by"] = to_string(c.classify_by);
  j["warp"] = {{"window", c.warp.window},
               {"velocity", c.warp.velocity},
               {"displacement", c.warp.displacement},
               {"mirror", c.warp.mirror},
               {"shortlist_rows", c.warp.shortlist_rows},
               {"shortlist_classes", c.warp.shortlist_classes}};
  j["unknown_distance"] = {{"value", c.unknown_distance.value},
                           {"relative", c.unknown_distance.relative}};
  j["online_update"] = to_string(c.online_update);
  j["total_form"] = to_string(c.total_form);
  if (const auto& p = m.preparation()) {
    nlohmann::json props = nlohmann::json::object();
    for (const auto& [name, value] : seqbuffer_properties(*p)) props[name] = value;
    j["preparation"] = {{"description", mimic::describe(*p)}, {"seqbuffer", props}};
  } else {
    j["preparation"] = nullptr;  // not recorded (a model of an older mimic, or none given)
  }
  j["frozen"] = m.frozen();
  j["updates"] = m.updates();
  j["samples"] = m.samples();
  j["raw_samples"] = m.raw_samples();
  if (!m.layout().empty()) {
    j["layout"] = {{"markers", m.layout().names_string()},
                   {"dims", m.layout().dims()},
                   {"bones", m.layout().bones_string()}};
  }
  nlohmann::json growth = nlohmann::json::array();
  for (const auto& g : m.growth_history())
    growth.push_back({{"update", g.update},
                      {"k_before", g.k_before},
                      {"k_after", g.k_after},
                      {"by_sample", g.by_sample},
                      {"by_total", g.by_total},
                      {"sample_error", g.sample_error},
                      {"total_error", g.total_error}});
  j["growth"] = growth;
  if (m.rows() > 0) {
    const Eigen::VectorXd ev = m.eigenvalues();
    j["eigenvalues"] = std::vector<double>(ev.data(), ev.data() + ev.size());
    j["scatter_trace"] = m.scatter_trace();
    j["optimal_reconstruction_error"] = m.optimal_reconstruction_error(m.k());
    j["method_reconstruction_error"] = m.method_reconstruction_error();
  }
  nlohmann::json classes = nlohmann::json::array();
  for (const auto& cs : m.classes())
    classes.push_back(
        {{"label", cs.label}, {"n", cs.n}, {"trace", cs.trace}, {"stored", cs.stored}});
  j["classes"] = classes;
  return j;
}

void print(const nlohmann::json& j) {
  std::ostringstream o;
  o << "model " << j["file"].get<std::string>() << " (" << j["bytes"].get<std::uint64_t>()
    << " bytes, format version " << j["format_version"].get<int>() << ", records";
  for (const auto& [tag, version] : j["records"].items())
    o << " " << tag << (tag.back() == ' ' ? "" : " ") << "v" << version.get<int>();
  o << ")\n";
  o << "  space       " << j["space"].get<std::string>();
  if (j["rows"].get<std::size_t>() > 0)
    o << ": sample " << j["rows"].get<std::size_t>() << " x " << j["cols"].get<std::size_t>()
      << " (" << j["frames"].get<std::size_t>() << " frames), scatter "
      << j["dimension"].get<std::size_t>() << " x " << j["dimension"].get<std::size_t>();
  o << "\n";
  o << "  method      " << j["method"].get<std::string>() << ", solver "
    << j["solver"].get<std::string>() << (j["lazy"].get<bool>() ? ", lazy" : ", eager")
    << (j["keep_coefficients"].get<bool>() ? "" : ", without coefficients")
    << (j["frozen"].get<bool>() ? ", eigenspace frozen" : "") << "\n";
  o << "  update      " << j["online_update"].get<std::string>() << ", criterion 2 "
    << j["total_form"].get<std::string>() << "\n";
  o << "  classify    " << j["classify_by"].get<std::string>();
  if (j["classify_by"] == "warped-neighbour")
    o << " (window " << num(j["warp"]["window"].get<double>()) << ", velocity "
      << num(j["warp"]["velocity"].get<double>())
      << (j["warp"]["displacement"].get<double>() != 0
              ? ", displacement " + num(j["warp"]["displacement"].get<double>())
              : std::string())
      << (j["warp"]["shortlist_rows"].get<int>() != 0
              ? ", shortlist of " + std::to_string(j["warp"]["shortlist_classes"].get<int>()) +
                    " classes by " + std::to_string(j["warp"]["shortlist_rows"].get<int>()) +
                    " rows"
              : std::string())
      << ", mirror " << num(j["warp"]["mirror"].get<double>()) << "; unknown beyond distance "
      << num(j["unknown_distance"]["value"].get<double>())
      << (j["unknown_distance"]["relative"].get<bool>() ? " x the reference spread" : "") << ")";
  o << "\n";
  o << "  prepared    "
    << (j["preparation"].is_null() ? std::string("not recorded")
                                   : j["preparation"]["description"].get<std::string>())
    << "\n";
  if (j.contains("layout"))
    o << "  layout      " << j["layout"]["markers"].get<std::string>() << " ("
      << j["layout"]["dims"].get<int>() << "D)\n";
  o << "  learned     " << j["updates"].get<std::uint64_t>() << " sequences (weight "
    << num(j["samples"].get<double>()) << ", forgetting " << num(j["forgetting"].get<double>())
    << ")";
  if (j["raw_samples"].get<std::size_t>() > 0)
    o << ", " << j["raw_samples"].get<std::size_t>() << " raw samples kept";
  o << "\n";
  o << "  k           " << j["k"].get<int>() << " (initial " << j["k_initial"].get<int>()
    << ", max " << j["k_max"].get<int>() << "), criterion " << j["criterion"].get<std::string>()
    << "\n";
  for (const auto& g : j["growth"])
    o << "    grew " << g["k_before"].get<int>() << " -> " << g["k_after"].get<int>()
      << " at update " << g["update"].get<std::uint64_t>() << " by "
      << (g["by_sample"].get<bool>()
              ? (g["by_total"].get<bool>() ? "criteria 1 and 2" : "criterion 1")
              : "criterion 2")
      << "\n";
  if (j.contains("eigenvalues")) {
    const auto ev = j["eigenvalues"].get<std::vector<double>>();
    o << "  eigenvalues";
    for (std::size_t i = 0; i < ev.size() && i < 12; ++i) o << " " << num(ev[i]);
    if (ev.size() > 12) o << " ... (" << ev.size() << ")";
    o << "\n";
    const double tr = j["scatter_trace"].get<double>();
    o << "  error       total reconstruction error "
      << num(j["method_reconstruction_error"].get<double>()) << " (batch optimum "
      << num(j["optimal_reconstruction_error"].get<double>()) << ", scatter trace " << num(tr)
      << ")\n";
  }
  o << "  classes     " << j["classes"].size() << "\n";
  for (const auto& c : j["classes"])
    o << "    " << c["label"].get<std::string>() << "  n " << num(c["n"].get<double>())
      << "  trace " << num(c["trace"].get<double>()) << "  stored "
      << c["stored"].get<std::size_t>() << "\n";
  std::cout << o.str();
}

struct ShowOptions {
  std::string file, json;
};
struct MergeOptions {
  std::string a, b, out, json;
};

// An LDA state (lda-synth's model-location): its shape and per-class statistics.
nlohmann::json describe_lda(const LdaModel& m, const std::string& path, std::uint64_t bytes,
                            const std::optional<CheckpointId>& cp) {
  nlohmann::json j;
  j["file"] = path;
  j["kind"] = "lda";
  j["bytes"] = bytes;
  j["space"] = to_string(m.options().space);
  j["keep_scatter"] = m.options().keep_scatter;
  j["rows"] = m.rows();
  j["frames"] = m.frames();
  j["sequences"] = m.n();
  if (cp && cp->generation > 0)
    j["checkpoint"] = {{"generation", cp->generation}, {"lineage", cp->lineage}};
  if (m.layout())
    j["layout"] = {{"markers", m.layout()->names_string()},
                   {"dims", m.layout()->dims()},
                   {"bones", m.layout()->bones_string()}};
  nlohmann::json classes = nlohmann::json::array();
  for (const auto& c : m.class_statistics())
    classes.push_back({{"label", c.label}, {"n", c.n}, {"trace", c.scatter_trace}});
  j["classes"] = classes;
  return j;
}

void print_lda(const nlohmann::json& j) {
  std::ostringstream o;
  o << "LDA state " << j["file"].get<std::string>() << " (" << j["bytes"].get<std::uint64_t>()
    << " bytes)\n";
  o << "  space       " << j["space"].get<std::string>() << ": sample "
    << j["rows"].get<long long>() << " x " << j["frames"].get<long long>() << ", "
    << (j["keep_scatter"].get<bool>() ? "full scatter matrices" : "scatter traces only") << "\n";
  if (j.contains("layout"))
    o << "  layout      " << j["layout"]["markers"].get<std::string>() << " ("
      << j["layout"]["dims"].get<int>() << "D)\n";
  if (j.contains("checkpoint"))
    o << "  checkpoint  generation " << j["checkpoint"]["generation"].get<std::uint64_t>() << "\n";
  o << "  learned     " << j["sequences"].get<std::size_t>() << " sequences\n";
  o << "  classes     " << j["classes"].size() << "\n";
  for (const auto& c : j["classes"])
    o << "    " << c["label"].get<std::string>() << "  n " << c["n"].get<std::size_t>()
      << "  trace " << num(c["trace"].get<double>()) << "\n";
  std::cout << o.str();
}

void run_show(const ShowOptions& o) {
  // The kind of state file is told by its first bytes: an LDA state (container MIMICLDA or the
  // text form of mimic 0.1) or a model.
  const std::string bytes = read_file(o.file, kModelFileKind);
  nlohmann::json j;
  if (bytes.compare(0, 8, "MIMICLDA") == 0 || bytes.compare(0, 10, "mimic-lda ") == 0) {
    j = describe_lda(LdaModel::deserialise(bytes, o.file), o.file, bytes.size(),
                     LdaModel::checkpoint_of(bytes));
    print_lda(j);
  } else {
    IncrementalPca m = IncrementalPca::deserialise(bytes, o.file);
    j = describe(m, o.file);
    print(j);
  }
  if (!o.json.empty()) write_file_atomically(o.json, j.dump(2) + "\n");
}

void run_merge(const MergeOptions& o) {
  IncrementalPca a = IncrementalPca::load(o.a);
  IncrementalPca b = IncrementalPca::load(o.b);
  IncrementalPca m = IncrementalPca::merge(a, b);
  m.save(o.out);
  std::cout << "merged " << o.a << " (" << a.updates() << " sequences) and " << o.b << " ("
            << b.updates() << " sequences) into " << o.out << " (" << m.updates()
            << " sequences, k " << m.k() << ")\n";
  if (!o.json.empty()) write_file_atomically(o.json, describe(m, o.out).dump(2) + "\n");
}

}  // namespace

MIMIC_COMMAND(60, [](CLI::App& root) {
  CLI::App& model = group(root, "model", "Inspect and combine learned models (eigen behaviours)");

  auto show = std::make_shared<ShowOptions>();
  CLI::App* s = model.add_subcommand(
      "show", "Print what a model file (ipca) or an LDA state file (lda-synth) holds");
  s->add_option("file", show->file, "Model or LDA state file")->required();
  s->add_option("--json", show->json, "Also write the description as JSON to this file");
  s->callback([show] { run_show(*show); });

  auto merge = std::make_shared<MergeOptions>();
  CLI::App* mg =
      model.add_subcommand("merge", "Merge two models learned on different streams (exact)");
  mg->add_option("a", merge->a, "First model file")->required();
  mg->add_option("b", merge->b, "Second model file")->required();
  mg->add_option("-o,--output", merge->out, "Merged model file to write")->required();
  mg->add_option("--json", merge->json, "Also write the merged model's description as JSON");
  mg->callback([merge] { run_merge(*merge); });
});

}  // namespace mimic::cli
