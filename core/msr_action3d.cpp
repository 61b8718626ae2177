#include "core/msr_action3d.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <set>
#include <system_error>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/read_file.hpp"

namespace mimic::msr {

namespace {

constexpr FileKind kMsrListFileKind{"an MSR Action3D file list", 1u << 20};
constexpr FileKind kMsrSkeletonFileKind{"an MSR Action3D skeleton file", 64u << 20};

constexpr std::array<std::string_view, kJoints> kJointNames{
    "l_shoulder", "r_shoulder", "neck",    "spine",   "l_hip",  "r_hip",  "hip_c",
    "l_elbow",    "r_elbow",    "l_wrist", "r_wrist", "l_hand", "r_hand", "l_knee",
    "r_knee",     "l_ankle",    "r_ankle", "l_foot",  "r_foot", "head"};

// drawskt.m, 1-based joint numbers.
constexpr std::array<std::array<int, 2>, 19> kBones{{{20, 3},
                                                     {1, 3},
                                                     {2, 3},
                                                     {1, 8},
                                                     {8, 10},
                                                     {10, 12},
                                                     {2, 9},
                                                     {9, 11},
                                                     {11, 13},
                                                     {3, 4},
                                                     {4, 7},
                                                     {7, 5},
                                                     {7, 6},
                                                     {5, 14},
                                                     {6, 15},
                                                     {14, 16},
                                                     {15, 17},
                                                     {16, 18},
                                                     {17, 19}}};

constexpr std::array<std::string_view, kActions> kLabels{
    "high_arm_wave", "horizontal_arm_wave", "hammer",        "hand_catch",
    "forward_punch", "high_throw",          "draw_x",        "draw_tick",
    "draw_circle",   "hand_clap",           "two_hand_wave", "side_boxing",
    "bend",          "forward_kick",        "side_kick",     "jogging",
    "tennis_swing",  "tennis_serve",        "golf_swing",    "pick_up_and_throw"};

constexpr std::array<std::string_view, kActions> kTitles{
    "high arm wave", "horizontal arm wave", "hammer",        "hand catch",
    "forward punch", "high throw",          "draw x",        "draw tick",
    "draw circle",   "hand clap",           "two hand wave", "side-boxing",
    "bend",          "forward kick",        "side kick",     "jogging",
    "tennis swing",  "tennis serve",        "golf swing",    "pick up & throw"};

constexpr double kMaxDepth = 1e5;

Layout make_layout(int dims) {
  std::vector<std::string> names(kJointNames.begin(), kJointNames.end());
  std::vector<Bone> bones;
  for (const auto& b : kBones) bones.push_back({std::size_t(b[0] - 1), std::size_t(b[1] - 1)});
  return Layout(std::move(names), dims, std::move(bones));
}

bool two_digits(std::string_view s, int& v) {
  if (s.size() != 2 || s[0] < '0' || s[0] > '9' || s[1] < '0' || s[1] > '9') return false;
  v = (s[0] - '0') * 10 + (s[1] - '0');
  return true;
}

std::string two(int v) {
  std::string s = std::to_string(v);
  return s.size() < 2 ? "0" + s : s;
}

}  // namespace

std::span<const int> action_subset(int k) {
  switch (k) {
    case 1:
      return kAS1;
    case 2:
      return kAS2;
    case 3:
      return kAS3;
    default:
      throw Error("msr-action3d: action subsets are AS1, AS2 and AS3, not AS" + std::to_string(k));
  }
}

const Layout& layout(int dims) {
  static const Layout l2 = make_layout(2);
  static const Layout l3 = make_layout(3);
  if (dims == 2) return l2;
  if (dims == 3) return l3;
  throw Error("msr-action3d: dims must be 2 (u, v) or 3 (u, v, depth), not " +
              std::to_string(dims));
}

std::string_view action_label(int action) {
  if (action < 1 || action > kActions)
    throw Error("msr-action3d: actions are 1..20, not " + std::to_string(action));
  return kLabels[std::size_t(action - 1)];
}

std::string_view action_title(int action) {
  if (action < 1 || action > kActions)
    throw Error("msr-action3d: actions are 1..20, not " + std::to_string(action));
  return kTitles[std::size_t(action - 1)];
}

std::optional<int> action_of_label(std::string_view label) {
  for (std::size_t i = 0; i < kLabels.size(); ++i)
    if (kLabels[i] == label) return int(i) + 1;
  return std::nullopt;
}

std::string SequenceId::stem() const {
  return "a" + two(action) + "_s" + two(subject) + "_e" + two(repetition);
}

std::optional<SequenceId> parse_file_name(std::string_view name) {
  if (auto slash = name.rfind('/'); slash != std::string_view::npos) name.remove_prefix(slash + 1);
  // aAA_sSS_eEE_skeleton.txt
  constexpr std::string_view kSuffix = "_skeleton.txt";
  if (name.size() != 11 + kSuffix.size() || name.substr(11) != kSuffix) return std::nullopt;
  if (name[0] != 'a' || name[3] != '_' || name[4] != 's' || name[7] != '_' || name[8] != 'e')
    return std::nullopt;
  SequenceId id;
  if (!two_digits(name.substr(1, 2), id.action) || !two_digits(name.substr(5, 2), id.subject) ||
      !two_digits(name.substr(9, 2), id.repetition))
    return std::nullopt;
  if (id.action < 1 || id.action > kActions || id.subject < 1 || id.subject > kSubjects ||
      id.repetition < 1 || id.repetition > 9)
    return std::nullopt;
  return id;
}

std::vector<DatasetEntry> list_dataset(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw Error(dir + ": not a folder (expected the MSR Action3D skeleton files)");
  std::vector<DatasetEntry> out;
  fs::directory_iterator it(dir, ec), end;
  if (ec) throw Error(dir + ": cannot list: " + ec.message());
  for (; it != end; it.increment(ec)) {
    if (ec) throw Error(dir + ": cannot list: " + ec.message());
    const std::string name = it->path().filename().string();
    if (auto id = parse_file_name(name)) out.push_back({*id, it->path().string(), false});
  }
  if (out.empty())
    throw Error(dir + ": no aAA_sSS_eEE_skeleton.txt file (is this the MSR Action3D folder?)");
  std::sort(out.begin(), out.end(),
            [](const DatasetEntry& a, const DatasetEntry& b) { return a.id < b.id; });
  const fs::path list = fs::path(dir) / "files_used_in_cvpr12_paper.txt";
  if (fs::exists(list, ec)) {
    std::set<std::string> stems;
    const std::string text = read_file(list.string(), kMsrListFileKind);
    std::size_t start = 0;
    while (start < text.size()) {
      std::size_t nl = text.find('\n', start);
      if (nl == std::string::npos) nl = text.size();
      std::string_view l(text.data() + start, nl - start);
      while (!l.empty() && (l.back() == '\r' || l.back() == ' ' || l.back() == '\t'))
        l.remove_suffix(1);
      while (!l.empty() && (l.front() == ' ' || l.front() == '\t')) l.remove_prefix(1);
      if (!l.empty()) stems.emplace(l);
      start = nl + 1;
    }
    for (DatasetEntry& e : out) e.in_cvpr12_list = stems.count(e.id.stem()) > 0;
  }
  return out;
}

SkeletonFile parse_skeleton(std::string_view text, const std::string& source,
                            const std::optional<SequenceId>& id, int dims) {
  const Layout& l = layout(dims);
  SkeletonFile out;
  out.file.header.layout = l;
  out.file.header.fps = kFps;
  const std::string label = id ? std::string(action_label(id->action)) : std::string();
  if (text.empty()) throw ParseError(source, 1, 1, "empty skeleton file");

  bool all_zero = true;
  std::size_t line_no = 0, joint = 0;
  Frame frame(l.size());
  std::size_t start = 0;
  SkeletonStats& st = out.stats;
  while (start < text.size()) {
    std::size_t nl = text.find('\n', start);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = text.substr(start, nl - start);
    start = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    double v[4];
    std::size_t i = 0;
    for (int k = 0; k < 4; ++k) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      static const char* const what[] = {"u (pixel column)", "v (pixel row)", "d (depth)",
                                         "c (confidence)"};
      if (i == line.size())
        throw ParseError(source, line_no, i + 1,
                         std::string("expected 4 numbers 'u v d c', found ") + std::to_string(k) +
                             "; missing " + what[k]);
      const char* b = line.data() + i;
      std::size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      auto r = std::from_chars(b, line.data() + j, v[k], std::chars_format::general);
      if (r.ec != std::errc() || r.ptr != line.data() + j || !std::isfinite(v[k]))
        throw ParseError(source, line_no, i + 1,
                         std::string("expected a finite number for ") + what[k] + ", found '" +
                             printable_excerpt(line.substr(i, j - i)) + "'");
      if (k == 2 && !(v[k] >= 0 && v[k] <= kMaxDepth))
        throw ParseError(source, line_no, i + 1,
                         "depth " + std::string(line.substr(i, j - i)) + " is outside [0, 1e5]");
      if (k == 3 && !(v[k] >= 0 && v[k] <= 1))
        throw ParseError(source, line_no, i + 1,
                         "confidence " + std::string(line.substr(i, j - i)) + " is outside [0, 1]");
      i = j;
    }
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i != line.size())
      throw ParseError(source, line_no, i + 1, "expected 4 numbers 'u v d c', found more");
    if (v[0] != 0 || v[1] != 0 || v[2] != 0 || v[3] != 0) all_zero = false;

