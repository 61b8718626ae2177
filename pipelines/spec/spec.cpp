#include "pipelines/spec/spec.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "base/error.hpp"
#include "base/read_file.hpp"
#include "core/yaml_file.hpp"
#include "pipelines/spec/suggest.hpp"

namespace mimic::pipelines {

namespace fs = std::filesystem;

std::string Problem::str() const {
  std::string s = where;
  if (pos.line > 0) {
    s += ":" + std::to_string(pos.line);
    if (pos.column > 0) s += ":" + std::to_string(pos.column);
  }
  return s + ": " + message;
}

void Diagnostics::add(Pos pos, std::string message) {
  problems_.push_back({file_, pos, std::move(message)});
}

void Diagnostics::add_at(std::string where, std::string message) {
  problems_.push_back({std::move(where), Pos{}, std::move(message)});
}

std::vector<Problem> Diagnostics::sorted() const {
  std::vector<Problem> out = problems_;
  std::stable_sort(out.begin(), out.end(), [&](const Problem& a, const Problem& b) {
    const bool fa = a.where == file_, fb = b.where == file_;
    if (fa != fb) return !fa;  // command line first
    if (a.pos.line != b.pos.line) return a.pos.line < b.pos.line;
    return a.pos.column < b.pos.column;
  });
  return out;
}

Pos pos_at(const std::string& text, std::size_t offset) {
  Pos p{1, 1};
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++p.line;
      p.column = 1;
    } else {
      ++p.column;
    }
  }
  return p;
}

Pos find_pos(const std::string& text, std::size_t from, const std::string& needle, Pos fallback) {
  if (from > text.size()) return fallback;
  const std::size_t at = text.find(needle, from);
  return at == std::string::npos ? fallback : pos_at(text, at);
}

std::string resolve_path(const std::string& dir, const std::string& path) {
  if (path.empty() || path.find("://") != std::string::npos) return path;
  fs::path p(path);
  if (p.is_absolute()) return path;
  return (fs::path(dir) / p).lexically_normal().string();
}

bool parse_duration(const std::string& text, double& seconds) {
  const char* s = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (end == s || errno != 0 || !std::isfinite(v) || v < 0) return false;
  const std::string unit(end);
  double scale = 0;
  if (unit.empty() || unit == "s")
    scale = 1;
  else if (unit == "ms")
    scale = 1e-3;
  else if (unit == "us")
    scale = 1e-6;
  else if (unit == "m" || unit == "min")
    scale = 60;
  else if (unit == "h")
    scale = 3600;
  else
    return false;
  seconds = v * scale;
  return true;
}

namespace {

// ${name} substitution can nest (a default may use an earlier parameter): each level can multiply
// the length, so values and their total are capped.
constexpr std::size_t kMaxExpandedValue = 1u << 20;
constexpr std::size_t kMaxExpandedTotal = 16u << 20;
// Pipeline files are read whole.
constexpr FileKind kPipelineFileKind{"a pipeline file", 4u << 20};

Pos mark_pos(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  if (m.is_null()) return {};
  return {static_cast<std::size_t>(m.line) + 1, static_cast<std::size_t>(m.column) + 1};
}

std::size_t mark_offset(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return m.is_null() ? 0 : static_cast<std::size_t>(m.pos);
}

const char* kind(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Null:
      return "nothing";
    default:
      return "a value";
  }
}

bool parse_int(const std::string& s, long long& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  auto r = std::from_chars(b, e, v);
  return r.ec == std::errc() && r.ptr == e;
}

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s.c_str(), &end);
  return errno == 0 && end == s.c_str() + s.size() && std::isfinite(v);
}

bool parse_bool(const std::string& s, bool& v) {
  static const std::set<std::string> yes{"true", "yes", "on", "1", "True", "TRUE", "Yes", "On"};
  static const std::set<std::string> no{"false", "no", "off", "0", "False", "FALSE", "No", "Off"};
  if (yes.count(s)) {
    v = true;
    return true;
  }
  if (no.count(s)) {
    v = false;
    return true;
  }
  return false;
}

