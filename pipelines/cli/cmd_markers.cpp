// mimic markers check FILE... [--json FILE]: validates marker stream files (docs/formats.md) and
// says what they hold.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/marker_csv.hpp"
#include "pipelines/cli/command.hpp"

namespace mimic::cli {

namespace {

struct CheckOptions {
  std::vector<std::string> files;
  std::string json;
};

std::string num(double v, int decimals = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  return s;
}

std::string count(std::size_t n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

void run_check(const CheckOptions& o) {
  nlohmann::json report = nlohmann::json::object();
  report["files"] = nlohmann::json::array();
  std::size_t valid = 0, invalid = 0;
  Progress progress("checking", o.files.size());
  for (std::size_t i = 0; i < o.files.size(); ++i) {
    const std::string& path = o.files[i];
    if (o.files.size() > 20) progress.update(i, path);
    nlohmann::json j = {{"path", path}};
    // Streamed: the file is never held in memory (a 65 MB CSV is checked in constant memory).
    MarkerFileHeader header;
    std::map<std::string, std::size_t> labels;
    std::size_t frames = 0, missing = 0, frames_missing = 0;
    double t0 = 0, t1 = 0;
    try {
      header = scan_marker_file(path, [&](Frame&& fr) {
        if (frames == 0) t0 = fr.time;
        t1 = fr.time;
        ++frames;
        ++labels[fr.label];
        const std::size_t m = fr.missing();
        missing += m;
        frames_missing += m > 0;
      });
    } catch (const Error& e) {
      progress.clear();
      ++invalid;
      std::cerr << e.what() << "\n";
      std::cout << path << ": invalid\n";
      j["valid"] = false;
      j["error"] = e.what();
      if (auto* pe = dynamic_cast<const ParseError*>(&e)) {
        j["line"] = pe->line();
        j["column"] = pe->column();
        j["message"] = pe->message();
      }
      report["files"].push_back(j);
      continue;
    }
    ++valid;
    const Layout& l = header.layout;
    const std::size_t values = frames * l.size();
    std::ostringstream line;
    line << path << ": valid, " << count(l.size(), "marker") << " (" << l.dims() << "D, "
         << count(l.bones().size(), "bone") << "), " << count(frames, "frame") << " over "
         << num(t1 - t0) << " s";
    if (header.fps > 0) line << " at " << num(header.fps) << " fps";
    line << ", labels ";
    bool first = true;
    for (const auto& [name, n] : labels) {
      line << (first ? "" : ", ") << (name.empty() ? "(none)" : name) << " x" << n;
      first = false;
    }
    line << ", missing " << missing << " of " << values << " markers ("
         << num(values ? 100.0 * double(missing) / double(values) : 0.0, 2) << "%)";
    if (frames_missing) line << " in " << count(frames_missing, "frame");
    if (auto g = header.get("glitch")) line << ", glitch: " << *g;
    progress.clear();
    std::cout << line.str() << "\n";

    j["valid"] = true;
    j["markers"] = l.size();
    j["dims"] = l.dims();
    j["names"] = l.names();
    j["bones"] = l.bones_string();
    j["fps"] = header.fps;
    j["frames"] = frames;
    j["t_begin"] = t0;
    j["t_end"] = t1;
    j["duration"] = t1 - t0;
    j["labels"] = labels;
    j["missing"] = missing;
    j["marker_values"] = values;
    j["frames_with_missing"] = frames_missing;
    nlohmann::json meta = nlohmann::json::object();
    for (const auto& [k, v] : header.meta) meta[k] = v;
    j["meta"] = meta;
    report["files"].push_back(j);
  }
  progress.finish();
  report["valid"] = valid;
  report["invalid"] = invalid;
  std::cout << o.files.size() << (o.files.size() == 1 ? " file: " : " files: ") << valid
            << " valid, " << invalid << " invalid\n";
  if (!o.json.empty()) write_file_atomically(o.json, report.dump(2) + "\n");
  set_exit(invalid ? 1 : 0);
}

}  // namespace

MIMIC_COMMAND(30, [](CLI::App& root) {
  CLI::App& markers = group(root, "markers", "Marker stream files (CSV, docs/formats.md)");
  CLI::App* check = markers.add_subcommand("check", "Validate marker files and say what they hold");
  check->footer(
      "Prints one line per file: layout, frames, duration, labels and missing markers. Each "
      "invalid file also gets one line 'file:line:column: what was expected' on stderr. Exit "
      "status 0 only when every file is valid, 1 otherwise, 2 on a usage error.");
  auto o = std::make_shared<CheckOptions>();
  check->add_option("FILE", o->files, "Marker CSV files")->required();
  check->add_option("--json", o->json, "Also write the report as JSON to this file");
  add_quiet_flag(check);
  check->callback([o] { run_check(*o); });
});

}  // namespace mimic::cli
