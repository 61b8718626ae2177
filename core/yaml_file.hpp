// The one way mimic reads YAML (pipelines, marker and robot profiles, layout files): the bytes are
// checked first (UTF-8, no control characters but tab and line ends), then parsed, and every
// mapping is checked for duplicate keys, which yaml-cpp would silently resolve to the first one
// (a permissive `limits:` line above the strict one would win). Every problem is a
// mimic::ParseError "file:line:column: ...".
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/read_file.hpp"

namespace mimic {

struct YamlProblem {
  std::size_t line = 0, column = 0;  // 1-based; 0 when unknown
  std::string message;
};

// Bytes that are not text: a control character other than tab, CR and LF, or malformed UTF-8
// (a leading byte order mark is fine). Empty when the text is fine.
std::vector<YamlProblem> yaml_text_problems(std::string_view text);
// Every key that appears twice in one mapping, in file order ("duplicate key 'k' (first at line
// N)"), found on the parser's event stream (aliases are not expanded, so this is linear in the
// text). A syntax error ends the search (load_yaml reports it).
std::vector<YamlProblem> yaml_duplicate_keys(std::string_view text);

// Parses the first document of `text`, named `source` in errors; throws mimic::ParseError at the
// first problem (text, syntax, duplicate key).
YAML::Node load_yaml(std::string_view text, const std::string& source);
// read_file(path, kind) (base/read_file.hpp) then load_yaml.
YAML::Node read_yaml_file(const std::string& path, const FileKind& kind);

// A scalar's number, read the one way every mimic YAML file reads numbers: its whole text as
// number_from_text (base/numbers.hpp) reads it, whatever the locale ("1.5", "+2", ".5", "1e-3",
// "inf"; quoted or not). nullopt for a list, a map, nothing, or any other text (".inf", "0x10",
// "1,5", "1e400"). Callers check the range and word the error, with yaml_found for what was there.
std::optional<double> yaml_number(const YAML::Node& n);
// What a node holds, for "..., found X" in an error: its text quoted and made printable
// ("'abc'", "'0\x0a1'", cut at 40 bytes), or "a list", "a map", "nothing".
std::string yaml_found(const YAML::Node& n);

}  // namespace mimic
