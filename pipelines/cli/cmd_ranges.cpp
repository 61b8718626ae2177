// mimic ranges from-markers FILE.csv -o FILE.ranges [--json FILE]: the labelled time ranges of a
// labelled marker CSV (docs/formats.md, "Making a ranges file"), for seqbuffer's ranges-location
// (pipelines/train-video.yaml) when the video the CSV was tracked or rendered from has no labels.
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/label_ranges.hpp"
#include "core/marker_csv.hpp"
#include "pipelines/cli/command.hpp"

namespace mimic::cli {

namespace {

struct FromMarkersOptions {
  std::string input, output, json;
};

std::string seconds(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

void run_from_markers(const FromMarkersOptions& o) {
  const MarkerFile f = read_marker_file(o.input);
  const std::vector<LabelRange> ranges = label_ranges_from_frames(f.frames, f.header.fps);
  std::size_t unlabelled = 0;
  for (const Frame& fr : f.frames) unlabelled += fr.label.empty();
  if (ranges.empty())
    throw Error(o.input + ": no labelled frames (the label column is empty in all " +
                std::to_string(f.frames.size()) +
                " rows): nothing to write; label the CSV, or write the ranges by hand "
                "(docs/formats.md, \"Making a ranges file\")");
  std::map<std::string, std::size_t> per_label;
  std::map<std::string, double> seconds_per_label;
  for (const LabelRange& r : ranges) {
    ++per_label[r.label];
    seconds_per_label[r.label] += r.end - r.start;
  }
  const std::string text = label_ranges_text(
      ranges, "labelled time ranges of " + o.input + " (mimic ranges from-markers)");
  // What was written must read back as the same ranges (parse_label_ranges' rules).
  const std::vector<LabelRange> back = parse_label_ranges(text, o.output);
  if (back.size() != ranges.size()) throw Error("internal: the ranges do not read back");
  if (o.output == "-")
    std::cout << text;
  else
    write_file_atomically(o.output, text);

  std::ostream& info = o.output == "-" ? std::cerr : std::cout;
  info << o.input << ": " << ranges.size() << (ranges.size() == 1 ? " range" : " ranges")
       << " from " << seconds(ranges.front().start) << " to " << seconds(ranges.back().end)
       << " s:";
  bool first = true;
  for (const auto& [label, n] : per_label) {
    info << (first ? " " : ", ") << label << " x" << n;
    first = false;
  }
  if (unlabelled) info << "; " << unlabelled << " unlabelled frames in no range";
  if (o.output != "-") info << " -> " << o.output;
  info << "\n";

  if (!o.json.empty()) {
    nlohmann::json j;
    j["input"] = o.input;
    j["output"] = o.output;
    j["frames"] = f.frames.size();
    j["unlabelled_frames"] = unlabelled;
    j["fps"] = f.header.fps;
    j["ranges"] = nlohmann::json::array();
    for (const LabelRange& r : ranges)
      j["ranges"].push_back({{"start", r.start}, {"end", r.end}, {"label", r.label}});
    nlohmann::json labels = nlohmann::json::object();
    for (const auto& [label, n] : per_label)
      labels[label] = {{"ranges", n}, {"seconds", seconds_per_label[label]}};
    j["labels"] = labels;
    write_file_atomically(o.json, j.dump(2) + "\n");
  }
}

}  // namespace

MIMIC_COMMAND(35, [](CLI::App& root) {
  CLI::App& ranges = group(root, "ranges", "Labelled time ranges files (docs/formats.md)");
  auto o = std::make_shared<FromMarkersOptions>();
  CLI::App* fm = ranges.add_subcommand(
      "from-markers", "Write the labelled time ranges of a labelled marker CSV (a ranges file)");
  fm->footer(
      "One range per run of frames with the same label (a rest label included: seqbuffer drops "
      "it); unlabelled frames are in no range. Boundaries lie halfway between frames, so the "
      "ranges label the same frames of a video made with the CSV even when its timestamps are "
      "rounded. Exit status 0 written, 1 unreadable or unlabelled input, 2 usage.");
  fm->add_option("FILE", o->input, "Labelled marker CSV (markerenc meta=truth, mimic import, ...)")
      ->required();
  fm->add_option("-o,--output", o->output, "The ranges file to write ('-': stdout)")->required();
  fm->add_option("--json", o->json, "Also write the ranges and counts per label as JSON");
  fm->callback([o] { run_from_markers(*o); });
});

}  // namespace mimic::cli
