// Every element under plain gst-launch-1.0, as a user runs it: bad input ends the program with a
// non-zero status and a readable error naming the element, the property and the file; nothing
// aborts (an exception escaping into GStreamer's C code was SIGABRT, status 134) and nothing hangs
// (status 124 from `timeout`).
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "base/crc32.hpp"
#include "element_test_support.hpp"

using mimic_test::gst_launch;

namespace {

// A marker file of two frames (docs/formats.md, "Marker stream files").
const char* kMarkers =
    "# mimic markers v1\n# dims: 2\n# markers: a,b\n# bones: a-b\n# fps: 10\n"
    "time,label,a.x,a.y,a.conf,b.x,b.y,b.conf\n"
    "0,M1,10,20,1,30,40,1\n0.1,M1,11,21,1,31,41,1\n";

// gst-launch-1.0 is the system's, built without sanitizers: it cannot load a plugin built with
// one (make test-sanitize, make test-tsan).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SKIP_UNDER_SANITIZER() GTEST_SKIP() << "the plugin is built with a sanitizer"
#else
#define SKIP_UNDER_SANITIZER() (void)0
#endif

struct Files {
  std::string dir, loop, markers, garbage;
  explicit Files(const std::string& name) : dir(mimic_test::temp_dir("launch-" + name)) {
    loop = dir + "/loop";
    std::filesystem::remove(loop);
    std::filesystem::create_symlink(loop, loop);  // a symbolic-link loop: ELOOP on open or stat
    markers = mimic_test::write_file(dir + "/markers.csv", kMarkers);
    garbage = mimic_test::write_file(dir + "/garbage.csv", "garbage\n");
  }
};

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Failed, did not abort or hang, and said `message` from `element`.
void expect_error(const mimic_test::Launch& r, const std::string& element,
                  const std::string& message) {
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.status, 124) << "hung: " << r.output;
  EXPECT_NE(r.status, 134) << "aborted: " << r.output;
  EXPECT_TRUE(has(r.output, "ERROR: from element /GstPipeline:pipeline0/" + element)) << r.output;
  EXPECT_TRUE(has(r.output, message)) << "expected '" << message << "' in\n" << r.output;
  EXPECT_FALSE(has(r.output, "terminate called")) << r.output;
}

}  // namespace

TEST(GstLaunch, HumanoidsrcRefusesAnUnknownBehaviour) {
  SKIP_UNDER_SANITIZER();
  mimic_test::init_gst();
  expect_error(gst_launch("humanoidsrc behaviours=M2,M9 num-buffers=2 ! fakesink"),
               "GstHumanoidSrc:humanoidsrc0",
               "Invalid humanoidsrc settings: behaviour list item 2: invalid behaviour 'M9'");
}

TEST(GstLaunch, MarkertrackNamesAProfileItCannotOpen) {
  SKIP_UNDER_SANITIZER();
  const Files f("markertrack");
  expect_error(
      gst_launch("videotestsrc num-buffers=2 ! markertrack profile=" + f.loop + " ! fakesink"),
      "GstMarkerTrack:markertrack0",
      "Cannot load marker profile: profile: " + f.loop +
          ": cannot open: too many levels of symbolic links (a symbolic link loop?)");
}

TEST(GstLaunch, SeqbufferNamesARangesFileItCannotOpen) {
  SKIP_UNDER_SANITIZER();
  const Files f("seqbuffer");
  expect_error(gst_launch("filesrc location=" + f.markers + " ! markerparse ! seqbuffer " +
                          "ranges-location=" + f.loop + " ! fakesink"),
               "GstSeqBuffer:seqbuffer0",
               "ranges-location: " + f.loop +
                   ": cannot open: too many levels of symbolic links (a symbolic link loop?)");
}

// Was SIGABRT: std::filesystem::exists threw filesystem_error inside the catch block of start().
TEST(GstLaunch, IpcaNamesAModelLocationInASymlinkLoop) {
  SKIP_UNDER_SANITIZER();
  const Files f("ipca");
  expect_error(gst_launch("filesrc location=" + f.markers + " ! markerparse ! seqbuffer ! " +
                          "ipca model-location=" + f.loop + " ! fakesink"),
               "GstIpca:ipca0",
               "model-location: Too many levels of symbolic links (" + f.loop + ")");
}

