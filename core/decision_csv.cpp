#include "core/decision_csv.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "base/error.hpp"
#include "base/numbers.hpp"

namespace mimic {

namespace {

std::string field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string seconds(double v) {
  std::string s = fixed_text(v, 6);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s;
}

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (std::isnan(v)) return "nan";
  return general_text(v, 6);
}

// Splits one CSV line (RFC 4180 quoting).
std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        out.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  return out;
}

}  // namespace

std::string decision_csv_header(bool with_true_label) {
  return with_true_label ? "start,end,label,distance,margin,unknown,true_label\n"
                         : "start,end,label,distance,margin,unknown\n";
}

std::string decision_csv_row(const DecisionRow& r, bool with_true_label) {
  std::string s = seconds(r.start) + "," + seconds(r.end) + "," + field(r.label) + "," +
                  number(r.distance) + "," + number(r.margin) + "," +
                  (r.unknown ? "true" : "false");
  if (with_true_label) s += "," + field(r.true_label);
  return s + "\n";
}

std::vector<DecisionRow> parse_decision_csv(std::string_view text, const std::string& name,
                                            bool* with_true_label) {
  std::vector<DecisionRow> out;
  std::size_t pos = 0, line_no = 0;
  bool header = false, truth = false;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? text.npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty() || line.front() == '#') continue;
    const std::vector<std::string> f = split(line);
    if (!header) {
      if (std::string(line) + "\n" == decision_csv_header(true))
        truth = true;
      else if (std::string(line) + "\n" != decision_csv_header(false))
        throw ParseError(
            name, line_no, 1,
            "expected the header start,end,label,distance,margin,unknown[,true_label]");
      header = true;
      continue;
    }
    if (f.size() != (truth ? 7u : 6u))
      throw ParseError(name, line_no, 0,
                       "expected " + std::to_string(truth ? 7 : 6) + " fields, found " +
                           std::to_string(f.size()));
    const auto num = [&](const std::string& s, const char* what) {
      const std::optional<double> v = number_from_text(s);
      if (!v)
        throw ParseError(name, line_no, 0,
                         std::string(what) + ": expected a number, found '" + s + "'");
      return *v;
    };
    DecisionRow r;
    r.start = num(f[0], "start");
    r.end = num(f[1], "end");
    r.label = f[2];
    r.distance = num(f[3], "distance");
    r.margin = num(f[4], "margin");
    if (f[5] != "true" && f[5] != "false")
      throw ParseError(name, line_no, 0, "unknown: expected true or false, found '" + f[5] + "'");
    r.unknown = f[5] == "true";
    if (truth) r.true_label = f[6];
    out.push_back(std::move(r));
  }
  if (!header) throw ParseError(name, 0, 0, "no header line: not a decisions CSV");
  if (with_true_label) *with_true_label = truth;
  return out;
}

}  // namespace mimic
