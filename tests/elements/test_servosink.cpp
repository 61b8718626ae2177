// servosink with the log backend (GstHarness): commands at the buffers' timestamps, limits on the
// wire whatever the input (randomised), EOS home/relax, the gap watchdog, bad profiles and caps.
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "core/retarget.hpp"
#include "element_test_support.hpp"
#include "elements/streams.hpp"

using namespace mimic;

namespace {

std::string tmp_dir() { return mimic_test::temp_dir("servosink"); }

std::string write_file(const std::string& name, const std::string& text) {
  return mimic_test::write_file(tmp_dir() + "/" + name, text);
}

// Three joints of the built-in humanoid, fast home so tests stay short.
const char* kProfile = R"(robot: test3
controller: maestro
channels: 6
units: {min: 3968, max: 8000}
safety: {max_step_interval: 0.05, jump_threshold: 60, jump_confirm: 3, home_velocity: 400}
joints:
  - name: r_shoulder
    channel: 1
    bone: {from: neck, to: r_elbow, reference: down}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -40, max: 40, velocity: 120, acceleration: 2000}
    home: 10
  - name: r_elbow
    channel: 2
    angle: {at: r_elbow, from: neck, to: r_hand}
    zero: 180
    calibration: {scale: 44.444, offset: 6000, direction: -1}
    limits: {min: -40, max: 0, velocity: 150, acceleration: 2000}
  - name: head
    channel: 0
    bone: {from: neck, to: head, reference: up}
    calibration: {scale: 44.444, offset: 6000, direction: 1}
    limits: {min: -30, max: 30, velocity: 90, acceleration: 2000}
)";

Layout humanoid() { return Layout(humanoid_marker_names(), 2); }

Frame standing(double t, double arm = 0) {
  Frame f(11);
  const double pose[11][2] = {{50, 10}, {50, 20}, {40, 35}, {40, 50}, {60, 35}, {60, 50},
                              {50, 50}, {45, 70}, {45, 90}, {55, 70}, {55, 90}};
  for (int k = 0; k < 11; ++k) f.markers[std::size_t(k)] = Marker::at(pose[k][0], pose[k][1]);
  // Swing the right arm: the elbow marker around the neck.
  f.markers[2] = Marker::at(50 - 15 * std::sin(arm), 20 + 15 * std::cos(arm));
  f.markers[3] = Marker::at(50 - 30 * std::sin(arm), 20 + 30 * std::cos(arm));
  f.time = t;
  return f;
}

struct Row {
  double time;
  int channel;
  std::string target;
  std::string raw;
};

std::vector<Row> read_log(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<Row> rows;
  std::getline(in, line);
  EXPECT_EQ(line, "time,channel,target,raw");
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string t, c, v, r;
    std::getline(ss, t, ',');
    std::getline(ss, c, ',');
    std::getline(ss, v, ',');
    std::getline(ss, r, ',');
    rows.push_back({t.empty() ? kNaN : std::stod(t), std::stoi(c), v, r});
  }
  return rows;
}