// Was SIGABRT, as for ipca.
TEST(GstLaunch, LdaSynthNamesAModelLocationInASymlinkLoop) {
  SKIP_UNDER_SANITIZER();
  const Files f("lda-synth");
  expect_error(gst_launch("filesrc location=" + f.markers + " ! markerparse ! seqbuffer ! " +
                          "lda-synth model-location=" + f.loop + " ! fakesink"),
               "GstLdaSynth:ldasynth0",
               "model-location: Too many levels of symbolic links (" + f.loop + ")");
}

// Were SIGABRT: /dev/zero as a file property was read to about 2 GB, then std::bad_alloc escaped
// into GStreamer's C code; so did a 150-byte LDA state with a valid CRC declaring 2^20 x 2^20.
TEST(GstLaunch, DevicesAndHugeStatesInFilePropertiesAreRefused) {
  SKIP_UNDER_SANITIZER();
  const Files f("devices");
  expect_error(
      gst_launch("videotestsrc num-buffers=2 ! markertrack profile=/dev/zero ! fakesink"),
      "GstMarkerTrack:markertrack0",
      "/dev/zero: is a character device, not a marker profile (mimic reads regular files only)");
  expect_error(gst_launch("filesrc location=" + f.markers +
                          " ! markerparse ! seqbuffer ranges-location=/dev/zero ! fakesink"),
               "GstSeqBuffer:seqbuffer0",
               "/dev/zero: is a character device, not a ranges file (mimic reads regular files "
               "only)");
  expect_error(gst_launch("filesrc location=" + f.markers +
                          " ! markerparse ! seqbuffer ! lda-synth model-location=/dev/zero ! "
                          "fakesink"),
               "GstLdaSynth:ldasynth0",
               "/dev/zero: is a character device, not an LDA state file (mimic reads regular "
               "files only)");
  const std::string body =
      "mimic-lda 1\nspace spatial\nkeep_scatter 0\nrows 1048576\nframes 1048576\nlayout -\n"
      "classes 1\nclass M1\nn 1\ntrace 0\nmean 1048576 1048576\n0\nend\n";
  char crc[32];
  std::snprintf(crc, sizeof crc, "crc32 %08x\n", mimic::crc32(body));
  const std::string state = mimic_test::write_file(f.dir + "/huge.lda", body + crc);
  ASSERT_LT(body.size() + 15, 160u);
  expect_error(
      gst_launch("filesrc location=" + f.markers +
                 " ! markerparse ! seqbuffer ! lda-synth model-location=" + state + " ! fakesink"),
      "GstLdaSynth:ldasynth0", state + ":4:");
}

TEST(GstLaunch, SkeletonrenderSaysWhenDownstreamTakesNoVideoItDraws) {
  SKIP_UNDER_SANITIZER();
  const Files f("skeletonrender");
  expect_error(gst_launch("filesrc location=" + f.markers + " ! markerparse ! skeletonrender " +
                          "width=100 ! video/x-raw,width=200 ! fakesink"),
               "GstSkeletonRender:skeletonrender0",
               "skeletonrender: downstream accepts no raw video");
}

// No error: video without marker metadata is skipped, with a warning, and the file is empty.
TEST(GstLaunch, MarkerencWarnsAboutVideoWithoutMarkers) {
  SKIP_UNDER_SANITIZER();
  const Files f("markerenc");
  const std::string out = f.dir + "/out.csv";
  const auto r = gst_launch("videotestsrc num-buffers=3 ! markerenc ! filesink location=" + out, 20,
                            /*quiet=*/false);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r.output,
                  "WARNING: from element /GstPipeline:pipeline0/GstMarkerEnc:markerenc0: "
                  "markerenc: video buffers carry no MimicMarkersMeta"))
      << r.output;
  EXPECT_TRUE(has(r.output, "markerenc: no marker frame was written")) << r.output;
  EXPECT_EQ(std::filesystem::file_size(out), 0u);
}

TEST(GstLaunch, ServosinkNamesAProfileItCannotOpen) {
  SKIP_UNDER_SANITIZER();
  const Files f("servosink");
  expect_error(gst_launch("filesrc location=" + f.markers + " ! markerparse ! servosink " +
                          "device=log log-location=" + f.dir + "/log.csv profile=" + f.loop),
               "GstServoSink:servosink0",
               "robot profile: " + f.loop +
                   ": cannot open: too many levels of symbolic links (a symbolic link loop?)");
}

