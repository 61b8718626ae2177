#include "pipelines/cli/decisions.hpp"

#include <algorithm>
#include <cstdio>
#include <set>

#include "pipelines/spec/messages.hpp"

namespace mimic::cli {

namespace {

std::string pct(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f%%", 100.0 * v);
  return b;
}

std::string str_field(const GstStructure* s, const char* f) {
  const gchar* v = gst_structure_get_string(s, f);
  return v ? v : "";
}

double seconds_field(const GstStructure* s, const char* f) {
  guint64 t = 0;
  if (gst_structure_get_uint64(s, f, &t) && GST_CLOCK_TIME_IS_VALID(t))
    return double(t) / double(GST_SECOND);
  return 0;
}

}  // namespace

bool RunDecisions::add(GstObject* source, const GstStructure* s) {
  const std::string name = gst_structure_get_name(s);
  const std::string src = source ? pipelines::object_path(source) : "";
  if (name == "ipca-classification") {
    Decision d;
    d.source = src;
    d.label = str_field(s, "label");
    d.true_label = str_field(s, "true-label");
    gst_structure_get_double(s, "distance", &d.distance);
    gst_structure_get_double(s, "margin", &d.margin);
    gboolean b = FALSE;
    if (gst_structure_get_boolean(s, "unknown", &b)) d.unknown = b;
    b = FALSE;
    if (gst_structure_get_boolean(s, "learned", &b)) d.learned = b;
    // The sequence's place in the stream: stream-time, else the running time.
    d.start = gst_structure_has_field(s, "stream-time") ? seconds_field(s, "stream-time")
                                                        : seconds_field(s, "running-time");
    d.end = d.start + seconds_field(s, "duration");
    if (d.learned && !has_summary_[src]) ++learned_[src][d.label];
    decisions_.push_back(std::move(d));
    return true;
  }
  if (name == "ipca-summary") {
    // At the end of the stream: the sequences learned per class in this run, whatever the mode.
    const GValue* v = gst_structure_get_value(s, "learned-per-class");
    if (!v || G_VALUE_TYPE(v) != GST_TYPE_STRUCTURE) return true;
    const GstStructure* per = gst_value_get_structure(v);
    const gchar* mode = gst_structure_get_string(s, "mode");
    if (mode && std::string(mode) == "classify" && !learned_.count(src))
      return true;  // learns nothing
    auto& counts = learned_[src];
    counts.clear();
    has_summary_[src] = true;
    const int n = gst_structure_n_fields(per);
    for (int i = 0; i < n; ++i) {
      const char* label = gst_structure_nth_field_name(per, guint(i));
      guint64 c = 0;
      if (gst_structure_get_uint64(per, label, &c) && c > 0) counts[label] = c;
    }
    return true;
  }
  return false;
}

std::size_t RunDecisions::unknown() const {
  return std::size_t(std::count_if(decisions_.begin(), decisions_.end(),
                                   [](const Decision& d) { return d.unknown; }));
}

std::size_t RunDecisions::labelled() const {
  return std::size_t(std::count_if(decisions_.begin(), decisions_.end(),
                                   [](const Decision& d) { return !d.true_label.empty(); }));
}

std::size_t RunDecisions::right() const {
  return std::size_t(std::count_if(decisions_.begin(), decisions_.end(), [](const Decision& d) {
    return !d.true_label.empty() && !d.unknown && d.label == d.true_label;
  }));
}

RunDecisions::Matrix RunDecisions::confusion() const {
  Matrix m;
  std::set<std::string> truth, decided;
  bool any_unknown = false;
  for (const Decision& d : decisions_) {
    if (d.true_label.empty()) continue;
    truth.insert(d.true_label);
    if (d.unknown)
      any_unknown = true;
    else
      decided.insert(d.label);
  }
  m.rows.assign(truth.begin(), truth.end());
  m.columns = m.rows;
  for (const std::string& l : decided)
    if (!truth.count(l)) m.columns.push_back(l);
  if (any_unknown) m.columns.push_back(kUnknownColumn);
  m.counts.assign(m.rows.size(), std::vector<std::uint64_t>(m.columns.size(), 0));
  const auto index = [](const std::vector<std::string>& v, const std::string& x) {
    return std::size_t(std::find(v.begin(), v.end(), x) - v.begin());
  };
  for (const Decision& d : decisions_) {
    if (d.true_label.empty()) continue;
    ++m.counts[index(m.rows, d.true_label)][index(m.columns, d.unknown ? kUnknownColumn : d.label)];
  }
  return m;
}

std::vector<std::string> confusion_table(const RunDecisions::Matrix& m) {
  std::vector<std::string> out;
  std::size_t w0 = 4;  // "true"
  for (const std::string& r : m.rows) w0 = std::max(w0, r.size());
  std::vector<std::size_t> w;
  for (std::size_t c = 0; c < m.columns.size(); ++c) {
    std::size_t cw = std::max<std::size_t>(3, m.columns[c].size());
    for (const auto& row : m.counts) cw = std::max(cw, std::to_string(row[c]).size());
    w.push_back(cw);
  }
  const auto pad_left = [](const std::string& s, std::size_t n) {
    return s.size() >= n ? s : std::string(n - s.size(), ' ') + s;
  };
  const auto pad_right = [](const std::string& s, std::size_t n) {
    return s.size() >= n ? s : s + std::string(n - s.size(), ' ');
  };
  std::string head = pad_right("true", w0);
  for (std::size_t c = 0; c < m.columns.size(); ++c) head += "  " + pad_left(m.columns[c], w[c]);
  head += "  recall";
  out.push_back(head);
  for (std::size_t r = 0; r < m.rows.size(); ++r) {
    std::string line = pad_right(m.rows[r], w0);
    std::uint64_t total = 0, right = 0;
    for (std::size_t c = 0; c < m.columns.size(); ++c) {
      line += "  " + pad_left(std::to_string(m.counts[r][c]), w[c]);
      total += m.counts[r][c];
      if (m.columns[c] == m.rows[r]) right += m.counts[r][c];
    }
    line += "  " + pad_left(total ? pct(double(right) / double(total)) : "-", 6);
    out.push_back(line);
  }
  return out;
}

std::vector<std::string> RunDecisions::text() const {
  std::vector<std::string> out;
  if (!decisions_.empty()) {
    const std::size_t n = count(), unk = unknown(), lab = labelled();
    std::string line = "decisions: " + std::to_string(n) + " (" + std::to_string(n - unk) +
                       " decided, " + std::to_string(unk) + " unknown)";
    if (lab > 0) {
      const std::size_t r = right();
      line += "; right " + std::to_string(r) + " of " + std::to_string(lab) + " (" +
              pct(double(r) / double(lab)) + ", unknown counted wrong)";
      if (lab < n) line += "; " + std::to_string(n - lab) + " without a true label";
    } else {
      line += "; no true labels in the stream, so no accuracy";
    }
    out.push_back(line);
    if (lab > 0) {
      out.push_back("confusion matrix (rows: true label, columns: decided):");
      for (const std::string& l : confusion_table(confusion())) out.push_back("  " + l);
    }
  }
  for (const auto& [src, per] : learned_) {
    std::uint64_t total = 0;
    for (const auto& [label, c] : per) total += c;
    std::string line = "learned: " + src + ": " + std::to_string(total) +
                       (total == 1 ? " sequence" : " sequences");
    if (!per.empty()) {
      line += " (";
      bool first = true;
      for (const auto& [label, c] : per) {
        line += (first ? "" : ", ") + label + " " + std::to_string(c);
        first = false;
      }
      line += ")";
    }
    out.push_back(line);
  }
  return out;
}

nlohmann::json RunDecisions::json() const {
  nlohmann::json j;
  const std::size_t n = count(), unk = unknown(), lab = labelled(), r = right();
  j["count"] = n;
  j["decided"] = n - unk;
  j["unknown"] = unk;
  j["labelled"] = lab;
  if (lab > 0) {
    j["right"] = r;
    j["accuracy"] = double(r) / double(lab);
    const Matrix m = confusion();
    j["confusion"] = {{"rows", m.rows}, {"columns", m.columns}, {"counts", m.counts}};
  } else {
    j["right"] = nullptr;
    j["accuracy"] = nullptr;
    j["confusion"] = nullptr;
  }
  nlohmann::json list = nlohmann::json::array();
  for (const Decision& d : decisions_) {
    nlohmann::json e = {{"source", d.source},   {"start", d.start},       {"end", d.end},
                        {"label", d.label},     {"distance", d.distance}, {"margin", d.margin},
                        {"unknown", d.unknown}, {"learned", d.learned}};
    e["true_label"] = d.true_label.empty() ? nlohmann::json(nullptr) : nlohmann::json(d.true_label);
    list.push_back(e);
  }
  j["list"] = list;
  return j;
}

}  // namespace mimic::cli
