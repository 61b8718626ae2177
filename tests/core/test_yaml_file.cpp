// The one YAML loader (core/yaml_file.hpp): duplicate keys refused with file:line:column in every
// YAML file mimic reads (robot and marker profiles, layouts here; pipelines in
// test_cmd_run_validate), and bytes that are not text refused before YAML sees them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "base/error.hpp"
#include "core/layout_file.hpp"
#include "core/marker_profile.hpp"
#include "core/retarget.hpp"
#include "core/yaml_file.hpp"

namespace {
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const mimic::ParseError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a ParseError: ") + e.what();
  }
  return "(no error)";
}
}  // namespace

TEST(YamlFile, DuplicateKeysAreFoundInEveryMappingAtAnyDepth) {
  const auto d = mimic::yaml_duplicate_keys(
      "a: 1\nb:\n  c: [1, 2]\n  d: {x: 1, y: 2, x: 3}\n  c: 4\nlist:\n  - {k: 1}\n  - k: 2\n"
      "    k: 3\na: 5\n");
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[0].line, 4u);
  EXPECT_EQ(d[0].column, 19u);
  EXPECT_EQ(d[0].message, "duplicate key 'x' (first at line 4)");
  EXPECT_EQ(d[1].line, 5u);
  EXPECT_EQ(d[1].message, "duplicate key 'c' (first at line 3)");
  EXPECT_EQ(d[2].line, 9u);
  EXPECT_EQ(d[2].message, "duplicate key 'k' (first at line 8)");
  EXPECT_EQ(d[3].line, 10u);
  EXPECT_EQ(d[3].column, 1u);
  EXPECT_EQ(d[3].message, "duplicate key 'a' (first at line 1)");
  // The same key in different mappings, values equal to keys, and complex keys are fine.
  EXPECT_TRUE(mimic::yaml_duplicate_keys("a: {k: 1}\nb: {k: a}\nc: [a, a]\n? [x]\n: 1\n").empty());
  // Quoted and plain spellings are the same key.
  EXPECT_EQ(mimic::yaml_duplicate_keys("a: 1\n'a': 2\n").size(), 1u);
}

TEST(YamlFile, AliasesAreNotExpandedWhileLooking) {
  // A billion laughs: ten levels of ten aliases each. Looking for duplicates walks the text, not
  // the 10^10 nodes it stands for.
  std::string y = "l0: &l0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 10; ++i) {
    y += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " [";
    for (int j = 0; j < 10; ++j) y += std::string(j ? ", " : "") + "*l" + std::to_string(i - 1);
    y += "]\n";
  }
  EXPECT_TRUE(mimic::yaml_duplicate_keys(y).empty());
}

TEST(YamlFile, LoadRefusesTextProblemsSyntaxAndDuplicates) {
  EXPECT_EQ(error_of([] { mimic::load_yaml("a: 1\nb: \x01\n", "f.yaml"); }),
            "f.yaml:2:4: unexpected control byte 0x01 (binary data?)");
  EXPECT_EQ(error_of([] { mimic::load_yaml("a: 1\nb: caf\xe9\n", "f.yaml"); }),
            "f.yaml:2:7: the file is not UTF-8 text (byte 0xe9 is not valid here)");
  EXPECT_EQ(error_of([] { mimic::load_yaml("a: [1\n", "f.yaml"); }).substr(0, 20),
            "f.yaml:2:1: invalid ");
  EXPECT_EQ(error_of([] { mimic::load_yaml("a: 1\na: 2\n", "f.yaml"); }),
            "f.yaml:2:1: duplicate key 'a' (first at line 1)");
  // A byte order mark and CRLF line ends are text.
  EXPECT_EQ(mimic::load_yaml("\xef\xbb\xbf"
                             "a: 1\r\nb: 2\r\n",
                             "f.yaml")["b"]
                .as<int>(),
            2);
}

// Duplicate keys in robot profiles were accepted and the first one won: a permissive `limits:`
// line above the strict one drove the head over 0..180.
TEST(YamlFile, RobotProfilesRefuseDuplicateKeys) {
  const std::string p = R"(robot: test
controller: maestro
channels: 6
units: {min: 4000, max: 8000}
joints:
  - name: head
    channel: 0
    bone: {from: a, to: b, reference: up}
    calibration: {scale: 40, offset: 6000}
    limits: {min: -90, max: 90, velocity: 900, acceleration: 9000}
    limits: {min: -30, max: 30, velocity: 90, acceleration: 400}
)";
  EXPECT_EQ(error_of([&] { mimic::RobotProfile::parse(p, "robot.yaml"); }),
            "robot.yaml:11:5: duplicate key 'limits' (first at line 10)");
}

TEST(YamlFile, MarkerProfilesAndLayoutsRefuseDuplicateKeys) {
  EXPECT_EQ(error_of([] {
              mimic::MarkerProfile::parse(
                  "markers:\n  - {name: a, color: \"#FF0000\", size: 4, size: 40}\n", "m.yaml");
            }),
            "m.yaml:2:42: duplicate key 'size' (first at line 2)");
  EXPECT_EQ(error_of([] {
              mimic::parse_layout_yaml("dims: 2\nmarkers: [a, b]\nbones: []\nbones: [[a, b]]\n",
                                       "l.yaml");
            }),
            "l.yaml:4:1: duplicate key 'bones' (first at line 3)");
}