// A bad file fails at markerparse's first line. gst-launch-1.0 (1.22) quits on an error from a
// bus sync handler, and loses that quit when the error comes before its main loop runs, while the
// pipeline, which never finished prerolling, sends nothing else: it then waited forever (about
// half of the runs on a 2-core machine). markerparse now lets downstream preroll before it posts
// an error; each of these runs must end, with the error.
TEST(GstLaunch, MarkerparseOnABadFileAlwaysExits) {
  SKIP_UNDER_SANITIZER();
  const Files f("markerparse");
  int hung = 0;
  for (int i = 0; i < 40; ++i) {
    const auto r = gst_launch("filesrc location=" + f.garbage + " ! markerparse ! fakesink", 10);
    if (r.status == 124) {
      ++hung;
      continue;
    }
    expect_error(r, "GstMarkerParse:markerparse0",
                 f.garbage + ":1:1: expected the first line to be '# mimic markers v1'");
    if (::testing::Test::HasFailure()) break;
  }
  EXPECT_EQ(hung, 0) << "of 40 runs";
}

// Issue #14: ipca in classify or self-train mode without a model fails at start, naming the
// property and the path, instead of classifying every sequence as label="" distance=inf.
TEST(GstLaunch, IpcaClassifyWithoutAModelFailsAtStart) {
  SKIP_UNDER_SANITIZER();
  const Files f("ipca-no-model");
  for (const char* mode : {"classify", "self-train"})
    expect_error(
        gst_launch("filesrc location=" + f.markers + " ! markerparse ! seqbuffer ! " +
                   "ipca mode=" + mode + " model-location=" + f.dir + "/none.mimic ! fakesink"),
        "GstIpca:ipca0",
        "ipca model-location \"" + f.dir + "/none.mimic\": the model does not exist; mode=" + mode +
            " starts from a learned model");
  expect_error(gst_launch("filesrc location=" + f.markers +
                          " ! markerparse ! seqbuffer ! ipca mode=classify ! fakesink"),
               "GstIpca:ipca0", "ipca mode=classify needs a model: set model-location");
}

// Issue #14: a training run whose model cannot be saved at the end fails at start.
TEST(GstLaunch, IpcaTrainIntoAMissingFolderFailsAtStart) {
  SKIP_UNDER_SANITIZER();
  const Files f("ipca-no-folder");
  expect_error(
      gst_launch("filesrc location=" + f.markers + " ! markerparse ! seqbuffer ! " +
                 "ipca mode=train model-location=" + f.dir + "/nowhere/m.mimic ! fakesink"),
      "GstIpca:ipca0",
      "the folder \"" + f.dir + "/nowhere\" does not exist, so the model could not be saved");
}

TEST(GstLaunch, DecisionencWritesAHeaderForAStreamWithoutDecisions) {
  SKIP_UNDER_SANITIZER();
  const Files f("decisionenc");
  const mimic_test::Launch r =
      gst_launch("filesrc location=" + f.markers + " ! markerparse ! seqbuffer ! decisionenc ! " +
                 "filesink location=" + f.dir + "/d.csv");
  EXPECT_EQ(r.status, 0) << r.output;
  std::ifstream in(f.dir + "/d.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "start,end,label,distance,margin,unknown");
}

TEST(GstLaunch, BehaviouroverlayDrawsWithoutDecisionsAndRefusesOtherFormats) {
  SKIP_UNDER_SANITIZER();
  mimic_test::init_gst();
  // With no decisions pad it draws the figure and the time on every frame: BGRx goes through;
  // I420 cannot link (its pads take BGR, BGRx, BGRA: a videoconvert before it converts).
  const mimic_test::Launch ok = gst_launch(
      "videotestsrc num-buffers=3 ! video/x-raw,format=BGRx ! behaviouroverlay ! fakesink");
  EXPECT_EQ(ok.status, 0) << ok.output;
  const mimic_test::Launch bad = gst_launch(
      "videotestsrc num-buffers=3 ! video/x-raw,format=I420 ! behaviouroverlay ! fakesink");
  EXPECT_NE(bad.status, 0) << bad.output;
  EXPECT_NE(bad.status, 124) << "hung: " << bad.output;
  EXPECT_TRUE(has(bad.output, "could not link")) << bad.output;
}