struct Sink {
  GstHarness* h;
  GstBus* bus;
  std::string log;
  Sink(const std::string& profile_path, const std::string& extra, const std::string& log_name) {
    log = tmp_dir() + "/" + log_name;
    // The gap watchdog runs on wall-clock time: on a loaded machine the harness can stall past
    // the default 500 ms between two pushes, so tests that are not about gaps switch it off.
    const std::string gap = extra.find("gap-timeout") == std::string::npos ? " gap-timeout=0" : "";
    const std::string desc = "servosink name=servo device=log sync=false profile=\"" +
                             profile_path + "\" log-location=\"" + log + "\" " + extra + gap;
    h = gst_harness_new_parse(desc.c_str());
    bus = gst_bus_new();
    gst_element_set_bus(h->element, bus);
  }
  ~Sink() {
    gst_harness_teardown(h);
    gst_object_unref(bus);
  }
  // gst_harness_new_parse wraps the element in a bin.
  GstElement* element() {
    GstElement* e = gst_bin_get_by_name(GST_BIN(h->element), "servo");
    gst_object_unref(e);
    return e;
  }
  void caps() { gst_harness_set_src_caps(h, gst::markers_caps(humanoid(), 30, 1)); }
  GstFlowReturn push(const Frame& f) {
    GstBuffer* b = gst::frame_to_buffer(humanoid(), f);
    GST_BUFFER_PTS(b) = GstClockTime(f.time * GST_SECOND);
    return gst_harness_push(h, b);
  }
  std::string error(GstClockTime wait = GST_SECOND) {
    GstMessage* m = gst_bus_timed_pop_filtered(bus, wait, GST_MESSAGE_ERROR);
    if (!m) return "";
    GError* e = nullptr;
    gst_message_parse_error(m, &e, nullptr);
    std::string s = e->message;
    g_error_free(e);
    gst_message_unref(m);
    return s;
  }
};

}  // namespace

class ServoSink : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { gst_init(nullptr, nullptr); }
};

TEST_F(ServoSink, WritesOneCommandPerJointAtTheBufferTimes) {
  const std::string prof = write_file("p1.yaml", kProfile);
  Sink s(prof, "on-eos=hold", "log1.csv");
  s.caps();
  for (int k = 0; k < 10; ++k) ASSERT_EQ(s.push(standing(k / 30.0)), GST_FLOW_OK);
  GstStructure* st = nullptr;
  g_object_get(s.element(), "stats", &st, nullptr);
  guint64 commands = 0;
  ASSERT_TRUE(gst_structure_get_uint64(st, "commands", &commands)) << gst_structure_to_string(st);
  gst_structure_free(st);
  EXPECT_EQ(commands, 10u);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto rows = read_log(s.log);
  ASSERT_GE(rows.size(), 30u);
  EXPECT_NEAR(rows[0].time, 0.0, 1e-9);
  EXPECT_NEAR(rows[27].time, 9 / 30.0, 1e-6);
  // Joint order: r_shoulder (1), r_elbow (2), head (0); the raw bytes are Maestro SET_TARGET
  // SETUP packets: 40 85 <target LE> <channel LE> 00 00.
  EXPECT_EQ(rows[0].channel, 1);
  EXPECT_EQ(rows[2].channel, 0);
  const int v = std::stoi(rows[0].target);
  char raw[64];
  std::snprintf(raw, sizeof raw, "40 85 %02x %02x 01 00 00 00", v & 0xFF, v >> 8);
  EXPECT_EQ(rows[0].raw, raw);
  // No read-back from the log: a soft start from home (r_shoulder 10 degrees = 6444).
  EXPECT_NEAR(v, 6444, 10);
  EXPECT_EQ(rows.back().target, "hold");
}