const char* type_word(Param::Type t) {
  switch (t) {
    case Param::Type::Int:
      return "an integer";
    case Param::Type::Double:
      return "a number";
    case Param::Type::Bool:
      return "true or false";
    case Param::Type::String:
      return "a string";
    default:
      return "a value";
  }
}

bool value_fits(Param::Type t, const std::string& v) {
  long long i;
  double d;
  bool b;
  switch (t) {
    case Param::Type::Int:
      return parse_int(v, i);
    case Param::Type::Double:
      return parse_double(v, d);
    case Param::Type::Bool:
      return parse_bool(v, b);
    default:
      return true;
  }
}

std::string join_choices(const std::vector<std::string>& c) {
  std::string s;
  for (const std::string& v : c) s += (s.empty() ? "" : ", ") + v;
  return s;
}

std::string trim_copy(const std::string& v) {
  const std::size_t a = v.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  const std::size_t b = v.find_last_not_of(" \t");
  return v.substr(a, b - a + 1);
}

class Loader {
 public:
  Loader(Spec& spec, Diagnostics& diag) : spec_(spec), diag_(diag) {}

  void load(const YAML::Node& root, const std::vector<std::string>& sets);

 private:
  struct Ref {
    std::optional<std::size_t> index;  // an element of this chain
    std::string name;                  // or one named elsewhere (resolved at the end)
    std::string pad;
    Pos pos;
    bool broken = false;  // its ${name} was already reported
  };
  struct PendingLink {
    Ref src, sink;
    Pos pos;
  };

  // Keys of a mapping, checked against `allowed` (unknown ones reported with a suggestion,
  // duplicates too). Returns the known ones.
  std::map<std::string, YAML::Node> keys(const YAML::Node& map,
                                         const std::vector<std::string>& allowed,
                                         const std::string& what);
  std::optional<Text> text(const YAML::Node& n, const std::string& what);
  Text substitute(const std::string& raw, const YAML::Node& where);
  void load_params(const YAML::Node& n, const std::vector<std::string>& sets);
  void load_restart(const YAML::Node& n);
  void load_chain(const YAML::Node& seq, std::optional<Ref> from, const std::string& what);
  std::optional<std::size_t> load_element(const YAML::Node& item);
  Ref parse_ref(const Text& t);
  void resolve();

  Spec& spec_;
  Diagnostics& diag_;
  std::map<std::string, std::size_t> param_index_;
  std::vector<PendingLink> pending_;
  // Elements whose name was generated: assigned in resolve() so they never clash with given ones.
  std::vector<std::size_t> unnamed_;
  std::size_t expanded_ = 0;  // bytes of every value after substitution, against kMaxExpandedTotal
};

std::map<std::string, YAML::Node> Loader::keys(const YAML::Node& map,
                                               const std::vector<std::string>& allowed,
                                               const std::string& what) {
  std::map<std::string, YAML::Node> out;
  std::map<std::string, Pos> seen;
  for (auto it = map.begin(); it != map.end(); ++it) {
    const YAML::Node k = it->first;  // a copy: it-> gives a temporary
    if (!k.IsScalar()) {
      diag_.add(mark_pos(k), "a key of " + what + " must be a name, not " + kind(k));
      continue;
    }
    const std::string key = k.Scalar();
    // A duplicate key was reported with the file's other duplicates (core/yaml_file.hpp); the
    // first one counts.
    if (!seen.emplace(key, mark_pos(k)).second) continue;
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      diag_.add(mark_pos(k), "unknown key '" + key + "' in " + what + did_you_mean(key, allowed));
      continue;
    }
    out[key] = it->second;
  }
  return out;
}

