#include <gtest/gtest.h>

#include "core/error.hpp"
#include "core/marker_profile.hpp"

using mimic::MarkerProfile;

TEST(TrackProfile, ParsesRangesAndReferenceColours) {
  const auto p = MarkerProfile::parse(R"(
adapt: 0.1
markers:
  - {name: head, hsv: {h: [350, 10], s: [0.5, 1], v: [0.3, 1]}, size: 6}
  - name: lhand
    color: "#00FF00"
    tolerance: 0.2
    size: 4.5
    position: [0.25, 0.5]
)");
  ASSERT_EQ(p.markers.size(), 2u);
  EXPECT_DOUBLE_EQ(p.adapt, 0.1);
  EXPECT_EQ(p.markers[0].name, "head");
  EXPECT_DOUBLE_EQ(p.markers[0].hsv.h_lo, 350);
  EXPECT_DOUBLE_EQ(p.markers[0].hsv.h_hi, 10);
  EXPECT_TRUE(p.markers[0].hsv.contains(355, 0.8, 0.8));
  EXPECT_TRUE(p.markers[0].hsv.contains(5, 0.8, 0.8));
  EXPECT_FALSE(p.markers[0].hsv.contains(20, 0.8, 0.8));
  EXPECT_FALSE(p.markers[0].hsv.contains(0, 0.3, 0.8));
  // Green +-18 degrees, s 0.7..1, v 0.5..1.
  const auto& g = p.markers[1].hsv;
  EXPECT_NEAR(g.h_lo, 102, 1e-9);
  EXPECT_NEAR(g.h_hi, 138, 1e-9);
  EXPECT_NEAR(g.s_lo, 0.7, 1e-9);
  EXPECT_NEAR(g.v_lo, 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(p.markers[1].size, 4.5);
  ASSERT_TRUE(p.markers[1].position.has_value());
  EXPECT_DOUBLE_EQ((*p.markers[1].position)[0], 0.25);
  // Round trip through YAML.
  const auto q = MarkerProfile::parse(p.to_yaml());
  ASSERT_EQ(q.markers.size(), 2u);
  EXPECT_NEAR(q.markers[0].hsv.h_lo, 350, 1e-3);
  EXPECT_NEAR(q.markers[1].hsv.h_lo, 102, 1e-3);
  EXPECT_EQ(q.markers[1].color, "#00FF00");
}

static std::string error_of(const std::string& text) {
  try {
    MarkerProfile::parse(text, "p.yaml");
  } catch (const mimic::Error& e) {
    return e.what();
  }
  return "";
}

TEST(TrackProfile, ErrorsNameFileLineAndColumn) {
  EXPECT_EQ(error_of("markers:\n  - {name: a, hsv: {h: [0, 10], s: [0.5, 2], v: [0, 1]}}\n"),
            "p.yaml:2:42: marker 'a': hsv.s: 2 is outside [0, 1]");
  EXPECT_EQ(error_of("markers:\n  - {name: a, color: \"#12345\"}\n"),
            "p.yaml:2:22: marker 'a': color: expected \"#RRGGBB\"");
  EXPECT_EQ(error_of("markers:\n  - {name: a}\n"),
            "p.yaml:2:5: marker 'a': needs 'hsv' or 'color'");
  EXPECT_EQ(error_of("markers:\n  - {name: a, color: \"#ff0000\", colour: 1}\n"),
            "p.yaml:2:33: marker: unknown key 'colour' (expected one of name, hsv, color, "
            "tolerance, size, position)");
  EXPECT_EQ(
      error_of("markers:\n  - {name: a, color: \"#ff0000\"}\n  - {name: a, color: \"#00ff00\"}\n"),
      "p.yaml:3:12: marker name 'a' appears twice");
  EXPECT_EQ(error_of("markers:\n  - {name: a, color: \"#ff0000\", size: x}\n"),
            "p.yaml:2:39: marker 'a': size: expected a number, got 'x'");
  EXPECT_NE(error_of("markers: [\n"), "");
  EXPECT_EQ(error_of("markers: []\n"),
            "p.yaml:1:10: markers: expected a non-empty list of markers");
  EXPECT_THROW(MarkerProfile::load("/nonexistent/profile.yaml"), mimic::Error);
}

TEST(TrackProfile, ColourConversionsRoundTrip) {
  for (double h : {0.0, 45.0, 120.0, 200.0, 300.0, 359.0}) {
    double r, g, b, h2, s2, v2;
    mimic::hsv_to_rgb(h, 0.8, 0.6, r, g, b);
    mimic::rgb_to_hsv(r, g, b, h2, s2, v2);
    EXPECT_NEAR(h2, h, 1e-6);
    EXPECT_NEAR(s2, 0.8, 1e-9);
    EXPECT_NEAR(v2, 0.6, 1e-9);
  }
}

TEST(TrackProfile, ShippedHumanoidProfileIsTheDefault) {
  const auto shipped =
      MarkerProfile::load(MIMIC_SOURCE_DIR "/pipelines/profiles/humanoid-markers.yaml");
  const auto def = mimic::default_marker_profile();
  ASSERT_EQ(shipped.markers.size(), def.markers.size());
  EXPECT_EQ(shipped.frame_height, def.frame_height);
  for (std::size_t k = 0; k < def.markers.size(); ++k) {
    const auto& a = shipped.markers[k];
    const auto& b = def.markers[k];
    EXPECT_EQ(a.name, b.name);
    EXPECT_NEAR(a.hsv.h_lo, b.hsv.h_lo, 0.01) << a.name;
    EXPECT_NEAR(a.hsv.h_hi, b.hsv.h_hi, 0.01) << a.name;
    EXPECT_NEAR(a.hsv.s_lo, b.hsv.s_lo, 1e-9) << a.name;
    EXPECT_NEAR(a.hsv.v_lo, b.hsv.v_lo, 1e-9) << a.name;
    EXPECT_NEAR(a.size, b.size, 0.01) << a.name;
    ASSERT_TRUE(a.position && b.position);
    EXPECT_NEAR((*a.position)[0], (*b.position)[0], 1e-3) << a.name;
    EXPECT_NEAR((*a.position)[1], (*b.position)[1], 1e-3) << a.name;
  }
}