TEST_F(ServoSink, RandomisedMarkerStreamsNeverBreakALimitOnTheWire) {
  const std::string prof = write_file("p2.yaml", kProfile);
  const RobotProfile p = RobotProfile::parse(kProfile, "p2.yaml");
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 4; ++trial) {
    const std::string name = "log2_" + std::to_string(trial) + ".csv";
    {
      Sink s(prof, "on-eos=hold gap-timeout=0", name);
      s.caps();
      double t = 0;
      for (int k = 0; k < 600; ++k) {
        const double r = u(rng);
        t += r < 0.85 ? 1 / 30.0 : r < 0.95 ? 0.3 * u(rng) : 0.0;  // drops, bursts, dt = 0
        double tk = t;
        if (u(rng) < 0.03) tk = std::max(0.0, t - 0.5 * u(rng));  // time going backwards
        Frame f = standing(tk, 2 * std::sin(tk * 3));
        for (auto& m : f.markers) {
          const double q = u(rng);
          if (q < 0.05)
            m = Marker{};  // missing
          else if (q < 0.07)
            m.p[0] = kNaN;  // NaN
          else if (q < 0.09)
            m.p[1] = std::numeric_limits<double>::infinity();
          else if (q < 0.14)
            m.p[0] += (u(rng) - 0.5) * 1e4;  // huge jump
        }
        ASSERT_EQ(s.push(f), GST_FLOW_OK);
      }
    }
    const auto rows = read_log(tmp_dir() + "/" + name);
    ASSERT_GT(rows.size(), 1000u);
    std::map<int, std::pair<double, int>> last;  // channel -> (time, value)
    double tmax = -1;
    for (const Row& row : rows) {
      if (row.target == "hold" || row.target == "relax") continue;
      const int v = std::stoi(row.target);
      std::size_t j = 0;
      while (p.joints[j].channel != row.channel) ++j;
      const auto& jp = p.joints[j];
      const int a = p.to_units(j, jp.limits.min), b = p.to_units(j, jp.limits.max);
      ASSERT_GE(v, std::min(a, b)) << row.time;
      ASSERT_LE(v, std::max(a, b)) << row.time;
      if (last.count(row.channel)) {
        const double dt = std::max(0.0, row.time - std::max(tmax, last[row.channel].first));
        const double allowed =
            jp.limits.max_velocity * jp.calibration.scale * std::min(dt, p.safety.max_step_dt) + 1;
        ASSERT_LE(std::abs(v - last[row.channel].second), allowed)
            << "channel " << row.channel << " at " << row.time;
        tmax = std::max(tmax, last[row.channel].first);
      }
      last[row.channel] = {row.time, v};
    }
  }
}

TEST_F(ServoSink, EosGoesHomeSlowly) {
  const std::string prof = write_file("p3.yaml", kProfile);
  const RobotProfile p = RobotProfile::parse(kProfile, "p3.yaml");
  // The gap watch stays on (500 ms): the slow ramp home after EOS is not a gap in the stream.
  Sink s(prof, "on-eos=home gap-timeout=500", "log3.csv");
  s.caps();
  for (int k = 0; k < 60; ++k) ASSERT_EQ(s.push(standing(k / 30.0, 0.6)), GST_FLOW_OK);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto rows = read_log(s.log);
  std::map<int, int> final_value;
  for (const Row& r : rows) final_value[r.channel] = std::stoi(r.target);
  for (std::size_t j = 0; j < p.joints.size(); ++j)
    EXPECT_EQ(final_value[p.joints[j].channel], p.to_units(j, p.joints[j].limits.home))
        << p.joints[j].name;
  EXPECT_GT(rows.size(), 60u * 3 + 3 * 3);  // the ramp home took several steps
  for (const Row& r : rows) EXPECT_NE(r.target, "hold") << "the gap watch fired while going home";
}

TEST_F(ServoSink, EosRelaxes) {
  const std::string prof = write_file("p4.yaml", kProfile);
  Sink s(prof, "on-eos=relax", "log4.csv");
  s.caps();
  ASSERT_EQ(s.push(standing(0)), GST_FLOW_OK);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto rows = read_log(s.log);
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[3].target, "relax");
}

TEST_F(ServoSink, AGapInTheStreamHoldsAndPostsAnError) {
  const std::string prof = write_file("p5.yaml", kProfile);
  Sink s(prof, "gap-timeout=100 on-error=hold", "log5.csv");
  s.caps();
  ASSERT_EQ(s.push(standing(0)), GST_FLOW_OK);
  const std::string e = s.error(2 * GST_SECOND);
  EXPECT_NE(e.find("no marker buffer for"), std::string::npos) << e;
  EXPECT_NE(e.find("servos held"), std::string::npos) << e;
  EXPECT_EQ(s.push(standing(0.1)), GST_FLOW_ERROR);  // nothing more is sent
  const auto rows = read_log(s.log);
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[5].target, "hold");
}

