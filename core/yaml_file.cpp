#include "core/yaml_file.hpp"

#include <yaml-cpp/eventhandler.h>

#include <cstdio>
#include <map>
#include <sstream>

#include "base/error.hpp"
#include "base/numbers.hpp"
#include "base/text.hpp"
#include "core/marker_csv.hpp"  // printable_excerpt

namespace mimic {

namespace {

std::string excerpt(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size() && i < 40; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", unsigned(c));
      out += buf;
    } else {
      out += char(c);
    }
  }
  if (s.size() > 40) out += "...";
  return out;
}

// Finds duplicate keys on the event stream: one frame per open collection.
class DuplicateFinder : public YAML::EventHandler {
 public:
  std::vector<YamlProblem> found;

  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t) override { node(m, nullptr); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override { node(m, nullptr); }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t,
                const std::string& value) override {
    node(m, &value);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    node(m, nullptr, true);
    stack_.push_back(Frame{false, true, {}});
  }
  void OnSequenceEnd() override { end(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    node(m, nullptr, true);
    stack_.push_back(Frame{true, true, {}});
  }
  void OnMapEnd() override { end(); }

 private:
  struct Frame {
    bool map;
    bool expect_key;
    std::map<std::string, std::pair<std::size_t, std::size_t>> keys;
  };
  // A node begins in the current collection. Scalars and aliases are complete at once; a
  // collection is complete at its end event.
  void node(const YAML::Mark& m, const std::string* scalar, bool opens = false) {
    if (stack_.empty()) return;
    Frame& f = stack_.back();
    if (f.map && f.expect_key && scalar) {
      const std::size_t line = std::size_t(m.line) + 1, col = std::size_t(m.column) + 1;
      auto [it, fresh] = f.keys.emplace(*scalar, std::make_pair(line, col));
      if (!fresh)
        found.push_back({line, col,
                         "duplicate key '" + excerpt(*scalar) + "' (first at line " +
                             std::to_string(it->second.first) + ")"});
    }
    if (!opens) toggle();
  }
  void toggle() {
    if (!stack_.empty() && stack_.back().map) stack_.back().expect_key = !stack_.back().expect_key;
  }
  void end() {
    if (!stack_.empty()) stack_.pop_back();
    toggle();  // the collection that ended was a key or a value of its parent
  }
  std::vector<Frame> stack_;
};

}  // namespace

std::vector<YamlProblem> yaml_text_problems(std::string_view text) {
  std::vector<YamlProblem> out;
  std::size_t start = 0;
  if (text.substr(0, 3) == "\xef\xbb\xbf") start = 3;
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = start; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') {
      ++line;
      line_start = i + 1;
      continue;
    }
    if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "0x%02x", unsigned(c));
      out.push_back({line, i - line_start + 1,
                     std::string("unexpected control byte ") + buf + " (binary data?)"});
      return out;
    }
  }
  std::size_t bad = 0;
  if (!valid_utf8(text.substr(start), &bad)) {
    bad += start;
    std::size_t l = 1, ls = 0;
    for (std::size_t i = 0; i < bad; ++i)
      if (text[i] == '\n') {
        ++l;
        ls = i + 1;
      }
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%02x", unsigned(static_cast<unsigned char>(text[bad])));
    out.push_back({l, bad - ls + 1,
                   std::string("the file is not UTF-8 text (byte ") + buf + " is not valid here)"});
  }
  return out;
}

std::vector<YamlProblem> yaml_duplicate_keys(std::string_view text) {
  std::istringstream in{std::string(text)};
  DuplicateFinder finder;
  try {
    YAML::Parser parser(in);
    parser.HandleNextDocument(finder);
  } catch (const YAML::Exception&) {
    // The syntax error itself is reported by the loader.
  }
  return std::move(finder.found);
}

YAML::Node load_yaml(std::string_view text, const std::string& source) {
  for (const YamlProblem& p : yaml_text_problems(text))
    throw ParseError(source, p.line, p.column, p.message);
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    if (e.mark.is_null()) throw ParseError(source, 0, 0, "invalid YAML: " + e.msg);
    throw ParseError(source, std::size_t(e.mark.line) + 1, std::size_t(e.mark.column) + 1,
                     "invalid YAML: " + e.msg);
  }
  for (const YamlProblem& p : yaml_duplicate_keys(text))
    throw ParseError(source, p.line, p.column, p.message);
  return root;
}

YAML::Node read_yaml_file(const std::string& path, const FileKind& kind) {
  return load_yaml(read_file(path, kind), path);
}

std::optional<double> yaml_number(const YAML::Node& n) {
  if (!n.IsDefined() || !n.IsScalar()) return std::nullopt;
  return number_from_text(n.Scalar());
}

std::string yaml_found(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsMap()) return "a map";
  if (n.IsSequence()) return "a list";
  return "'" + printable_excerpt(n.Scalar()) + "'";
}

}  // namespace mimic
