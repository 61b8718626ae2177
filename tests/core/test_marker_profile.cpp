#include <gtest/gtest.h>

#include "base/error.hpp"
#include "core/humanoid.hpp"
#include "core/marker_profile.hpp"

using mimic::MarkerProfile;

TEST(TrackProfile, ParsesRangesAndReferenceColours) {
  const auto p = MarkerProfile::parse(R"(
adapt: 0.1
markers:
  - {name: head, hsv: {h: [350, 10], s: [0.5, 1], v: [0.3, 1]}, size: 6}
  - name: lhand
    colour: "#00FF00"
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
  EXPECT_EQ(q.markers[1].colour, "#00FF00");
  EXPECT_TRUE(p.warnings.empty());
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
  EXPECT_EQ(error_of("markers:\n  - {name: a, colour: \"#12345\"}\n"),
            "p.yaml:2:23: marker 'a': colour: expected \"#RRGGBB\"");
  EXPECT_EQ(error_of("markers:\n  - {name: a, color: \"#12345\"}\n"),
            "p.yaml:2:22: marker 'a': color: expected \"#RRGGBB\"");
  EXPECT_EQ(error_of("markers:\n  - {name: a, color: \"#ff0000\", colour: \"#ff0000\"}\n"),
            "p.yaml:2:22: marker 'a': 'color' and 'colour' are one key, give it once");
  EXPECT_EQ(error_of("markers:\n  - {name: a, colour: \"#ff0000\", hsv: {h: [0, 9], s: [0, 1], "
                     "v: [0, 1]}}\n"),
            "p.yaml:2:5: marker 'a': give either 'hsv' or 'colour', not both");
  EXPECT_EQ(error_of("markers:\n  - {name: a}\n"),
            "p.yaml:2:5: marker 'a': needs 'hsv' or 'colour'");
  EXPECT_EQ(error_of("markers:\n  - {name: a, colour: \"#ff0000\", colr: 1}\n"),
            "p.yaml:2:34: marker: unknown key 'colr' (expected one of name, hsv, colour, color, "
            "tolerance, size, position)");
  EXPECT_EQ(
      error_of("markers:\n  - {name: a, color: \"#ff0000\"}\n  - {name: a, color: \"#00ff00\"}\n"),
      "p.yaml:3:12: marker name 'a' appears twice");
  EXPECT_EQ(error_of("markers:\n  - {name: a, color: \"#ff0000\", size: x}\n"),
            "p.yaml:2:39: marker 'a': size: expected a finite number, found 'x'");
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
  // Both carry the figure's bones (#14: what is tracked renders as a stick figure).
  EXPECT_EQ(def.layout(), mimic::humanoid::layout());
  EXPECT_EQ(shipped.layout(), mimic::humanoid::layout());
  EXPECT_EQ(def.bones.size(), 10u);
}

TEST(TrackProfile, ColorIsReadAsColourWithAWarning) {
  const auto p = MarkerProfile::parse(
      "markers:\n  - {name: a, colour: \"#ff0000\"}\n  - {name: b, color: \"#00ff00\"}\n",
      "p.yaml");
  ASSERT_EQ(p.markers.size(), 2u);
  EXPECT_EQ(p.markers[1].colour, "#00ff00");
  ASSERT_EQ(p.warnings.size(), 1u);
  EXPECT_EQ(p.warnings[0],
            "p.yaml:3:22: marker 'b': 'color' read as 'colour' (the key mimic writes)");
  // Written back with the one spelling.
  const std::string y = p.to_yaml();
  EXPECT_EQ(y.find("color:"), std::string::npos) << y;
  EXPECT_TRUE(MarkerProfile::parse(y).warnings.empty());
}

TEST(TrackProfile, BonesAreReadCheckedAndWrittenBack) {
  const auto p = MarkerProfile::parse(R"(
markers:
  - {name: head, colour: "#ff0000"}
  - {name: neck, colour: "#00ff00"}
  - {name: hand, colour: "#0000ff"}
bones: [[head, neck], [neck, hand]]
)");
  ASSERT_EQ(p.bones.size(), 2u);
  EXPECT_EQ(p.bones[1], (mimic::Bone{1, 2}));
  EXPECT_EQ(p.layout().bones_string(), "head-neck,neck-hand");
  EXPECT_EQ(p.layout().names_string(), "head,neck,hand");
  const auto q = MarkerProfile::parse(p.to_yaml());
  EXPECT_EQ(q.bones, p.bones);

  const std::string m =
      "markers:\n  - {name: a, colour: \"#ff0000\"}\n  - {name: b, colour: "
      "\"#00ff00\"}\n";
  EXPECT_EQ(error_of(m + "bones: [[a, c]]\n"),
            "p.yaml:4:13: bone end 'c' is not one of the markers");
  EXPECT_EQ(error_of(m + "bones: [[a, a]]\n"), "p.yaml:4:9: bone joins marker 'a' to itself");
  EXPECT_EQ(error_of(m + "bones: [[a, b], [b, a]]\n"), "p.yaml:4:17: bone b-a given twice");
  EXPECT_EQ(error_of(m + "bones: [a, b]\n"), "p.yaml:4:9: bone: expected [name, name]");
  EXPECT_EQ(error_of(m + "bones: a\n"), "p.yaml:4:8: bones: expected a list of [name, name] pairs");
}

TEST(TrackProfile, OverlappingWindowsAreWarnedAboutByName) {
  const auto p = MarkerProfile::parse(R"(
markers:
  - {name: red,    hsv: {h: [350, 12], s: [0.5, 1], v: [0.3, 1]}}
  - {name: orange, hsv: {h: [8, 30], s: [0.5, 1], v: [0.3, 1]}}
  - {name: pale,   hsv: {h: [0, 30], s: [0.1, 0.4], v: [0.5, 1]}}
  - {name: twin1,  colour: "#0000ff"}
  - {name: twin2,  colour: "#0000ff"}
)",
                                      "p.yaml");
  // red/orange overlap in hue 8..12; pale has other saturations; the twins share one colour on
  // purpose.
  ASSERT_EQ(p.warnings.size(), 1u) << p.warnings[0];
  EXPECT_EQ(p.warnings[0],
            "p.yaml:4:5: markers 'red' and 'orange' have overlapping colour windows (hue 8..12, "
            "saturation 0.5..1, value 0.3..1): a pixel in both goes to the closer colour, and "
            "either marker may lose pixels");
  const auto o = mimic::window_overlaps(p.markers);
  ASSERT_EQ(o.size(), 1u);
  EXPECT_EQ(o[0].a, 0u);
  EXPECT_EQ(o[0].b, 1u);
  // The shipped humanoid profile has none.
  EXPECT_TRUE(mimic::window_overlaps(mimic::default_marker_profile().markers).empty());
}