// A flushing seek as a demuxer sends it: FLUSH_START, FLUSH_STOP (the running time restarts at 0)
// and a new segment.
void flush(Sink& s) {
  gst_harness_push_event(s.h, gst_event_new_flush_start());
  gst_harness_push_event(s.h, gst_event_new_flush_stop(TRUE));
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  gst_harness_push_event(s.h, gst_event_new_segment(&seg));
}

std::string warning(Sink& s, GstClockTime wait = GST_SECOND) {
  GstMessage* m = gst_bus_timed_pop_filtered(s.bus, wait, GST_MESSAGE_WARNING);
  if (!m) return "";
  GError* e = nullptr;
  gst_message_parse_warning(m, &e, nullptr);
  std::string w = e->message;
  g_error_free(e);
  gst_message_unref(m);
  return w;
}

TEST_F(ServoSink, FlushIsAnErrorByDefaultAndHoldsOrRelaxes) {
  const std::string prof = write_file("p9.yaml", kProfile);
  for (const std::string action : {"hold", "relax"}) {
    const std::string name = "log9_" + action + ".csv";
    {
      Sink s(prof, "on-eos=hold on-error=" + action, name);
      s.caps();
      // A flush before the first command moved nothing: no error.
      flush(s);
      EXPECT_EQ(s.error(50 * GST_MSECOND), "");
      for (int k = 0; k < 10; ++k) ASSERT_EQ(s.push(standing(k / 30.0, 0.3)), GST_FLOW_OK);
      flush(s);
      const std::string e = s.error();
      EXPECT_NE(e.find("flush (a seek) while driving the robot"), std::string::npos) << e;
      EXPECT_NE(e.find(action == "hold" ? "servos held" : "servos relaxed"), std::string::npos)
          << e;
      EXPECT_EQ(s.push(standing(0.0, -0.3)), GST_FLOW_ERROR);  // nothing more is sent
    }
    const auto rows = read_log(tmp_dir() + "/" + name);
    ASSERT_EQ(rows.size(), 10u * 3 + 3) << action;
    EXPECT_EQ(rows.back().target, action);
  }
}

TEST_F(ServoSink, FlushWithOnFlushHoldWarnsAndResumesSlewLimitedFromTheHeldPosition) {
  const std::string prof = write_file("p10.yaml", kProfile);
  const RobotProfile p = RobotProfile::parse(kProfile, "p10.yaml");
  {
    Sink s(prof, "on-eos=hold on-flush=hold", "log10.csv");
    s.caps();
    for (int k = 0; k < 30; ++k) ASSERT_EQ(s.push(standing(k / 30.0, 0.6)), GST_FLOW_OK);
    flush(s);
    const std::string w = warning(s);
    EXPECT_NE(w.find("flush (a seek): servos held; resuming slew limited"), std::string::npos) << w;
    // The seek lands on the other side: the running time restarts at 0 and the arm is far away.
    for (int k = 0; k < 30; ++k) ASSERT_EQ(s.push(standing(k / 30.0, -0.6)), GST_FLOW_OK);
    EXPECT_EQ(s.error(50 * GST_MSECOND), "");
    gst_harness_push_event(s.h, gst_event_new_eos());
  }
  const auto rows = read_log(tmp_dir() + "/log10.csv");
  ASSERT_EQ(rows.size(), 30u * 3 + 3 + 30u * 3 + 3);
  for (std::size_t i = 90; i < 93; ++i) EXPECT_EQ(rows[i].target, "hold");
  // Per channel: the commands before the flush, then after it, each step within the slew limit
  // of the previous command (the held one for the first step after the flush).
  std::map<int, int> last;
  std::map<int, int> held;
  for (std::size_t i = 0; i < 183; ++i) {
    const Row& r = rows[i];
    if (r.target == "hold") {
      held[r.channel] = last[r.channel];
      continue;
    }
    const int v = std::stoi(r.target);
    std::size_t j = 0;
    while (p.joints[j].channel != r.channel) ++j;
    const auto& jp = p.joints[j];
    if (last.count(r.channel)) {
      const double allowed = jp.limits.max_velocity * jp.calibration.scale / 30.0 + 1;
      ASSERT_LE(std::abs(v - last[r.channel]), allowed) << "row " << i << " channel " << r.channel;
    }
    if (i >= 93 && i < 96) {
      EXPECT_EQ(v, held[r.channel]) << "the first command after the flush";
    }
    last[r.channel] = v;
  }
  // And it did resume (no freeze while the new running time is behind the old one): the
  // shoulder (channel 1) moved well over to the other side.
  EXPECT_GT(std::abs(last[1] - held[1]), 2000) << "held " << held[1] << ", last " << last[1];
}

