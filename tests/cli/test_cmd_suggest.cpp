// `mimic markers suggest`: proposes a profile from a frame of the humanoid figure at rest, and
// the proposal tracks that figure.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/humanoid.hpp"
#include "core/marker_detect.hpp"
#include "core/marker_profile.hpp"

using namespace mimic;

namespace {

std::string tmp_dir() {
  const char* t = std::getenv("MIMIC_TEST_TMP");
  std::string d = (t ? std::string(t) : std::filesystem::temp_directory_path().string()) +
                  "/track-cli-" + std::to_string(::getpid());
  std::filesystem::create_directories(d);
  return d;
}

struct CliRun {
  int status;
  std::string out;
};

CliRun run(const std::string& args) {
  const std::string cmd = std::string(MIMIC_CLI) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

// Binary PPM (BGR in, RGB out), readable by OpenCV's imread.
void write_ppm(const std::string& path, const cv::Mat& bgr) {
  std::ofstream f(path, std::ios::binary);
  f << "P6\n" << bgr.cols << " " << bgr.rows << "\n255\n";
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      f.put(char(p[2])).put(char(p[1])).put(char(p[0]));
    }
}

}  // namespace

TEST(TrackCli, SuggestProposesAProfileThatTracksTheFigure) {
  humanoid::SceneOptions scene;
  scene.noise = 2;
  humanoid::Renderer r(scene);
  const humanoid::Body body = humanoid::Body::standard(640, 480);
  cv::Mat img;
  const Frame truth = r.render(body, humanoid::Pose{}, std::nullopt, 0, img);
  const std::string dir = tmp_dir();
  write_ppm(dir + "/rest.ppm", img);
  const CliRun s =
      run("markers suggest " + dir + "/rest.ppm -o " + dir + "/p.yaml --json " + dir + "/p.json");
  ASSERT_EQ(s.status, 0) << s.out;
  EXPECT_NE(s.out.find("11 markers in 11 colours"), std::string::npos) << s.out;
  const MarkerProfile p = MarkerProfile::load(dir + "/p.yaml");
  ASSERT_EQ(p.markers.size(), 11u);
  EXPECT_EQ(p.markers[0].name, "marker1");
  EXPECT_EQ(p.frame_height, 480);
  // Ordered top to bottom: marker1 is the head.
  for (std::size_t i = 1; i < p.markers.size(); ++i)
    EXPECT_LE((*p.markers[i - 1].position)[1], (*p.markers[i].position)[1]);
  EXPECT_NEAR((*p.markers[0].position)[0] * 640, truth.markers[humanoid::kHead].p[0], 1.0);
  EXPECT_NEAR((*p.markers[0].position)[1] * 480, truth.markers[humanoid::kHead].p[1], 1.0);
  EXPECT_NEAR(p.markers[0].size, body.marker_radius, 1.0);
  // The proposal finds every marker of the figure where the truth has it.
  MarkerDetector det(p);
  const auto& res = det.detect(packed_view(PixelFormat::BGR, img.data, 640, 480, int(img.step)));
  for (std::size_t k = 0; k < truth.markers.size(); ++k) {
    double best = 1e9;
    for (const auto& m : res)
      if (m.visible)
        best = std::min(best, std::hypot(m.x - truth.markers[k].p[0], m.y - truth.markers[k].p[1]));
    EXPECT_LT(best, 0.5) << humanoid::kMarkers[k].name;
  }
  EXPECT_TRUE(std::filesystem::exists(dir + "/p.json"));

  // With the built-in layout, one picture of the figure at rest is named by the layout's rest
  // pose (no motion, so the bones' rigidity tells nothing): every marker where the truth has it.
  const CliRun n =
      run("markers suggest " + dir + "/rest.ppm --layout humanoid -o " + dir + "/named.yaml");
  ASSERT_EQ(n.status, 0) << n.out;
  EXPECT_NE(n.out.find("named from the layout's 10 bones and rest pose"), std::string::npos)
      << n.out;
  const MarkerProfile named = MarkerProfile::load(dir + "/named.yaml");
  ASSERT_EQ(named.markers.size(), humanoid::kMarkerCount);
  for (const auto& m : named.markers) {
    const auto k = humanoid::layout().index_of(m.name);
    ASSERT_TRUE(k && m.position) << m.name;
    EXPECT_NEAR((*m.position)[0] * 640, truth.markers[*k].p[0], 1.0) << m.name;
    EXPECT_NEAR((*m.position)[1] * 480, truth.markers[*k].p[1], 1.0) << m.name;
  }
}

TEST(TrackCli, SuggestReportsBadInput) {
  const std::string dir = tmp_dir();
  CliRun r = run("markers suggest " + dir + "/missing.png");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("mimic: error: " + dir + "/missing.png: cannot open: No such file"),
            std::string::npos)
      << r.out;
  // A directory, a FIFO: refused at once, not read (a FIFO would block OpenCV's reader).
  r = run("markers suggest " + dir);
  EXPECT_NE(r.out.find(dir + ": is a directory, not an image"), std::string::npos) << r.out;
  // A grey image has no marker colours.
  cv::Mat grey(120, 160, CV_8UC3, cv::Scalar(128, 128, 128));
  write_ppm(dir + "/grey.ppm", grey);
  r = run("markers suggest " + dir + "/grey.ppm");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("no saturated colour blobs"), std::string::npos) << r.out;
  // A layout file whose rest pose is bad: refused naming the file, line and column.
  std::ofstream(dir + "/bad.layout.yaml") << "dims: 2\nmarkers: [a, b]\nrest:\n  a: [0, 0]\n"
                                             "  b: [1, high]\n";
  r = run("markers suggest " + dir + "/grey.ppm --layout " + dir + "/bad.layout.yaml");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find(dir + "/bad.layout.yaml:5:10: expected a number within +-1e6 for the rest "
                             "y of 'b', found 'high'"),
            std::string::npos)
      << r.out;
  r = run("markers suggest");
  // A usage error (CLI11's exit code: main.cpp passes it through).
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_NE(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("INPUT is required"), std::string::npos) << r.out;
  r = run("markers suggest --help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("--min-saturation"), std::string::npos);
}
