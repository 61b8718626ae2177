// Layout files (YAML): round trip and exact errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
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
            "l.yaml:3:1: unknown key 'colour', expected 'dims', 'markers' or 'bones'");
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