// After on-eos=relax the freed servos may have sagged anywhere: resuming after a flush needs a
// read-back, which the log backend (like the RCB-4 and ICS) cannot give: an error, no command.
TEST_F(ServoSink, FlushAfterARelaxedEosDoesNotResumeBlind) {
  const std::string prof = write_file("p11.yaml", kProfile);
  {
    Sink s(prof, "on-eos=relax on-flush=hold", "log11.csv");
    s.caps();
    for (int k = 0; k < 5; ++k) ASSERT_EQ(s.push(standing(k / 30.0, 0.3)), GST_FLOW_OK);
    gst_harness_push_event(s.h, gst_event_new_eos());
    flush(s);
    const std::string w = warning(s);
    EXPECT_NE(w.find("servos left as at EOS"), std::string::npos) << w;
    EXPECT_EQ(s.push(standing(0.0, 0.3)), GST_FLOW_ERROR);
    const std::string e = s.error();
    EXPECT_NE(e.find("cannot resume after the flush: the servos were freed"), std::string::npos)
        << e;
    EXPECT_NE(e.find("servos left relaxed"), std::string::npos) << e;
  }
  const auto rows = read_log(tmp_dir() + "/log11.csv");
  ASSERT_EQ(rows.size(), 5u * 3 + 3);  // the commands, the relax; nothing after the flush
  EXPECT_EQ(rows.back().target, "relax");
}