Text Loader::substitute(const std::string& raw, const YAML::Node& where) {
  Text t;
  t.pos = mark_pos(where);
  std::string& out = t.value;
  const std::size_t node_off = mark_offset(where);
  std::size_t i = 0;
  while (i < raw.size()) {
    if (out.size() > kMaxExpandedValue || expanded_ + out.size() > kMaxExpandedTotal) {
      diag_.add(t.pos, out.size() > kMaxExpandedValue
                           ? "this value is longer than " + std::to_string(kMaxExpandedValue) +
                                 " bytes after ${name} substitution"
                           : "${name} substitution makes the file's values longer than " +
                                 std::to_string(kMaxExpandedTotal) + " bytes in all");
      t.broken = true;
      out.clear();
      return t;
    }
    if (raw.compare(i, 3, "$${") == 0) {  // escaped: a literal ${
      out += "${";
      i += 3;
      continue;
    }
    if (raw.compare(i, 2, "${") != 0) {
      out += raw[i++];
      continue;
    }
    const std::size_t close = raw.find('}', i + 2);
    if (close == std::string::npos) {
      diag_.add(find_pos(spec_.source, node_off, raw.substr(i), t.pos),
                "unterminated '${' (write '$${' for a literal '${')");
      t.broken = true;
      out += raw.substr(i);
      break;
    }
    const std::string name = raw.substr(i + 2, close - i - 2);
    const std::string token = raw.substr(i, close - i + 1);
    auto p = param_index_.find(name);
    if (p == param_index_.end()) {
      std::vector<std::string> names;
      for (const Param& q : spec_.params) names.push_back(q.name);
      diag_.add(find_pos(spec_.source, node_off, token, t.pos),
                "undefined parameter '" + name + "'" + did_you_mean(name, names));
      t.broken = true;
    } else {
      const Param& q = spec_.params[p->second];
      if (i == 0 && q.from_cli && !q.path) t.from_cli = true;
      if (q.value)
        out += *q.value;
      else
        t.broken = true;
    }
    i = close + 1;
  }
  expanded_ += out.size();
  return t;
}

std::optional<Text> Loader::text(const YAML::Node& n, const std::string& what) {
  if (!n.IsScalar()) {
    diag_.add(mark_pos(n), what + " must be a value, not " + kind(n));
    return std::nullopt;
  }
  return substitute(n.Scalar(), n);
}

