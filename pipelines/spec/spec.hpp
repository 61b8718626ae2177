// A declarative pipeline file (docs/pipelines.md): YAML -> Spec, with parameters substituted and
// every place remembered, so that each problem found later can name file:line:column.
//
// This part knows nothing of GStreamer; build.hpp turns a Spec into a GstPipeline.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace mimic::pipelines {

// A place in the pipeline file, 1-based; 0 means unknown (the whole line or file).
struct Pos {
  std::size_t line = 0;
  std::size_t column = 0;
};

// One problem: "where:line:column: message". `where` is the file, or "--set x=y" for a problem on
// the command line.
struct Problem {
  std::string where;
  Pos pos;
  std::string message;
  std::string str() const;
};

// Every problem found, in the order of the file.
class Diagnostics {
 public:
  explicit Diagnostics(std::string file) : file_(std::move(file)) {}
  void add(Pos pos, std::string message);
  void add_at(std::string where, std::string message);  // not in the file (command line)
  bool empty() const { return problems_.empty(); }
  std::size_t size() const { return problems_.size(); }
  // Command-line problems first, then the file's by line and column (stable).
  std::vector<Problem> sorted() const;
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::vector<Problem> problems_;
};

// A string from the file after ${name} substitution.
struct Text {
  std::string value;
  Pos pos;
  // The value begins with a parameter given by --set, so a relative path in it is relative to the
  // current directory rather than to the pipeline file.
  bool from_cli = false;
  // A ${name} in it could not be substituted (already reported): checks of the value are skipped.
  bool broken = false;
};

struct Param {
  enum class Type { Any, String, Int, Double, Bool };
  std::string name;
  Pos pos;
  std::optional<std::string> value;  // nullopt: no default and not set
  Type type = Type::Any;
  bool path = false;  // a path: default relative to the file, --set relative to the current dir
  bool from_cli = false;
  std::string description;
  std::vector<std::string> choices;  // `choices:`: the only values allowed (empty: any)
};

struct Property {
  std::string name;
  Pos name_pos;
  Pos value_pos;
  bool is_list = false;     // a YAML sequence (flags: [a, b])
  std::vector<Text> items;  // one item for a scalar
};

struct Element {
  std::string factory;  // "capsfilter" for a `caps:` item
  Pos pos;              // the item
  Pos factory_pos;      // the `element:` (or `caps:`) value
  std::string name;     // given or generated (factory + index, like GStreamer)
  bool named = false;
  Pos name_pos;
  std::vector<Property> properties;
};

struct Link {
  std::size_t src = 0;
  std::string src_pad;  // empty: any compatible pad
  std::size_t sink = 0;
  std::string sink_pad;
  Pos pos;  // where the link is written (the downstream item, or the from:/to:)
};

struct Restart {
  enum class Policy { Never, OnError };
  Policy policy = Policy::Never;
  int max = 5;                // restarts before giving up
  double backoff = 1.0;       // seconds before the first restart, doubled after each
  double max_backoff = 30.0;  // the doubling stops here
  double reset_after = 60.0;  // a run that lasted this long resets the count and the back-off
  Pos pos;
};

struct Spec {
  std::string file;  // as given
  std::string dir;   // absolute directory of the file: relative paths in it start here
  std::string cwd;   // absolute current directory: relative paths from --set start here
  std::string name;
  std::string description;
  std::vector<Param> params;
  std::optional<Text> launch;  // a gst-launch-1.0 description instead of pipeline/branches
  std::vector<Element> elements;
  std::vector<Link> links;
  Restart restart;
  std::string source;  // the file's text
};

// Reads and checks the file; every problem goes to `diag` (the Spec is complete only when `diag`
// stays empty). `sets` are the command line's "name=value" overrides.
Spec load_spec(const std::string& path, const std::vector<std::string>& sets, Diagnostics& diag);

// The same from text already in memory (tests); `path` names it in messages and gives the dir.
Spec parse_spec(const std::string& path, const std::string& text,
                const std::vector<std::string>& sets, Diagnostics& diag);

// Line and column (1-based) of a byte offset in `text`.
Pos pos_at(const std::string& text, std::size_t offset);

// Looks for `needle` in `text` from `from` and returns its place, or `fallback`.
Pos find_pos(const std::string& text, std::size_t from, const std::string& needle, Pos fallback);

// Resolves a relative path against `dir`; absolute paths and URIs (scheme://) are left alone.
std::string resolve_path(const std::string& dir, const std::string& path);

// Parses "1.5s", "200ms", "2m", "3" (seconds). False when it is none of these.
bool parse_duration(const std::string& text, double& seconds);

}  // namespace mimic::pipelines
