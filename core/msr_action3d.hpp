// MSR Action3D skeletons with 2D screen coordinates (W. Li, Z. Zhang, Z. Liu, "Action Recognition
// Based on A Bag of 3D Points", CVPR Workshop on Human Communicative Behavior Analysis, 2010): the
// dataset's file list, its 20-joint layout, the action subsets of the paper, and a reader that
// turns one aAA_sSS_eEE_skeleton.txt into a MarkerFile (docs/formats.md, "MSR Action3D import").
//
// Each skeleton file holds 20 lines per frame, one per joint, of 4 numbers "u v d c": pixel column
// and row in the 320x240 depth image (v grows downwards), depth (about z_mm / 4) and the tracker's
// confidence 0..1. Glitches handled (all from the dataset's README):
//   - a joint with u = v = 0 was not tracked: it becomes a missing marker;
//   - a coordinate far outside the image (v = 2.14748e+009, an integer overflow, in 85 rows)
//   becomes a
//     missing marker: accepted are -W <= u <= 2W and -H <= v <= 2H (kMaxOutside frames of slack,
//     because feet are often projected below the image: v up to 383 is seen);
//   - a file whose every value is zero (a13_s09_e02) is flagged (SkeletonStats::all_zero) and read
//     as frames whose markers are all missing.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/layout_file.hpp"
#include "core/marker_csv.hpp"
#include "core/markers.hpp"

namespace mimic::msr {

inline constexpr int kActions = 20;
inline constexpr int kSubjects = 10;
inline constexpr std::size_t kJoints = 20;
inline constexpr double kFps = 15.0;  // "about 15 fps" per the original paper
inline constexpr int kWidth = 320;
inline constexpr int kHeight = 240;

// Action subsets AS1..AS3 of Li, Zhang & Liu 2010 (action numbers 1..20).
inline constexpr std::array<int, 8> kAS1{2, 3, 5, 6, 10, 13, 18, 20};
inline constexpr std::array<int, 8> kAS2{1, 4, 7, 8, 9, 11, 12, 14};
inline constexpr std::array<int, 8> kAS3{6, 14, 15, 16, 17, 18, 19, 20};
// Subset k = 1, 2, 3; throws mimic::Error otherwise.
std::span<const int> action_subset(int k);
// Cross-subject protocol of the same paper: odd subjects train, even subjects test.
inline constexpr std::array<int, 5> kTrainSubjects{1, 3, 5, 7, 9};
inline constexpr std::array<int, 5> kTestSubjects{2, 4, 6, 8, 10};
inline constexpr bool is_train_subject(int subject) { return subject % 2 == 1; }

// The joints in file order, named by the subject's body side: l_shoulder, r_shoulder, neck, spine,
// l_hip, r_hip, hip_c, l_elbow, r_elbow, l_wrist, r_wrist, l_hand, r_hand, l_knee, r_knee, l_ankle,
// r_ankle, l_foot, r_foot, head. Bones from the dataset's drawskt.m.
// dims 2: (u, v). dims 3: (u, v, d), d the depth column.
const Layout& layout(int dims = 2);

// Action 1..20 as a label slug ("high_arm_wave", ..., "pick_up_and_throw") and as the README's
// words ("high arm wave"); throws mimic::Error outside 1..20.
std::string_view action_label(int action);
std::string_view action_title(int action);
// The action number of a label slug, if it is one.
std::optional<int> action_of_label(std::string_view label);

// One sequence of the dataset: aAA_sSS_eEE.
struct SequenceId {
  int action = 0;            // 1..20
  int subject = 0;           // 1..10
  int repetition = 0;        // 1..3
  std::string stem() const;  // "a01_s02_e03"
  bool operator==(const SequenceId&) const = default;
  auto operator<=>(const SequenceId&) const = default;
};
// "a01_s02_e03_skeleton.txt" (or a path ending in it) -> {1, 2, 3}; nullopt for any other name.
std::optional<SequenceId> parse_file_name(std::string_view file_name);

struct DatasetEntry {
  SequenceId id;
  std::string path;
  // Listed in files_used_in_cvpr12_paper.txt (556 "clean" sequences); false when that file is
  // absent from the folder.
  bool in_cvpr12_list = false;
};
// Every aAA_sSS_eEE_skeleton.txt in `dir`, sorted by (action, subject, repetition). Other files are
// ignored. Throws mimic::Error when the folder cannot be read or holds no skeleton file.
std::vector<DatasetEntry> list_dataset(const std::string& dir);

// What reading one skeleton file found.
struct SkeletonStats {
  std::size_t frames = 0;
  std::size_t markers_missing = 0;  // untracked + out_of_frame
  std::size_t untracked = 0;        // joints with u = v = 0
  std::size_t out_of_frame = 0;     // joints with a coordinate beyond the slack (overflow values)
  bool all_zero = false;            // every number in the file is 0
};

struct SkeletonFile {
  MarkerFile file;
  SkeletonStats stats;
};

// Parses the text of one skeleton file. `source` names it in errors (mimic::ParseError with
// line:column for a line that is not 4 numbers, a non-finite number, a confidence outside [0, 1],
// a depth out of [0, 1e5], or a line count that is not a positive multiple of 20). When `id` is
// given, frames are labelled with the action's slug and the header carries the metadata
// (dataset, sequence, action, action_name, subject, repetition, and glitch: all-zero).
SkeletonFile parse_skeleton(std::string_view text, const std::string& source,
                            const std::optional<SequenceId>& id, int dims = 2);
// Reads a file; the id comes from its name when it follows the dataset's naming.
SkeletonFile read_skeleton_file(const std::string& path, int dims = 2);

// The figure standing at rest as the dataset's own skeletons show it, for the imported layout
// file's rest pose (core/layout_file.hpp): per sequence its first frame with every joint tracked,
// turned into a camera's view (x = -u: the dataset's images are mirrored, the subject's right at
// larger u; the rest pose has the figure's left at larger x), put with the hip centre at x = 0
// and the lower foot at y = 0, in units of the height from the lower foot to the head joint; per
// joint the median over the sequences added. The subjects start their actions standing with
// their arms down, so the first frames are that rest.
class RestPoseFinder {
 public:
  // A sequence of the 20-joint layout (dims 2 or 3; u, v used). A sequence without a frame of
  // every joint tracked, or whose head is not above its feet there, adds nothing.
  void add(const MarkerFile& file);
  std::size_t sequences() const { return poses_.size(); }
  // Empty when nothing was added.
  RestPose pose() const;

 private:
  std::vector<std::array<std::array<double, 2>, kJoints>> poses_;
};

}  // namespace mimic::msr