void Loader::load_params(const YAML::Node& n, const std::vector<std::string>& sets) {
  // Overrides from the command line first, so that defaults may refer to them.
  std::map<std::string, std::pair<std::string, std::string>> overrides;  // name -> (value, arg)
  for (const std::string& s : sets) {
    const std::size_t eq = s.find('=');
    if (eq == std::string::npos || eq == 0) {
      diag_.add_at("--set " + s, "expected name=value");
      continue;
    }
    overrides[s.substr(0, eq)] = {s.substr(eq + 1), s};
  }
  if (n && !n.IsNull() && !n.IsMap()) {
    diag_.add(mark_pos(n),
              "'params' must be a mapping of name: default, not " + std::string(kind(n)));
  }
  std::set<std::string> seen;
  if (n && n.IsMap()) {
    for (auto it = n.begin(); it != n.end(); ++it) {
      const YAML::Node k = it->first;  // a copy: it-> gives a temporary
      const YAML::Node v = it->second;
      if (!k.IsScalar()) {
        diag_.add(mark_pos(k), "a parameter name must be a name, not " + std::string(kind(k)));
        continue;
      }
      Param p;
      p.name = k.Scalar();
      p.pos = mark_pos(k);
      if (!seen.insert(p.name).second) continue;  // reported as a duplicate key
      YAML::Node def;
      if (v.IsMap()) {
        auto ks = keys(v, {"default", "path", "type", "description", "choices"},
                       "parameter '" + p.name + "'");
        if (ks.count("choices")) {
          const YAML::Node& cn = ks["choices"];
          if (!cn.IsSequence() || cn.size() == 0) {
            diag_.add(mark_pos(cn),
                      "parameter '" + p.name + "': 'choices' must be a non-empty list of values");
          } else {
            for (const YAML::Node& c : cn) {
              if (c.IsScalar())
                p.choices.push_back(c.Scalar());
              else
                diag_.add(mark_pos(c), "parameter '" + p.name + "': a choice must be a value");
            }
          }
        }
        if (ks.count("default")) def = ks["default"];
        if (ks.count("path")) {
          bool b = false;
          if (!ks["path"].IsScalar() || !parse_bool(ks["path"].Scalar(), b))
            diag_.add(mark_pos(ks["path"]), "'path' must be true or false");
          p.path = b;
        }
        if (ks.count("type")) {
          static const std::map<std::string, Param::Type> types{{"string", Param::Type::String},
                                                                {"int", Param::Type::Int},
                                                                {"double", Param::Type::Double},
                                                                {"bool", Param::Type::Bool},
                                                                {"path", Param::Type::String}};
          const YAML::Node& tn = ks["type"];
          const std::string tv = tn.IsScalar() ? tn.Scalar() : "";
          auto t = types.find(tv);
          if (t == types.end()) {
            diag_.add(mark_pos(tn), "unknown parameter type '" + tv +
                                        "' (one of: string, int, double, bool, path)");
          } else {
            p.type = t->second;
            if (tv == "path") p.path = true;
          }
        }
        if (ks.count("description") && ks["description"].IsScalar())
          p.description = ks["description"].Scalar();
      } else if (v.IsSequence()) {
        diag_.add(mark_pos(v), "parameter '" + p.name + "': a default must be a value, not a list");
        continue;
      } else {
        def = v;
      }
      if (def && def.IsScalar()) {
        Text t = substitute(def.Scalar(), def);
        p.value = p.path ? resolve_path(spec_.dir, t.value) : t.value;
        if (p.type == Param::Type::Any && def.Tag() == "?") {  // plain scalar: guess its type
          long long iv;
          double dv;
          if (parse_int(t.value, iv))
            p.type = Param::Type::Int;
          else if (parse_double(t.value, dv))
            p.type = Param::Type::Double;
          else if (t.value == "true" || t.value == "false")
            p.type = Param::Type::Bool;
        } else if (!value_fits(p.type, t.value)) {
          diag_.add(mark_pos(def), "parameter '" + p.name + "' is " + type_word(p.type) +
                                       ", its default '" + t.value + "' is not");
        }
      } else if (def && !def.IsNull()) {
        diag_.add(mark_pos(def), "parameter '" + p.name + "': a default must be a value, not " +
                                     std::string(kind(def)));
        p.value = "";  // reported; not again as "no default"
      }
      if (auto o = overrides.find(p.name); o != overrides.end()) {
        const auto& [value, arg] = o->second;
        if (!value_fits(p.type, value)) {
          diag_.add_at("--set " + arg, "parameter '" + p.name + "' is " + type_word(p.type) +
                                           (p.value ? " (its default is " + *p.value + ")" : ""));
        } else if (!p.choices.empty() &&
                   std::find(p.choices.begin(), p.choices.end(), value) == p.choices.end()) {
          diag_.add_at("--set " + arg, "parameter '" + p.name +
                                           "' is one of: " + join_choices(p.choices) +
                                           did_you_mean(value, p.choices));
        } else {
          p.value = p.path ? resolve_path(spec_.cwd, value) : value;
          p.from_cli = true;
        }
      } else if (p.value && !p.choices.empty() &&
                 std::find(p.choices.begin(), p.choices.end(), *p.value) == p.choices.end()) {
        diag_.add(def ? mark_pos(def) : p.pos, "parameter '" + p.name + "': its default '" +
                                                   *p.value +
                                                   "' is not one of: " + join_choices(p.choices));
      } else if (!p.value) {
        diag_.add(p.pos, "parameter '" + p.name + "' has no default: give it with --set " + p.name +
                             "=VALUE");
      }
      param_index_[p.name] = spec_.params.size();
      spec_.params.push_back(std::move(p));
    }
  }
  std::vector<std::string> names;
  for (const Param& p : spec_.params) names.push_back(p.name);
  for (const auto& [name, o] : overrides) {
    if (param_index_.count(name)) continue;
    diag_.add_at("--set " + o.second, "unknown parameter '" + name + "'" +
                                          (names.empty() ? std::string(" (the file has no params)")
                                                         : did_you_mean(name, names)));
  }
}