    Marker& m = frame.markers[joint];
    if (v[0] == 0 && v[1] == 0) {
      m = Marker{};
      ++st.untracked;
    } else if (v[0] < -kWidth || v[0] > 2 * kWidth || v[1] < -kHeight || v[1] > 2 * kHeight) {
      m = Marker{};
      ++st.out_of_frame;
    } else {
      m = Marker::at(v[0], v[1], dims == 3 ? v[2] : kNaN, v[3]);
    }
    if (++joint == kJoints) {
      frame.time = double(st.frames) / kFps;
      frame.label = label;
      out.file.frames.push_back(frame);
      ++st.frames;
      joint = 0;
    }
  }
  if (joint != 0)
    throw ParseError(source, line_no + 1, 1,
                     "the file ends after " + std::to_string(line_no) +
                         " lines; expected a multiple of 20 (one line per joint, 20 per frame)");
  st.all_zero = all_zero;
  st.markers_missing = st.untracked + st.out_of_frame;
  out.file.header.frames = st.frames;
  if (id) {
    auto& meta = out.file.header.meta;
    meta.emplace_back("dataset",
                      "MSR Action3D 2D skeletons (Li, Zhang & Liu, CVPR workshops 2010)");
    meta.emplace_back("sequence", id->stem());
    meta.emplace_back("action", std::to_string(id->action));
    meta.emplace_back("action_name", label);
    meta.emplace_back("subject", std::to_string(id->subject));
    meta.emplace_back("repetition", std::to_string(id->repetition));
  }
  if (all_zero) out.file.header.meta.emplace_back("glitch", "all-zero");
  return out;
}

