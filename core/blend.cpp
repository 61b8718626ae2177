#include "core/blend.hpp"

#include <charconv>
#include <cmath>

#include "base/error.hpp"

namespace mimic {

namespace {

bool label_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == '-';
}

[[noreturn]] void spec_error(std::size_t column, const std::string& msg) {
  throw ParseError("blend", 1, column, msg);
}

std::string format_weight(double w) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, w);
  return std::string(buf, r.ptr);
}

}  // namespace

BlendSpec BlendSpec::parse(std::string_view text) {
  BlendSpec spec;
  spec.text = std::string(text);
  std::size_t i = 0;
  const auto skip = [&] {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  };
  if (text.find_first_not_of(" \t") == std::string_view::npos)
    spec_error(1, "empty blend: expected behaviour labels such as 'M2+M5' or 'M1:0.5+M4'");
  for (;;) {
    skip();
    BlendTerm term;
    term.column = i + 1;
    const std::size_t start = i;
    while (i < text.size() && label_char(text[i])) ++i;
    if (i == start) {
      if (i >= text.size() || text[i] == '+')
        spec_error(i + 1, "expected a behaviour label" +
                              std::string(i >= text.size() ? " after '+'" : " before '+'"));
      spec_error(i + 1, std::string("unexpected character '") + text[i] +
                            "': labels are made of [A-Za-z0-9_.-]");
    }
    term.label = std::string(text.substr(start, i - start));
    skip();
    if (i < text.size() && text[i] == ':') {
      ++i;
      skip();
      const std::size_t wstart = i;
      while (i < text.size() && text[i] != '+' && text[i] != ' ' && text[i] != '\t') ++i;
      const std::string_view tok = text.substr(wstart, i - wstart);
      if (tok.empty())
        spec_error(wstart + 1, "expected a weight after ':' for '" + term.label + "'");
      double w = 0;
      auto r = std::from_chars(tok.data(), tok.data() + tok.size(), w);
      if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(w))
        spec_error(wstart + 1, "weight '" + std::string(tok) + "' of '" + term.label +
                                   "' is not a finite number");
      term.weight = w;
      skip();
    }
    for (const BlendTerm& t : spec.terms)
      if (t.label == term.label)
        spec_error(term.column, "behaviour '" + term.label + "' appears twice (first at column " +
                                    std::to_string(t.column) + "); give it one weight");
    spec.terms.push_back(std::move(term));
    if (i >= text.size()) break;
    if (text[i] != '+')
      spec_error(i + 1, std::string("unexpected character '") + text[i] +
                            "': terms are joined with '+', weights follow ':'");
    ++i;
    skip();
    if (i >= text.size()) spec_error(i + 1, "expected a behaviour label after '+'");
  }
  return spec;
}

std::string BlendSpec::canonical() const {
  std::string s;
  for (const BlendTerm& t : terms) {
    if (!s.empty()) s += '+';
    s += t.label;
    if (t.weight != 1.0) s += ':' + format_weight(t.weight);
  }
  return s;
}

namespace {

std::vector<std::pair<std::size_t, double>> resolve(const LdaModel& model, const BlendSpec& spec) {
  if (spec.terms.empty()) throw Error("blend: the blend has no behaviours");
  std::vector<std::pair<std::size_t, double>> out;
  for (const BlendTerm& t : spec.terms) {
    auto i = model.index_of(t.label);
    if (!i) {
      std::string known;
      for (const auto& l : model.labels()) known += (known.empty() ? "" : ", ") + l;
      throw ParseError("blend", 1, t.column,
                       "unknown behaviour '" + t.label +
                           "' (the model knows: " + (known.empty() ? "none" : known) + ")");
    }
    out.emplace_back(*i, t.weight);
  }
  return out;
}

}  // namespace

BlendResult blend(const LdaModel& model, const BlendSpec& spec, const BlendOptions& options) {
  const auto terms = resolve(model, spec);
  BlendResult res;
  if (options.rest.size() == 0) {
    res.rest = model.rest_pose(options.rest_frames);
  } else {
    if (options.rest.size() != model.rows())
      throw Error("blend: the rest pose has " + std::to_string(options.rest.size()) +
                  " values but sequences have " + std::to_string(model.rows()) + " rows");
    if (!options.rest.allFinite()) throw Error("blend: the rest pose has non-finite values");
    res.rest = options.rest;
  }
  const auto eb = model.eigen_behaviours(options.k);
  Eigen::MatrixXd X = res.rest.replicate(1, model.frames());
  for (const auto& [i, w] : terms)
    X += w * (model.synthesise(i, eb, options.anchor).X.colwise() - res.rest);
  res.sequence.X = std::move(X);
  res.sequence.label = spec.canonical();
  return res;
}

BlendResult blend(const LdaModel& model, std::string_view spec, const BlendOptions& options) {
  return blend(model, BlendSpec::parse(spec), options);
}

Sequence literal_sum(const LdaModel& model, const BlendSpec& spec, const BlendOptions& options) {
  const auto terms = resolve(model, spec);
  const auto eb = model.eigen_behaviours(options.k);
  Sequence out;
  out.X = Eigen::MatrixXd::Zero(model.rows(), model.frames());
  for (const auto& [i, w] : terms) out.X += w * model.synthesise(i, eb, options.anchor).X;
  out.label = spec.canonical();
  return out;
}

namespace {
void check_pair(const Eigen::MatrixXd& a, const Eigen::MatrixXd& s) {
  if (a.rows() != s.rows() || a.cols() != s.cols())
    throw Error("accuracy: the actual performance is " + std::to_string(a.rows()) + " x " +
                std::to_string(a.cols()) + " but the synthesis is " + std::to_string(s.rows()) +
                " x " + std::to_string(s.cols()) + " (resample one of them)");
  if (!a.allFinite() || !s.allFinite()) throw Error("accuracy: non-finite values");
}
}  // namespace

double accuracy(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& synthesised) {
  check_pair(actual, synthesised);
  const double norm = actual.norm();
  if (norm == 0) throw Error("accuracy: the actual performance is all zero");
  return 1.0 - (actual - synthesised).norm() / norm;
}

double displacement_accuracy(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& synthesised,
                             const Eigen::VectorXd& rest) {
  check_pair(actual, synthesised);
  if (rest.size() != actual.rows())
    throw Error("accuracy: the rest pose has " + std::to_string(rest.size()) + " values, not " +
                std::to_string(actual.rows()));
  const Eigen::MatrixXd d = actual.colwise() - rest;
  const double norm = d.norm();
  if (norm == 0) throw Error("accuracy: the actual performance never leaves the rest pose");
  return 1.0 - (actual - synthesised).norm() / norm;
}

}  // namespace mimic