void Loader::load_restart(const YAML::Node& n) {
  Restart& r = spec_.restart;
  r.pos = mark_pos(n);
  auto policy = [&](const YAML::Node& pn) {
    auto t = text(pn, "'policy'");
    if (!t) return;
    if (t->value == "never")
      r.policy = Restart::Policy::Never;
    else if (t->value == "on-error")
      r.policy = Restart::Policy::OnError;
    else
      diag_.add(t->pos, "unknown restart policy '" + t->value + "' (one of: never, on-error)" +
                            did_you_mean(t->value, {"never", "on-error"}));
  };
  if (n.IsScalar()) {
    policy(n);
    return;
  }
  if (!n.IsMap()) {
    diag_.add(mark_pos(n), "'restart' must be a policy or a mapping, not " + std::string(kind(n)));
    return;
  }
  auto ks = keys(n, {"policy", "max", "backoff", "max-backoff", "reset-after"}, "'restart'");
  if (ks.count("policy")) policy(ks["policy"]);
  if (ks.count("max")) {
    if (auto t = text(ks["max"], "'max'")) {
      long long v;
      if (!parse_int(t->value, v) || v < 0 || v > 1000000)
        diag_.add(t->pos,
                  "'max' must be a count of restarts (0 to 1000000), not '" + t->value + "'");
      else
        r.max = static_cast<int>(v);
    }
  }
  for (const char* key : {"backoff", "max-backoff", "reset-after"}) {
    if (!ks.count(key)) continue;
    if (auto t = text(ks[key], std::string("'") + key + "'")) {
      double s;
      if (!parse_duration(t->value, s)) {
        diag_.add(t->pos, std::string("'") + key + "' must be a duration like 1s or 500ms, not '" +
                              t->value + "'");
        continue;
      }
      if (std::string(key) == "backoff")
        r.backoff = s;
      else if (std::string(key) == "max-backoff")
        r.max_backoff = s;
      else
        r.reset_after = s;
    }
  }
}

Loader::Ref Loader::parse_ref(const Text& t) {
  Ref r;
  r.pos = t.pos;
  r.broken = t.broken;
  if (r.broken) return r;
  const std::size_t dot = t.value.find('.');
  r.name = t.value.substr(0, dot);
  if (dot != std::string::npos) r.pad = t.value.substr(dot + 1);
  if (r.name.empty())
    diag_.add(t.pos, "expected an element name (or name.pad), not '" + t.value + "'");
  return r;
}