TEST_F(ServoSink, BadProfileNamesFileLineAndColumn) {
  std::string bad = kProfile;
  bad.replace(bad.find("velocity: 150"), 13, "velocity: -5");
  const std::string prof = write_file("bad.yaml", bad);
  GstElement* e = gst_element_factory_make("servosink", nullptr);
  ASSERT_TRUE(e);
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  g_object_set(e, "profile", prof.c_str(), "log-location", (tmp_dir() + "/bad.csv").c_str(),
               nullptr);
  EXPECT_EQ(gst_element_set_state(e, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  const std::string err = mimic_test::first_error(bus);
  EXPECT_NE(err.find(prof + ":18:"), std::string::npos) << err;
  EXPECT_NE(err.find("velocity must be positive"), std::string::npos) << err;
  gst_element_set_state(e, GST_STATE_NULL);
  gst_object_unref(e);
  gst_object_unref(bus);
}

TEST_F(ServoSink, CapsWithoutTheProfilesMarkersAreRefused) {
  const std::string prof = write_file("p6.yaml", kProfile);
  Sink s(prof, "", "log6.csv");
  gst_harness_set_src_caps(s.h, gst::markers_caps(Layout({"head", "neck"}, 2), 30, 1));
  GstBuffer* b = gst_buffer_new_allocate(nullptr, 6 * sizeof(double), nullptr);
  EXPECT_NE(gst_harness_push(s.h, b), GST_FLOW_OK);
  const std::string e = s.error();
  EXPECT_NE(e.find("needs marker 'r_elbow'"), std::string::npos) << e;
}

TEST_F(ServoSink, SequencesPlayFrameByFrame) {
  const std::string prof = write_file("p7.yaml", kProfile);
  Sink s(prof, "on-eos=hold", "log7.csv");
  const Layout l = humanoid();
  gst_harness_set_src_caps(s.h, gst::sequence_caps(l, 5));
  std::vector<Frame> fr;
  for (int k = 0; k < 5; ++k) fr.push_back(standing(k * 0.1, 0.1 * k));
  const Sequence seq = Sequence::from_frames(l, fr);
  GstBuffer* b = gst::sequence_to_buffer(seq);
  GST_BUFFER_PTS(b) = 0;
  GST_BUFFER_DURATION(b) = 400 * GST_MSECOND;
  ASSERT_EQ(gst_harness_push(s.h, b), GST_FLOW_OK);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto rows = read_log(s.log);
  ASSERT_EQ(rows.size(), 5u * 3 + 3);
  EXPECT_NEAR(rows[3].time, 0.1, 1e-6);
  EXPECT_NEAR(rows[12].time, 0.4, 1e-6);
}

// The documented replay: filesrc ! markerparse ! servosink device=log. markerparse lives in
// another part of the plugin; the test skips until it is registered.
TEST_F(ServoSink, ReplaysARecordedBehaviourThroughMarkerparse) {
  GstElementFactory* mp = gst_element_factory_find("markerparse");
  if (!mp) GTEST_SKIP() << "markerparse is not in this build of the plugin";
  gst_object_unref(mp);
  const Layout l = humanoid();
  std::string csv =
      "# mimic markers v1\n# dims: 2\n# markers: " + l.names_string() + "\n# fps: 30\ntime,label";
  for (const auto& n : l.names()) csv += "," + n + ".x," + n + ".y," + n + ".conf";
  csv += "\n";
  for (int k = 0; k < 45; ++k) {
    const Frame f = standing(k / 30.0, 0.5 * std::sin(k / 10.0));
    char b[64];
    std::snprintf(b, sizeof b, "%.17g,wave", f.time);
    csv += b;
    for (const auto& m : f.markers) {
      std::snprintf(b, sizeof b, ",%.17g,%.17g,1", m.p[0], m.p[1]);
      csv += b;
    }
    csv += "\n";
  }
  const std::string in = write_file("wave.csv", csv);
  const std::string prof = write_file("p8.yaml", kProfile);
  const std::string log = tmp_dir() + "/log8.csv";
  const std::string desc = "filesrc location=\"" + in +
                           "\" ! markerparse ! servosink device=log "
                           "profile=\"" +
                           prof + "\" log-location=\"" + log + "\" on-eos=hold sync=false";
  GError* err = nullptr;
  GstElement* pipe =
      gst_parse_launch_full(desc.c_str(), nullptr, GST_PARSE_FLAG_FATAL_ERRORS, &err);
  ASSERT_TRUE(pipe) << (err ? err->message : "");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipe);
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 10 * GST_SECOND,
                                             GstMessageType(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  ASSERT_TRUE(m);
  EXPECT_EQ(GST_MESSAGE_TYPE(m), GST_MESSAGE_EOS);
  gst_message_unref(m);
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  const auto rows = read_log(log);
  EXPECT_EQ(rows.size(), 45u * 3 + 3);  // three joints per frame, then the hold at EOS
  EXPECT_NEAR(rows[3 * 44].time, 44 / 30.0, 1e-6);
}

// ---- The stream clock (issue 17, "Servo safety holes"), on the wire --------------------------

namespace {
// Channel 1 (r_shoulder, 44.444 units a degree) in the log, one entry per command.
std::vector<Row> shoulder(const std::vector<Row>& rows) {
  std::vector<Row> out;
  for (const Row& r : rows)
    if (r.channel == 1 && r.target != "hold" && r.target != "relax") out.push_back(r);
  return out;
}
GstFlowReturn push_pts(Sink& s, const Frame& f, GstClockTime pts) {
  GstBuffer* b = gst::frame_to_buffer(humanoid(), f);
  GST_BUFFER_PTS(b) = pts;
  return gst_harness_push(s.h, b);
}
std::vector<std::string> warnings(Sink& s) {
  std::vector<std::string> w;
  for (std::string m = warning(s, 0); !m.empty(); m = warning(s, 0)) w.push_back(m);
  return w;
}
guint64 stat(Sink& s, const char* name) {
  GstStructure* st = nullptr;
  g_object_get(s.element(), "stats", &st, nullptr);
  guint64 v = 0;
  gst_structure_get_uint64(st, name, &v);
  gst_structure_free(st);
  return v;
}
}  // namespace

// One buffer stamped 10 h ahead used to freeze the robot for the rest of the stream, with no
// warning and invalid-inputs=0. Now it is held off the time line, warned of, counted, and the
// stream goes on moving.
TEST_F(ServoSink, ABufferStampedFarAheadIsAWarnedOutlierNotAFreeze) {
  const std::string prof = write_file("p20.yaml", kProfile);
  Sink s(prof, "on-eos=hold", "log20.csv");
  s.caps();
  int k = 0;
  for (; k < 30; ++k) ASSERT_EQ(s.push(standing(k / 30.0, 0.5 * std::sin(k / 8.0))), GST_FLOW_OK);
  ASSERT_EQ(s.push(standing(36000 + k / 30.0, 0.5)), GST_FLOW_OK);
  const std::size_t before = shoulder(read_log(s.log)).size();
  for (++k; k < 60; ++k)
    ASSERT_EQ(s.push(standing(k / 30.0, 0.5 * std::sin(k / 8.0))), GST_FLOW_OK);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto sh = shoulder(read_log(s.log));
  std::set<std::string> after;
  for (std::size_t i = before; i < sh.size(); ++i) after.insert(sh[i].target);
  EXPECT_GT(after.size(), 10u);  // it kept moving
  EXPECT_EQ(stat(s, "timing-faults"), 1u);
  const auto w = warnings(s);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("jumped ahead from 0.967 s to 36001.000 s"), std::string::npos) << w[0];
}

// After 30 buffers whose time ran backwards the limiter used to resume at the speed it had
// before (120 degrees/s) from a servo that had stood still for a second. Now the robot is held
// and resumes from rest: its first step is within acceleration x dt^2.
TEST_F(ServoSink, TimeRunningBackwardsHoldsThenResumesFromRest) {
  const std::string prof = write_file("p21.yaml", kProfile);
  Sink s(prof, "on-eos=hold", "log21.csv");
  s.caps();
  // Swing the shoulder hard toward -40 degrees: still at full speed after 8 frames (from 2 s, so
  // that the 30 frames back stay at positive times).
  double t = 0;
  for (int k = 0; k < 8; ++k) ASSERT_EQ(s.push(standing(t = 2 + k / 30.0, -1.2)), GST_FLOW_OK);
  double tb = t;
  for (int k = 0; k < 30; ++k) ASSERT_EQ(s.push(standing(tb -= 1 / 30.0, -1.2)), GST_FLOW_OK);
  ASSERT_EQ(s.push(standing(t + 1 / 30.0, -1.2)), GST_FLOW_OK);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto sh = shoulder(read_log(s.log));
  ASSERT_EQ(sh.size(), 8u + 30 + 1);
  const double v_before = (std::stod(sh[6].target) - std::stod(sh[7].target)) / 44.444 * 30;
  EXPECT_GT(v_before, 100);                                                    // it was moving fast
  for (std::size_t i = 8; i < 38; ++i) EXPECT_EQ(sh[i].target, sh[7].target);  // held
  const double step = std::abs(std::stod(sh[38].target) - std::stod(sh[7].target)) / 44.444;
  EXPECT_LE(step, 2000.0 / 900 + 0.05) << "resumed at " << step * 30 << " degrees/s";
  const auto w = warnings(s);
  ASSERT_GE(w.size(), 1u);
  EXPECT_NE(w[0].find("went back"), std::string::npos) << w[0];
}

TEST_F(ServoSink, BuffersWithoutATimestampHoldAndWarn) {
  const std::string prof = write_file("p22.yaml", kProfile);
  Sink s(prof, "on-eos=hold", "log22.csv");
  s.caps();
  for (int k = 0; k < 5; ++k) ASSERT_EQ(s.push(standing(k / 30.0, 0.3)), GST_FLOW_OK);
  for (int k = 0; k < 5; ++k)
    ASSERT_EQ(push_pts(s, standing(0, -1.0), GST_CLOCK_TIME_NONE), GST_FLOW_OK);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto sh = shoulder(read_log(s.log));
  for (std::size_t i = 5; i < sh.size(); ++i) EXPECT_EQ(sh[i].target, sh[4].target);
  EXPECT_EQ(stat(s, "timing-faults"), 5u);
  const auto w = warnings(s);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("without a timestamp"), std::string::npos) << w[0];
}

