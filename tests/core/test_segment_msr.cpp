// Sequence preparation on real recordings: MSR Action3D 2D skeletons (W. Li, Z. Zhang, Z. Liu,
// "Action Recognition Based on A Bag of 3D Points", CVPR Workshops 2010), read from
// ../shared/data/msr-action3d-2d. Skipped when the folder is absent.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/resample.hpp"
#include "core/segment.hpp"

using namespace mimic;

namespace {

const std::string kDir = std::string(MIMIC_SHARED_DIR) + "/data/msr-action3d-2d";

// Joint order of the files (the data set's README.txt).
const Layout kMsr({"lshoulder", "rshoulder", "neck",   "spine",  "lhip",  "rhip",  "hipc",
                   "lelbow",    "relbow",    "lwrist", "rwrist", "lhand", "rhand", "lknee",
                   "rknee",     "lankle",    "rankle", "lfoot",  "rfoot", "head"},
                  2);

// A minimal reader for these tests (u v d c per line, 20 lines a frame, ~15 fps); u = v = 0 and
// the int-overflow rows are missing joints.
std::vector<Frame> read_msr(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<double> v;
  const char* c = text.c_str();
  for (char* end = nullptr;; c = end) {
    const double x = std::strtod(c, &end);
    if (end == c) break;
    v.push_back(x);
  }
  std::vector<Frame> frames;
  for (std::size_t j = 0; j < v.size() / 80; ++j) {
    Frame f(20);
    f.time = double(j) / 15.0;
    for (std::size_t k = 0; k < 20; ++k) {
      const double u = v[(j * 20 + k) * 4], w = v[(j * 20 + k) * 4 + 1];
      if ((u != 0 || w != 0) && w < 1e6) f.markers[k] = Marker::at(u, w);
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

std::vector<std::filesystem::path> files(const std::string& prefix) {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(kDir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name.find("_skeleton.txt") != std::string::npos)
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

PrepareConfig msr_config() {
  PrepareConfig c;
  c.frames = 16;
  c.normalise = {Normalisation::root_scale, "hipc", RootReference::frame, "hipc", "neck"};
  return c;
}

}  // namespace

TEST(SeqMsr, HighArmWaveMovesTheRightHandMostAfterNormalisation) {
  if (!std::filesystem::is_directory(kDir)) GTEST_SKIP() << kDir << " absent: MSR Action3D test";
  // a01 = high arm wave, done with the right arm; the subject's right is at larger u.
  std::size_t kept = 0, right_wins = 0;
  for (const auto& p : files("a01_")) {
    Prepared r = prepare(kMsr, read_msr(p), msr_config());
    if (!r.ok()) continue;
    ++kept;
    const Eigen::MatrixXd& X = r.sequence->X;
    const auto range = [&](std::size_t joint) {  // v coordinate range over the 16 frames
      const Eigen::Index row = Eigen::Index(2 * joint + 1);
      return X.row(row).maxCoeff() - X.row(row).minCoeff();
    };
    if (range(12) > range(11)) ++right_wins;  // rhand vs lhand
    // Normalised: hip centre at the origin, hip-to-neck length 1 (median).
    EXPECT_EQ(X.row(12).cwiseAbs().maxCoeff(), 0.0);
    Eigen::VectorXd len(16);
    for (Eigen::Index j = 0; j < 16; ++j) len(j) = X.block(4, j, 2, 1).norm();
    std::sort(len.data(), len.data() + 16);
    EXPECT_NEAR(0.5 * (len(7) + len(8)), 1.0, 1e-12);
  }
  ASSERT_GE(kept, 20u);  // of 27 a01 files
  // Measured: in 26 of the 27 the right hand's vertical range is the larger.
  EXPECT_GE(right_wins + 2, kept);
}

TEST(SeqMsr, MostRecordingsSurviveTheDefaultGapAndMissingLimits) {
  if (!std::filesystem::is_directory(kDir)) GTEST_SKIP() << kDir << " absent: MSR Action3D test";
  std::size_t n = 0, kept = 0;
  for (const auto& p : files("a")) {
    ++n;
    Prepared r = prepare(kMsr, read_msr(p), msr_config());
    kept += r.ok();
    // The all-zero recording is dropped, and says why.
    if (p.filename() == "a13_s09_e02_skeleton.txt") {
      EXPECT_EQ(r.reason, DropReason::missing);
      EXPECT_EQ(r.message, "100% of the marker samples are missing (max-missing 20%)");
    }
  }
  EXPECT_EQ(n, 567u);
  // Measured: 541 of 567 kept (18 too much missing, 8 gap too long).
  EXPECT_GE(kept, 530u);
}