// Every YAML file reads its numbers one way (core/yaml_file.hpp yaml_number), whatever the
// locale: a marker profile, a layout's rest pose and a robot profile take and refuse the same
// texts.
TEST(YamlFile, NumbersAreReadOneWayInEveryFile) {
  const auto marker = [](const std::string& size) {
    return error_of([&] {
      mimic::MarkerProfile::parse(
          "markers:\n  - {name: a, color: \"#FF0000\", size: " + size + "}\n", "m.yaml");
    });
  };
  const auto rest = [](const std::string& x) {
    return error_of([&] {
      mimic::parse_layout_with_rest(
          "dims: 2\nmarkers: [a, b]\nbones: [[a, b]]\nrest: {a: [" + x + ", 0], b: [0, 1]}\n",
          "l.yaml");
    });
  };
  const auto robot = [](const std::string& min) {
    return error_of([&] {
      mimic::RobotProfile::parse(
          "robot: test\ncontroller: maestro\nchannels: 6\nunits: {min: " + min + ", max: 8000}\n",
          "r.yaml");
    });
  };
  for (const std::string good : {"4", "+4", "4.", "4.0e0", "\"4\""}) {
    EXPECT_EQ(marker(good), "(no error)") << good;
    EXPECT_EQ(rest(good), "(no error)") << good;
    EXPECT_THAT(robot(good), ::testing::Not(::testing::HasSubstr("units.min"))) << good;
  }
  for (const std::string bad : {".inf", "inf", "0x10", "\"4,0\"", "1e400", "1e-400", "[4]", "{}"}) {
    EXPECT_THAT(marker(bad), ::testing::HasSubstr("size: expected a finite number, found ")) << bad;
    EXPECT_THAT(rest(bad), ::testing::HasSubstr("expected a number within +-1e6 for the rest x"))
        << bad;
    EXPECT_THAT(robot(bad), ::testing::HasSubstr("units.min must be a finite number, found "))
        << bad;
  }
}

// Found by make fuzz (corpus/profiles/a-list-as-a-key-threw-yaml-cpps-conversion-error): a list as
// a key, valid YAML, threw yaml-cpp's TypedBadConversion out of the profile readers, a message
// naming neither file nor place (and an exception that is not mimic::Error).
TEST(YamlFile, AKeyThatIsNotANameIsRefusedWithItsPlace) {
  EXPECT_EQ(error_of([] {
              mimic::MarkerProfile::parse(
                  "markers:\n  - name: a\n    hsv: {h: [0, 20], s: [0.4, 1], [v]: [0.3, 1]}\n",
                  "m.yaml");
            }),
            "m.yaml:3:36: marker 'a': hsv: a key must be a name, not a list or a mapping");
  EXPECT_EQ(error_of([] {
              mimic::RobotProfile::parse("robot: test\n[controller]: maestro\n", "r.yaml");
            }),
            "r.yaml:2:1: a key in the profile must be a name, not a list or a mapping");
  // Found the same way (corpus/profiles/a-key-holding-a-newline-made-a-two-line-error): an unknown
  // key is quoted as one printable line.
  EXPECT_EQ(error_of([] { mimic::RobotProfile::parse("robot: test\n\"a\\nb\": 1\n", "r.yaml"); }),
            "r.yaml:2:1: unknown key 'a\\x0ab' in the profile (expected one of: robot, controller, "
            "channels, units, safety, joints)");
  EXPECT_EQ(error_of([] { mimic::MarkerProfile::parse("\"a\\nb\": 1\n", "m.yaml"); }),
            "m.yaml:1:1: profile: unknown key 'a\\x0ab' (expected one of markers, bones, adapt, "
            "frame-height)");
  // And a number holding a newline (make fuzz, profiles, third run).
  EXPECT_EQ(error_of([] {
              mimic::MarkerProfile::parse(
                  "markers:\n  - name: a\n    hsv: {h: [0, 20], s: [0.4, 1], v: [\"0\\n1\", 1]}\n",
                  "m.yaml");
            }),
            "m.yaml:3:40: marker 'a': hsv.v: expected a finite number, found '0\\x0a1'");
  // The robot profile's numbers are read the same way (its message quoted the newline raw).
  EXPECT_EQ(
      error_of([] {
        mimic::RobotProfile::parse(
            "robot: test\ncontroller: maestro\nchannels: 6\nunits: {min: \"4\\n0\", max: 8000}\n",
            "r.yaml");
      }),
      "r.yaml:4:14: units.min must be a finite number, found '4\\x0a0'");
  // And a marker name holding a newline (make fuzz, profiles, session 7's 600 s run).
  EXPECT_EQ(
      error_of([] {
        mimic::MarkerProfile::parse(
            "markers:\n  - name: \"a\\nb\"\n    hsv: {h: [0, 20], s: [0.4, 1], v: [0.3, 1]}\n",
            "m.yaml");
      }),
      "m.yaml:2:11: marker name 'a\\x0ab' is not made of [A-Za-z0-9_.]");
}

// A directory as a profile or layout said "must be a mapping" / "the file is empty".
TEST(YamlFile, ADirectoryIsADirectory) {
  const std::string d = MIMIC_SOURCE_DIR "/pipelines";
  EXPECT_NE(
      error_of([&] { mimic::RobotProfile::load(d); }).find(": is a directory, not a robot profile"),
      std::string::npos);
  EXPECT_NE(error_of([&] {
              mimic::MarkerProfile::load(d);
            }).find(": is a directory, not a marker profile"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              mimic::MarkerProfile::load("/dev/zero");
            }).find("/dev/zero: is a character device, not a marker profile"),
            std::string::npos);
  EXPECT_NE(
      error_of([&] { mimic::read_layout_file(d); }).find(": is a directory, not a layout file"),
      std::string::npos);
}