// max_step_interval: 1e300 used to be accepted (and turned the gap protection off: after a 10 h
// gap one command covered the whole way). Now the profile is refused before anything moves.
TEST_F(ServoSink, AnUnboundedTimingFieldIsRefusedAtStart) {
  std::string text = kProfile;
  text.replace(text.find("max_step_interval: 0.05"), 23, "max_step_interval: 1e300");
  const std::string prof = write_file("p23.yaml", text);
  GstElement* e = gst_element_factory_make("servosink", nullptr);
  ASSERT_TRUE(e);
  GstBus* bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  g_object_set(e, "profile", prof.c_str(), "log-location", (tmp_dir() + "/log23.csv").c_str(),
               nullptr);
  EXPECT_EQ(gst_element_set_state(e, GST_STATE_PAUSED), GST_STATE_CHANGE_FAILURE);
  const std::string err = mimic_test::first_error(bus);
  EXPECT_NE(err.find(prof + ":5:29: safety.max_step_interval 1e+300 is outside (0, 0.1] s"),
            std::string::npos)
      << err;
  gst_element_set_state(e, GST_STATE_NULL);
  gst_object_unref(e);
  gst_object_unref(bus);
}

// The home ramp used to reach 2.9x home_velocity while braking, against the docs' promise. What
// it obeys, now stated exactly in docs/robots.md: speed <= max(home_velocity, speed at EOS -
// acceleration x time since EOS), and home_velocity once braked.
TEST_F(ServoSink, HomeRampKeepsToItsStatedEnvelope) {
  std::string text = kProfile;
  text.replace(text.find("home_velocity: 400"), 18, "home_velocity: 30");
  const std::string prof = write_file("p24.yaml", text);
  Sink s(prof, "on-eos=home", "log24.csv");
  s.caps();
  for (int k = 0; k < 8; ++k) ASSERT_EQ(s.push(standing(k / 30.0, -1.2)), GST_FLOW_OK);
  gst_harness_push_event(s.h, gst_event_new_eos());
  const auto sh = shoulder(read_log(s.log));
  ASSERT_GT(sh.size(), 20u);
  const double v_eos = std::abs(std::stod(sh[7].target) - std::stod(sh[6].target)) / 44.444 * 30;
  ASSERT_GT(v_eos, 100);
  const double t_eos = sh[7].time;
  for (std::size_t i = 8; i < sh.size(); ++i) {
    const double dt = sh[i].time - sh[i - 1].time;
    ASSERT_GT(dt, 0);
    const double v = std::abs(std::stod(sh[i].target) - std::stod(sh[i - 1].target)) / 44.444 / dt;
    const double envelope = std::max(30.0, v_eos - 2000 * (sh[i].time - t_eos));
    EXPECT_LE(v, envelope + 1.0 / 44.444 / dt) << "step " << i;  // one unit of rounding
  }
  EXPECT_EQ(sh.back().target, std::to_string(6000 + int(std::lround(44.444 * 10))));  // home 10
}