std::optional<std::size_t> Loader::load_element(const YAML::Node& item) {
  const std::string what = "a pipeline item";
  auto ks = keys(item, {"element", "name", "properties", "caps"}, what);
  Element e;
  e.pos = mark_pos(item);
  if (ks.count("element") && ks.count("caps")) {
    diag_.add(e.pos, "an item has either 'element' or 'caps', not both");
    return std::nullopt;
  }
  if (ks.count("caps")) {
    e.factory = "capsfilter";
    e.factory_pos = mark_pos(ks["caps"]);
    if (ks.count("properties"))
      diag_.add(mark_pos(ks["properties"]), "a 'caps' item takes no properties");
    auto t = text(ks["caps"], "'caps'");
    if (!t) return std::nullopt;
    Property p;
    p.name = "caps";
    p.name_pos = p.value_pos = t->pos;
    p.items.push_back(*t);
    e.properties.push_back(std::move(p));
  } else if (ks.count("element")) {
    auto t = text(ks["element"], "'element'");
    if (!t || t->broken) return std::nullopt;  // a ${name} already reported
    e.factory = t->value;
    e.factory_pos = t->pos;
    if (ks.count("properties")) {
      const YAML::Node& props = ks["properties"];
      if (props.IsMap()) {
        std::map<std::string, std::size_t> seen;
        for (auto it = props.begin(); it != props.end(); ++it) {
          const YAML::Node k = it->first;  // a copy: it-> gives a temporary
          const YAML::Node v = it->second;
          if (!k.IsScalar()) {
            diag_.add(mark_pos(k), "a property name must be a name, not " + std::string(kind(k)));
            continue;
          }
          Property p;
          p.name = k.Scalar();
          p.name_pos = mark_pos(k);
          p.value_pos = mark_pos(v);
          if (!seen.emplace(p.name, p.name_pos.line).second) continue;  // a duplicate key
          if (v.IsScalar()) {
            p.items.push_back(substitute(v.Scalar(), v));
          } else if (v.IsSequence()) {
            p.is_list = true;
            for (const YAML::Node& x : v) {
              if (auto t2 = text(x, "an item of property '" + p.name + "'")) p.items.push_back(*t2);
            }
          } else if (v.IsNull()) {
            diag_.add(p.name_pos, "property '" + p.name + "' has no value");
            continue;
          } else {
            diag_.add(p.value_pos,
                      "property '" + p.name + "' must be a value or a list, not " + kind(v));
            continue;
          }
          e.properties.push_back(std::move(p));
        }
      } else if (!props.IsNull()) {
        diag_.add(mark_pos(props),
                  "'properties' must be a mapping of name: value, not " + std::string(kind(props)));
      }
    }
  } else {
    diag_.add(e.pos, "a pipeline item needs 'element', 'caps', 'from' or 'to'");
    return std::nullopt;
  }
  if (ks.count("name")) {
    if (auto t = text(ks["name"], "'name'"); t && !t->broken) {
      if (t->value.empty() || t->value.find_first_of(". \t/") != std::string::npos) {
        diag_.add(t->pos, "element name '" + t->value +
                              "' must not be empty or contain '.', '/' or spaces");
      } else {
        e.name = t->value;
        e.named = true;
        e.name_pos = t->pos;
      }
    }
  }
  spec_.elements.push_back(std::move(e));
  const std::size_t idx = spec_.elements.size() - 1;
  if (!spec_.elements[idx].named) unnamed_.push_back(idx);
  return idx;
}

void Loader::load_chain(const YAML::Node& seq, std::optional<Ref> from, const std::string& what) {
  if (!seq.IsSequence()) {
    diag_.add(mark_pos(seq), what + " must be a list of items, not " + std::string(kind(seq)));
    return;
  }
  std::optional<Ref> prev = from;
  for (YAML::const_iterator it = seq.begin(); it != seq.end(); ++it) {
    const YAML::Node item = *it;
    if (!item.IsMap()) {
      diag_.add(mark_pos(item), "a pipeline item must be a mapping (element: NAME ...), not " +
                                    std::string(kind(item)));
      prev.reset();
      continue;
    }
    const bool has_from = item["from"].IsDefined();
    const bool has_to = item["to"].IsDefined();
    if (has_from || has_to) {
      auto ks = keys(item, {"from", "to"}, "a 'from'/'to' item");
      if (ks.size() != 1) {
        if (ks.size() > 1) diag_.add(mark_pos(item), "an item has either 'from' or 'to', not both");
        prev.reset();
        continue;
      }
      if (ks.count("from")) {
        if (auto t = text(ks["from"], "'from'"))
          prev = parse_ref(*t);
        else
          prev.reset();
      } else {
        auto t = text(ks["to"], "'to'");
        if (t && prev)
          pending_.push_back({*prev, parse_ref(*t), t->pos});
        else if (t)
          diag_.add(t->pos, "'to: " + t->value + "' has nothing before it to link");
        prev.reset();
      }
      continue;
    }
    auto idx = load_element(item);
    if (!idx) {
      prev.reset();
      continue;
    }
    Ref here;
    here.index = *idx;
    here.pos = spec_.elements[*idx].pos;
    if (prev) pending_.push_back({*prev, here, here.pos});
    prev = here;
  }
}