SkeletonFile read_skeleton_file(const std::string& path, int dims) {
  return parse_skeleton(read_file(path, kMsrSkeletonFileKind), path, parse_file_name(path), dims);
}

void RestPoseFinder::add(const MarkerFile& file) {
  if (file.header.layout.names() != layout(file.header.layout.dims()).names()) return;
  constexpr std::size_t kHipCentre = 6, kLFoot = 17, kRFoot = 18, kHead = 19;
  for (const Frame& f : file.frames) {
    if (f.markers.size() != kJoints ||
        !std::all_of(f.markers.begin(), f.markers.end(), [](const Marker& m) {
          return m.visible && std::isfinite(m.p[0]) && std::isfinite(m.p[1]);
        }))
      continue;
    const double foot = std::max(f.markers[kLFoot].p[1], f.markers[kRFoot].p[1]);
    const double height = foot - f.markers[kHead].p[1];
    if (!(height > 0)) return;
    const double cx = f.markers[kHipCentre].p[0];
    std::array<std::array<double, 2>, kJoints> pose{};
    for (std::size_t k = 0; k < kJoints; ++k)
      pose[k] = {-(f.markers[k].p[0] - cx) / height, (f.markers[k].p[1] - foot) / height};
    poses_.push_back(pose);
    return;
  }
}

RestPose RestPoseFinder::pose() const {
  if (poses_.empty()) return {};
  RestPose rest(kJoints);
  std::vector<double> v(poses_.size());
  for (std::size_t k = 0; k < kJoints; ++k)
    for (std::size_t e = 0; e < 2; ++e) {
      for (std::size_t i = 0; i < poses_.size(); ++i) v[i] = poses_[i][k][e];
      const auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
      std::nth_element(v.begin(), mid, v.end());
      // Three decimals: a thousandth of the figure's height is finer than the dataset's pixels.
      rest[k][e] = std::round(*mid * 1000) / 1000 + 0.0;
    }
  return rest;
}

}  // namespace mimic::msr
