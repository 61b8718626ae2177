// Layout files (YAML): round trip and exact errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "core/capture_scene.hpp"
#include "core/layout_file.hpp"

using namespace mimic;

namespace {
std::string error_of(const std::string& text) {
  try {
    parse_layout_yaml(text, "l.yaml");
  } catch (const ParseError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST(IoLayoutFile, RoundTrip) {
  Layout l({"head", "neck", "r.hand", "null"}, 3, {{0, 1}, {1, 2}, {3, 1}});
  const std::string y = layout_yaml(l);
  EXPECT_EQ(y,
            "dims: 3\nmarkers: [head, neck, r.hand, 'null']\n"
            "bones: [[head, neck], [neck, r.hand], ['null', neck]]\n");
  EXPECT_EQ(parse_layout_yaml(y, "l.yaml"), l);
  Layout nobones({"a"}, 2);
  EXPECT_EQ(parse_layout_yaml(layout_yaml(nobones), "l.yaml"), nobones);
  // Block style and comments are YAML too.
  EXPECT_EQ(parse_layout_yaml("# a comment\ndims: 2\nmarkers:\n  - a\n  - b\nbones:\n  - [a, b]\n",
                              "l.yaml"),
            Layout({"a", "b"}, 2, {{0, 1}}));
  EXPECT_EQ(parse_layout_yaml("dims: 2\nmarkers: [a]\n", "l.yaml"), Layout({"a"}, 2));

  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("mimic-io-layout-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "x.layout.yaml").string();
  write_layout_file(path, l);
  EXPECT_EQ(read_layout_file(path), l);
  EXPECT_THROW(read_layout_file((dir / "absent.yaml").string()), Error);
  fs::remove_all(dir);
}

TEST(IoLayoutFile, RefusesMalformedFiles) {
  EXPECT_EQ(error_of(""),
            "l.yaml:1:1: empty layout file, expected a map with 'dims', 'markers' and 'bones'");
  EXPECT_EQ(error_of("- a\n- b\n"),
            "l.yaml:1:1: expected a map with 'dims', 'markers' and 'bones', found a list");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b\n"),
            "l.yaml:3:1: invalid YAML: end of sequence flow not found");
  EXPECT_EQ(error_of(std::string("dims: 2\nmark\0ers: [a]\n", 22)),
            "l.yaml:2:5: unexpected control byte 0x00 (binary data?)");
  EXPECT_EQ(error_of("dims: 4\nmarkers: [a]\n"), "l.yaml:1:7: expected dims 2 or 3, found '4'");
  EXPECT_EQ(error_of("dims: [2]\nmarkers: [a]\n"),
            "l.yaml:1:7: expected dims 2 or 3, found a list");
  EXPECT_EQ(error_of("markers: [a]\n"), "l.yaml:1:1: missing 'dims: 2' or 'dims: 3'");
  EXPECT_EQ(error_of("dims: 2\n"), "l.yaml:1:1: missing 'markers: [name, ...]'");
  EXPECT_EQ(error_of("dims: 2\nmarkers: a\n"),
            "l.yaml:2:10: expected 'markers' to be a list of names, found 'a'");
  EXPECT_EQ(error_of("dims: 2\nmarkers: []\n"),
            "l.yaml:2:10: expected 'markers' to be a list of names, found a list");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b c]\n"),
            "l.yaml:2:14: expected a marker name made of [A-Za-z0-9_.], found 'b c'");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, [b]]\n"),
            "l.yaml:2:14: expected a marker name made of [A-Za-z0-9_.], found a list");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b, a]\n"), "l.yaml:2:17: marker 'a' appears twice");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a]\ncolour: red\n"),
            "l.yaml:3:1: unknown key 'colour', expected 'dims', 'markers', 'bones' or 'rest'");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a]\ndims: 3\n"),
            "l.yaml:3:1: duplicate key 'dims' (first at line 1)");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b]\nbones: [[a, c]]\n"),
            "l.yaml:3:13: bone end 'c' is not one of the markers");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b]\nbones: [[a, b, a]]\n"),
            "l.yaml:3:9: expected a bone [name, name], found a list");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b]\nbones: [a-b]\n"),
            "l.yaml:3:9: expected a bone [name, name], found 'a-b'");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b]\nbones: [[b, b]]\n"),
            "l.yaml:3:9: bone joins marker 'b' to itself");
  EXPECT_EQ(error_of("dims: 2\nmarkers: [a, b]\nbones: a\n"),
            "l.yaml:3:8: expected 'bones' to be a list of [name, name] pairs, found 'a'");
}

