// mimic import msr-action3d DIR -o OUT [--json FILE] [--depth]: converts the MSR Action3D 2D
// skeletons (Li, Zhang & Liu, CVPR workshops 2010) into marker files, one per sequence, plus the
// 20-joint layout file (docs/formats.md, "MSR Action3D import").
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/atomic_batch.hpp"
#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/layout_file.hpp"
#include "core/marker_csv.hpp"
#include "core/msr_action3d.hpp"
#include "pipelines/cli/command.hpp"

namespace mimic::cli {

namespace {

struct ImportOptions {
  std::string dir;
  std::string out;
  std::string json;
  bool depth = false;
};

constexpr const char* kLayoutFileName = "msr-action3d.layout.yaml";

void run_import_msr(const ImportOptions& o) {
  namespace fs = std::filesystem;
  const std::vector<msr::DatasetEntry> entries = msr::list_dataset(o.dir);
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (!fs::is_directory(o.out))
    throw Error(o.out + ": cannot create the output folder" +
                (ec ? ": " + ec.message() : std::string()));
  const int dims = o.depth ? 3 : 2;
  const Layout& layout = msr::layout(dims);
  const std::string layout_path = (fs::path(o.out) / kLayoutFileName).string();
  // Every output is written atomically, with one disk sync for the lot (commit() below).
  AtomicFileBatch batch;
  msr::RestPoseFinder rest;

  nlohmann::json seqs = nlohmann::json::array();
  nlohmann::json errors = nlohmann::json::array();
  std::vector<std::string> all_zero;
  std::size_t frames = 0, untracked = 0, out_of_frame = 0, written = 0;
  Progress progress("importing", entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const msr::DatasetEntry& e = entries[i];
    const std::string stem = e.id.stem();
    progress.update(i, stem);
    msr::SkeletonFile s;
    try {
      s = msr::read_skeleton_file(e.path, dims);
    } catch (const Error& err) {
      progress.clear();
      std::cerr << "mimic: error: " << err.what() << "\n";
      errors.push_back(err.what());
      continue;
    }
    rest.add(s.file);
    s.file.header.meta.emplace_back("cvpr12_list", e.in_cvpr12_list ? "yes" : "no");
    s.file.header.meta.emplace_back("layout_file", kLayoutFileName);
    const std::string out_path = (fs::path(o.out) / (stem + ".csv")).string();
    batch.add(out_path, marker_csv(s.file));
    ++written;
    frames += s.stats.frames;
    untracked += s.stats.untracked;
    out_of_frame += s.stats.out_of_frame;
    if (s.stats.all_zero) all_zero.push_back(stem);
    seqs.push_back({{"sequence", stem},
                    {"file", out_path},
                    {"action", e.id.action},
                    {"label", msr::action_label(e.id.action)},
                    {"subject", e.id.subject},
                    {"repetition", e.id.repetition},
                    {"cvpr12_list", e.in_cvpr12_list},
                    {"frames", s.stats.frames},
                    {"missing", s.stats.markers_missing},
                    {"untracked", s.stats.untracked},
                    {"out_of_frame", s.stats.out_of_frame},
                    {"all_zero", s.stats.all_zero}});
  }
  // The layout, with the figure at rest as the sequences' first frames show it.
  const RestPose rest_pose = rest.pose();
  batch.add(
      layout_path,
      "# MSR Action3D skeleton, 20 joints in file order, named by the subject's body side;\n"
      "# bones from the dataset's drawskt.m. Coordinates: u (pixel column), v (pixel row, down)" +
          std::string(o.depth ? ", d (depth, about z_mm/4)" : "") +
          " in the 320x240 depth image.\n" +
          (rest_pose.empty()
               ? std::string()
               : "# rest: the figure standing at rest facing the camera (its left at larger x, so\n"
                 "# u mirrored), hip centre at x 0, lower foot at y 0, y down, in units of the\n"
                 "# height from the foot to the head joint; per joint the median over the first\n"
                 "# fully tracked frame of " +
                     std::to_string(rest.sequences()) + " sequences.\n") +
          "# Data: W. Li, Z. Zhang, Z. Liu, \"Action Recognition Based on A Bag of 3D Points\",\n"
          "# CVPR Workshop on Human Communicative Behavior Analysis, 2010.\n" +
          layout_yaml(layout, rest_pose));
  progress.update(entries.size(), "syncing to disk");
  batch.commit();
  progress.finish();

  const std::size_t missing = untracked + out_of_frame;
  const std::size_t values = frames * msr::kJoints;
  char pct[32];
  std::snprintf(pct, sizeof pct, "%.2f", values ? 100.0 * double(missing) / double(values) : 0.0);
  char minutes[32];
  std::snprintf(minutes, sizeof minutes, "%.1f", double(frames) / msr::kFps / 60.0);
  std::cout << "msr-action3d: " << entries.size() << " input files, " << written
            << " marker files written to " << o.out << ", " << errors.size() << " failed\n"
            << "  frames: " << frames << " (" << minutes << " min at " << msr::kFps << " fps)\n"
            << "  missing markers: " << missing << " of " << values << " (" << pct
            << "%): " << untracked << " untracked (u = v = 0), " << out_of_frame
            << " out of the frame (overflowed values)\n"
            << "  all-zero sequences (written, every marker missing):";
  if (all_zero.empty()) std::cout << " none";
  for (const std::string& z : all_zero) std::cout << " " << z;
  std::cout << "\n  layout: " << layout_path << " (" << layout.size() << " joints, "
            << layout.bones().size() << " bones, " << dims << "D, "
            << (rest_pose.empty()
                    ? std::string("no rest pose: no fully tracked standing frame")
                    : "rest pose from " + std::to_string(rest.sequences()) + " sequences")
            << ")\n";

  if (!o.json.empty()) {
    nlohmann::json j = {{"dataset_dir", o.dir},
                        {"output_dir", o.out},
                        {"layout_file", layout_path},
                        {"rest_pose_sequences", rest.sequences()},
                        {"dims", dims},
                        {"fps", msr::kFps},
                        {"input_files", entries.size()},
                        {"written", written},
                        {"failed", errors.size()},
                        {"frames", frames},
                        {"marker_values", values},
                        {"missing", missing},
                        {"untracked", untracked},
                        {"out_of_frame", out_of_frame},
                        {"all_zero", all_zero},
                        {"errors", errors},
                        {"sequences", seqs}};
    write_file_atomically(o.json, j.dump(2) + "\n");
  }
  if (!errors.empty())
    throw Error("msr-action3d: " + std::to_string(errors.size()) + " of " +
                std::to_string(entries.size()) + " input files could not be read (see above)");
  set_exit(0);
}

}  // namespace

MIMIC_COMMAND(20, [](CLI::App& root) {
  CLI::App& imp = group(root, "import", "Convert recorded datasets into marker files");
  CLI::App* msr_cmd =
      imp.add_subcommand("msr-action3d", "Convert MSR Action3D 2D skeletons into marker files");
  msr_cmd->footer(
      "Converts the MSR Action3D 2D skeletons (aAA_sSS_eEE_skeleton.txt; Li, Zhang & Liu, CVPR "
      "workshops 2010) into one marker file per sequence (OUT/aAA_sSS_eEE.csv, labelled with the "
      "action name) and the 20-joint layout file OUT/msr-action3d.layout.yaml. Untracked joints "
      "(u = v = 0) and overflowed values become missing markers; the all-zero sequence is written "
      "(every marker missing) and flagged. Prints a summary (files, frames, missing markers); exit "
      "status 0 when every input file was converted, 1 otherwise, 2 on a usage error.");
  auto o = std::make_shared<ImportOptions>();
  msr_cmd->add_option("DIR", o->dir, "Folder with the skeleton files")->required();
  msr_cmd->add_option("-o,--output", o->out, "Output folder (created if absent)")->required();
  msr_cmd->add_option("--json", o->json, "Also write the summary as JSON to this file");
  msr_cmd->add_flag("--depth", o->depth,
                    "Keep the depth column as a third coordinate (3D layout u, v, d)");
  add_quiet_flag(msr_cmd);
  msr_cmd->callback([o] { run_import_msr(*o); });
});

}  // namespace mimic::cli