void Loader::resolve() {
  std::map<std::string, std::size_t> by_name;
  for (std::size_t i = 0; i < spec_.elements.size(); ++i) {
    Element& e = spec_.elements[i];
    if (!e.named) continue;
    auto [it, fresh] = by_name.emplace(e.name, i);
    if (!fresh)
      diag_.add(e.name_pos, "duplicate element name '" + e.name + "' (first at line " +
                                std::to_string(spec_.elements[it->second].name_pos.line) + ")");
  }
  std::map<std::string, int> counters;
  for (std::size_t i : unnamed_) {
    Element& e = spec_.elements[i];
    std::string base = e.factory;
    std::replace(base.begin(), base.end(), '.', '_');
    std::string name;
    do {
      name = base + std::to_string(counters[base]++);
    } while (by_name.count(name));
    e.name = name;
    by_name.emplace(name, i);
  }
  std::vector<std::string> names;
  for (const Element& e : spec_.elements)
    if (e.named) names.push_back(e.name);
  auto find = [&](const Ref& r) -> std::optional<std::size_t> {
    if (r.index) return r.index;
    if (r.broken) return std::nullopt;
    auto it = by_name.find(r.name);
    if (it == by_name.end() || !spec_.elements[it->second].named) {
      diag_.add(r.pos, "no element named '" + r.name + "'" + did_you_mean(r.name, names));
      return std::nullopt;
    }
    return it->second;
  };
  for (const PendingLink& p : pending_) {
    auto s = find(p.src);
    auto k = find(p.sink);
    if (!s || !k) continue;
    if (*s == *k) {
      diag_.add(p.pos, "'" + spec_.elements[*s].name + "' cannot be linked to itself");
      continue;
    }
    spec_.links.push_back({*s, p.src.pad, *k, p.sink.pad, p.pos});
  }
}

void Loader::load(const YAML::Node& root, const std::vector<std::string>& sets) {
  if (!root.IsMap()) {
    diag_.add(root.IsNull() ? Pos{} : mark_pos(root),
              root.IsNull() ? "the file is empty: expected a pipeline (see docs/pipelines.md)"
                            : "expected a mapping with 'pipeline' or 'launch', not " +
                                  std::string(kind(root)));
    load_params(YAML::Node(), sets);
    return;
  }
  auto ks =
      keys(root, {"name", "description", "params", "pipeline", "branches", "launch", "restart"},
           "the pipeline file");
  load_params(ks.count("params") ? ks["params"] : YAML::Node(), sets);
  spec_.name = fs::path(spec_.file).stem().string();
  if (ks.count("name")) {
    if (auto t = text(ks["name"], "'name'"); t && !t->broken) {
      if (t->value.empty() || t->value.find_first_of("/ \t.") != std::string::npos)
        diag_.add(t->pos, "pipeline name '" + t->value +
                              "' must not be empty or contain '.', '/' or spaces");
      else
        spec_.name = t->value;
    }
  }
  if (ks.count("description")) {
    if (auto t = text(ks["description"], "'description'")) spec_.description = t->value;
  }
  if (ks.count("restart")) load_restart(ks["restart"]);
  const bool has_launch = ks.count("launch") > 0;
  const bool has_graph = ks.count("pipeline") > 0 || ks.count("branches") > 0;
  if (has_launch && has_graph) {
    diag_.add(mark_pos(ks["launch"]),
              "'launch' replaces 'pipeline' and 'branches': give one or the other");
    return;
  }
  if (!has_launch && !has_graph) {
    diag_.add(mark_pos(root), "nothing to run: give 'pipeline' (a list of elements) or 'launch'");
    return;
  }
  if (has_launch) {
    spec_.launch = text(ks["launch"], "'launch'");
    if (spec_.launch && spec_.launch->value.find_first_not_of(" \t\n") == std::string::npos) {
      diag_.add(spec_.launch->pos, "'launch' is empty");
      spec_.launch.reset();
    }
    return;
  }
  if (ks.count("pipeline")) load_chain(ks["pipeline"], std::nullopt, "'pipeline'");
  if (ks.count("branches")) {
    const YAML::Node& br = ks["branches"];
    if (!br.IsSequence()) {
      diag_.add(mark_pos(br),
                "'branches' must be a list of {from, chain}, not " + std::string(kind(br)));
    } else {
      for (const YAML::Node& b : br) {
        if (!b.IsMap()) {
          diag_.add(mark_pos(b), "a branch must be a mapping {from: NAME, chain: [...]}, not " +
                                     std::string(kind(b)));
          continue;
        }
        auto bk = keys(b, {"from", "chain", "to", "when"}, "a branch");
        if (bk.count("when")) {
          // `when: "${sink} == robot"` (or !=): the branch exists only when the condition holds.
          auto t = text(bk["when"], "'when'");
          if (!t || t->broken) continue;
          const std::size_t eq = t->value.find("==");
          const std::size_t ne = t->value.find("!=");
          const std::size_t op = eq != std::string::npos ? eq : ne;
          if (op == std::string::npos || (eq != std::string::npos && ne != std::string::npos)) {
            diag_.add(t->pos,
                      "'when' must be 'A == B' or 'A != B' (e.g. \"${sink} == robot\"), "
                      "not '" +
                          t->value + "'");
            continue;
          }
          const std::string lhs = trim_copy(t->value.substr(0, op));
          const std::string rhs = trim_copy(t->value.substr(op + 2));
          if ((lhs == rhs) != (op == eq)) continue;  // condition false: the branch is left out
        }
        std::optional<Ref> from;
        if (bk.count("from")) {
          if (auto t = text(bk["from"], "'from'"))
            from = parse_ref(*t);
          else
            continue;
        }
        if (!bk.count("chain")) {
          diag_.add(mark_pos(b), "a branch needs a 'chain' (a list of elements)");
          continue;
        }
        const std::size_t before = pending_.size();
        const std::size_t first_el = spec_.elements.size();
        load_chain(bk["chain"], from, "'chain'");
        if (bk.count("to")) {
          auto t = text(bk["to"], "'to'");
          if (t && spec_.elements.size() > first_el) {
            Ref last;
            last.index = spec_.elements.size() - 1;
            last.pos = spec_.elements.back().pos;
            pending_.push_back({last, parse_ref(*t), t->pos});
          }
        }
        (void)before;
      }
    }
  }
  if (spec_.elements.empty() && diag_.empty())
    diag_.add(mark_pos(ks.count("pipeline") ? ks["pipeline"] : ks["branches"]),
              "the pipeline has no elements");
  resolve();
}

}  // namespace