// The optional rest pose: where each marker sits on the figure standing at rest.
TEST(IoLayoutFile, RestPoseRoundTripAndOldFilesStillRead) {
  const Layout l({"head", "neck", "null"}, 2, {{0, 1}, {1, 2}});
  const RestPose rest = {{0, -0.93}, {0, -0.82}, {-0.125, 1e-3}};
  const std::string y = layout_yaml(l, rest);
  EXPECT_EQ(y,
            "dims: 2\nmarkers: [head, neck, 'null']\nbones: [[head, neck], [neck, 'null']]\n"
            "rest:\n  head: [0, -0.93]\n  neck: [0, -0.82]\n  'null': [-0.125, 0.001]\n");
  EXPECT_EQ(parse_layout_with_rest(y, "l.yaml"), (LayoutFile{l, rest}));
  // The layout alone drops the rest pose; a file without one has none.
  EXPECT_EQ(parse_layout_yaml(y, "l.yaml"), l);
  EXPECT_TRUE(parse_layout_with_rest(layout_yaml(l), "l.yaml").rest.empty());
  EXPECT_EQ(layout_yaml(l),
            "dims: 2\nmarkers: [head, neck, 'null']\n"
            "bones: [[head, neck], [neck, 'null']]\n");
  // Any order of the map, flow style, 3-D layouts (the rest pose is what a camera sees: 2-D).
  EXPECT_EQ(parse_layout_with_rest("dims: 3\nmarkers: [a, b]\nrest: {b: [1, 2.5], a: [-1, 0]}\n",
                                   "l.yaml"),
            (LayoutFile{Layout({"a", "b"}, 3), {{-1, 0}, {1, 2.5}}}));
  EXPECT_TRUE(parse_layout_with_rest("dims: 2\nmarkers: [a]\nrest:\n", "l.yaml").rest.empty());
  EXPECT_THROW(layout_yaml(l, {{0, 0}}), Error);
  EXPECT_THROW(layout_yaml(l, {{1, 1}, {1, 1}, {1, 1}}), Error);

  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("mimic-io-rest-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "x.layout.yaml").string();
  write_layout_file(path, l, rest);
  EXPECT_EQ(read_layout_with_rest(path), (LayoutFile{l, rest}));
  EXPECT_EQ(read_layout_file(path), l);
  fs::remove_all(dir);
}

TEST(IoLayoutFile, RefusesABadRestPoseNamingTheLine) {
  const std::string head = "dims: 2\nmarkers: [a, b]\n";
  EXPECT_EQ(error_of(head + "rest: [[0, 0], [1, 1]]\n"),
            "l.yaml:3:7: expected 'rest' to be a map of marker: [x, y], found a list");
  EXPECT_EQ(error_of(head + "rest:\n  a: [0, 0]\n  c: [1, 1]\n"),
            "l.yaml:5:3: rest position for 'c', which is not one of the markers");
  EXPECT_EQ(error_of(head + "rest:\n  a: [0, 0]\n  b: [1]\n"),
            "l.yaml:5:6: expected the rest position of 'b' as [x, y], found a list");
  EXPECT_EQ(error_of(head + "rest:\n  a: [0, 0]\n  b: 1\n"),
            "l.yaml:5:6: expected the rest position of 'b' as [x, y], found '1'");
  EXPECT_EQ(error_of(head + "rest:\n  a: [0, 0]\n  b: [1, up]\n"),
            "l.yaml:5:10: expected a number within +-1e6 for the rest y of 'b', found 'up'");
  EXPECT_EQ(error_of(head + "rest:\n  a: [.nan, 0]\n  b: [1, 1]\n"),
            "l.yaml:4:7: expected a number within +-1e6 for the rest x of 'a', found '.nan'");
  EXPECT_EQ(error_of(head + "rest:\n  a: [2e6, 0]\n  b: [1, 1]\n"),
            "l.yaml:4:7: expected a number within +-1e6 for the rest x of 'a', found '2e6'");
  EXPECT_EQ(error_of(head + "rest:\n  a: [[0], 0]\n  b: [1, 1]\n"),
            "l.yaml:4:7: expected a number within +-1e6 for the rest x of 'a', found a list");
  EXPECT_EQ(error_of(head + "rest:\n  a: [0, 0]\n"),
            "l.yaml:4:3: the rest pose lacks marker 'b' (give every marker's [x, y], or no rest "
            "pose)");
  EXPECT_EQ(error_of(head + "rest:\n  a: [1, 2]\n  b: [1, 2]\n"),
            "l.yaml:4:3: the rest pose puts every marker at one point");
  EXPECT_EQ(error_of(head + "rest:\n  a: [0, 0]\n  a: [1, 1]\n  b: [1, 1]\n"),
            "l.yaml:5:3: duplicate key 'a' (first at line 4)");
}

// The body suit's layout file (pipelines/profiles/body13.layout.yaml) is the capture benchmark's
// suit: its markers and bones, and a rest pose that stands upright (head above neck above hip
// above knees above ankles) with the figure's left side at larger x.
TEST(IoLayoutFile, TheBodySuitLayoutIsTheCaptureSuitsWithAnUprightRestPose) {
  const LayoutFile f = read_layout_with_rest(std::string(MIMIC_SOURCE_DIR) +
                                             "/pipelines/profiles/body13.layout.yaml");
  EXPECT_EQ(f.layout, capture::layout());
  ASSERT_EQ(f.rest.size(), f.layout.size());
  auto y = [&](const char* n) { return f.rest[*f.layout.index_of(n)][1]; };
  auto x = [&](const char* n) { return f.rest[*f.layout.index_of(n)][0]; };
  EXPECT_LT(y("head"), y("neck"));
  EXPECT_LT(y("neck"), y("hip"));
  EXPECT_LT(y("hip"), y("l_knee"));
  EXPECT_LT(y("l_knee"), y("l_ankle"));
  for (const char* part : {"shoulder", "elbow", "wrist", "knee", "ankle"})
    EXPECT_GT(x((std::string("l_") + part).c_str()), x((std::string("r_") + part).c_str())) << part;
}

TEST(IoLayoutFile, RandomDamageGivesOnlyParseErrors) {
  const std::string good = layout_yaml(Layout({"a", "b", "c"}, 2, {{0, 1}, {1, 2}}));
  std::mt19937 rng(99);
  std::size_t refused = 0;
  for (int i = 0; i < 1500; ++i) {
    std::string t = good;
    if (i < int(good.size())) {
      t = good.substr(0, std::size_t(i));
    } else {
      for (int e = 0; e < 1 + int(rng() % 3); ++e) t[rng() % t.size()] = char(rng() % 256);
    }
    try {
      parse_layout_yaml(t, "l.yaml");
    } catch (const ParseError& e) {
      ++refused;
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a ParseError: " << e.what();
    }
  }
  EXPECT_GT(refused, 500u);
  // Deep nesting is refused, not a stack overflow.
  EXPECT_THROW(parse_layout_yaml("dims: 2\nmarkers: " + std::string(5000, '[') + "\n", "l.yaml"),
               ParseError);
}