Spec parse_spec(const std::string& path, const std::string& text,
                const std::vector<std::string>& sets, Diagnostics& diag) {
  Spec spec;
  spec.file = path;
  std::error_code ec;
  spec.cwd = fs::current_path(ec).string();
  spec.dir = fs::absolute(fs::path(path), ec).parent_path().lexically_normal().string();
  spec.source = text;
  if (auto bad = yaml_text_problems(text); !bad.empty()) {
    for (const YamlProblem& p : bad) diag.add(Pos{p.line, p.column}, p.message);
    return spec;
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    Pos p;
    if (!e.mark.is_null())
      p = {static_cast<std::size_t>(e.mark.line) + 1, static_cast<std::size_t>(e.mark.column) + 1};
    diag.add(p, "YAML syntax error: " + e.msg);
    return spec;
  }
  for (const YamlProblem& p : yaml_duplicate_keys(text)) diag.add(Pos{p.line, p.column}, p.message);
  Loader(spec, diag).load(root, sets);
  return spec;
}

Spec load_spec(const std::string& path, const std::vector<std::string>& sets, Diagnostics& diag) {
  std::string text;
  try {
    text = read_file(path, kPipelineFileKind);
  } catch (const Error& e) {
    // "PATH: what": the problem is reported against the file, so only "what" is kept.
    std::string what = e.what();
    if (what.compare(0, path.size() + 2, path + ": ") == 0) what = what.substr(path.size() + 2);
    diag.add(Pos{}, what);
    Spec spec;
    spec.file = path;
    return spec;
  }
  return parse_spec(path, text, sets, diag);
}

}  // namespace mimic::pipelines
