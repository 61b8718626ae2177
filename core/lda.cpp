#include "core/lda.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>

#include "base/atomic_file.hpp"
#include "base/error.hpp"
#include "base/text.hpp"
#include "core/matrix_codec.hpp"

namespace mimic {

namespace {

// Rank-one (spatio-temporal) or rank-q (spatial) outer product of an offset, added with weight w.
void add_outer(Eigen::MatrixXd& S, const Eigen::MatrixXd& delta, SampleSpace space, double w) {
  if (space == SampleSpace::kSpatial) {
    S.noalias() += w * delta * delta.transpose();
  } else {
    Eigen::Map<const Eigen::VectorXd> v(delta.data(), delta.size());
    S.noalias() += w * v * v.transpose();
  }
}

// What is wrong with a declared shape, or "" (the caps in core/lda.hpp).
std::string shape_problem(const LdaOptions& o, std::int64_t rows, std::int64_t frames) {
  if (rows < 0 || rows > kLdaMaxRows)
    return "rows " + std::to_string(rows) + " is outside [0, " + std::to_string(kLdaMaxRows) + "]";
  if (frames < 0 || frames > kLdaMaxFrames)
    return "frames " + std::to_string(frames) + " is outside [0, " + std::to_string(kLdaMaxFrames) +
           "]";
  if (rows * frames > kLdaMaxMeanValues)
    return "rows x frames = " + std::to_string(rows * frames) + " values per class, more than " +
           std::to_string(kLdaMaxMeanValues);
  const std::int64_t side = o.space == SampleSpace::kSpatial ? rows : rows * frames;
  if (o.keep_scatter && side > 0 && side > kLdaMaxScatterValues / side)
    return "a full scatter matrix of " + std::to_string(side) + " x " + std::to_string(side) +
           " is more than " + std::to_string(kLdaMaxScatterValues) +
           " values (keep traces only, keep_scatter 0)";
  return {};
}

}  // namespace

Eigen::Index LdaModel::scatter_size() const {
  return options_.space == SampleSpace::kSpatial ? rows_ : rows_ * frames_;
}

std::size_t LdaModel::n() const {
  std::size_t total = 0;
  for (const auto& c : classes_) total += c.n;
  return total;
}

const ClassStatistics& LdaModel::class_statistics(std::size_t i) const {
  if (i >= classes_.size())
    throw Error("lda: class index " + std::to_string(i) + " out of range (model has " +
                std::to_string(classes_.size()) + " classes)");
  return classes_[i];
}

std::optional<std::size_t> LdaModel::index_of(std::string_view label) const {
  for (std::size_t i = 0; i < classes_.size(); ++i)
    if (classes_[i].label == label) return i;
  return std::nullopt;
}

std::vector<std::string> LdaModel::labels() const {
  std::vector<std::string> out;
  out.reserve(classes_.size());
  for (const auto& c : classes_) out.push_back(c.label);
  return out;
}

void LdaModel::check_shape(const Sequence& s, std::string_view label) {
  if (label.empty()) throw Error("lda: a sequence without a label cannot be added to a class");
  if (std::string why = label_problem(label); !why.empty()) throw Error("lda: " + why);
  if (s.X.size() == 0)
    throw Error("lda: sequence '" + std::string(label) + "' is empty (no frames or no markers)");
  if (!s.X.allFinite())
    throw Error("lda: sequence '" + std::string(label) +
                "' has missing or non-finite values; fill gaps first");
  if (rows_ == 0) return;
  if (s.X.rows() != rows_ || s.X.cols() != frames_)
    throw Error("lda: sequence '" + std::string(label) + "' is " + std::to_string(s.X.rows()) +
                " x " + std::to_string(s.X.cols()) + " but the model holds " +
                std::to_string(rows_) + " x " + std::to_string(frames_) +
                " sequences (rows x frames); resample it to " + std::to_string(frames_) +
                " frames first");
}

std::size_t LdaModel::class_slot(std::string_view label) {
  if (auto i = index_of(label)) return *i;
  if (std::string why = label_problem(label); !why.empty()) throw Error("lda: " + why);
  ClassStatistics c;
  c.label = std::string(label);
  c.mean = Eigen::MatrixXd::Zero(rows_, frames_);
  if (options_.keep_scatter) c.scatter = Eigen::MatrixXd::Zero(scatter_size(), scatter_size());
  classes_.push_back(std::move(c));
  return classes_.size() - 1;
}

void LdaModel::add(const Sequence& sequence) { add(sequence, sequence.label); }

void LdaModel::add(const Sequence& sequence, std::string_view label) {
  check_shape(sequence, label);
  if (rows_ == 0) {
    rows_ = sequence.X.rows();
    frames_ = sequence.X.cols();
  }
  ClassStatistics& c = classes_[class_slot(label)];
  // Welford: delta about the old mean, mean moves by delta/(n+1), scatter gains n/(n+1) delta
  // delta^T.
  const Eigen::MatrixXd delta = sequence.X - c.mean;
  const double n0 = double(c.n);
  const double w = n0 / (n0 + 1.0);
  c.mean += delta / (n0 + 1.0);
  if (options_.keep_scatter && c.n > 0) add_outer(c.scatter, delta, options_.space, w);
  c.scatter_trace += w * delta.squaredNorm();
  ++c.n;
}

void LdaModel::merge(const LdaModel& other) {
  if (other.classes_.empty()) return;
  if (other.options_.space != options_.space)
    throw Error("lda: cannot merge a " + std::string(to_string(other.options_.space)) +
                " model into a " + std::string(to_string(options_.space)) + " one");
  if (other.options_.keep_scatter != options_.keep_scatter)
    throw Error("lda: cannot merge models that differ in keeping full scatter matrices");
  if (rows_ != 0 && (other.rows_ != rows_ || other.frames_ != frames_))
    throw Error("lda: cannot merge a model of " + std::to_string(other.rows_) + " x " +
                std::to_string(other.frames_) + " sequences into one of " + std::to_string(rows_) +
                " x " + std::to_string(frames_));
  if (rows_ == 0) {
    rows_ = other.rows_;
    frames_ = other.frames_;
  }
  if (!layout_ && other.layout_) layout_ = other.layout_;
  for (const ClassStatistics& o : other.classes_) {
    ClassStatistics& c = classes_[class_slot(o.label)];
    if (c.n == 0) {
      c = o;
      continue;
    }
    const double n1 = double(c.n), n2 = double(o.n), nn = n1 + n2;
    const Eigen::MatrixXd d = o.mean - c.mean;
    const double w = n1 * n2 / nn;
    c.mean += d * (n2 / nn);
    if (options_.keep_scatter) {
      c.scatter += o.scatter;
      add_outer(c.scatter, d, options_.space, w);
    }
    c.scatter_trace += o.scatter_trace + w * d.squaredNorm();
    c.n += o.n;
  }
}

Eigen::MatrixXd LdaModel::mean() const {
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(rows_, frames_);
  const std::size_t total = n();
  if (total == 0) return m;
  for (const auto& c : classes_) m += double(c.n) * c.mean;
  return m / double(total);
}

Eigen::MatrixXd LdaModel::within_scatter() const {
  if (!options_.keep_scatter)
    throw Error("lda: this model keeps only scatter traces (keep_scatter = false), not S_wc");
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(scatter_size(), scatter_size());
  for (const auto& c : classes_) S += c.scatter;
  return S;
}

Eigen::MatrixXd LdaModel::weighted_offsets() const {
  const Eigen::MatrixXd m = mean();
  const Eigen::Index c = Eigen::Index(classes_.size());
  if (options_.space == SampleSpace::kSpatial) {
    Eigen::MatrixXd B(rows_, c * frames_);
    for (Eigen::Index i = 0; i < c; ++i)
      B.middleCols(i * frames_, frames_) =
          std::sqrt(double(classes_[std::size_t(i)].n)) * (classes_[std::size_t(i)].mean - m);
    return B;
  }
  Eigen::MatrixXd B(rows_ * frames_, c);
  for (Eigen::Index i = 0; i < c; ++i) {
    const Eigen::MatrixXd d = classes_[std::size_t(i)].mean - m;
    B.col(i) = std::sqrt(double(classes_[std::size_t(i)].n)) *
               Eigen::Map<const Eigen::VectorXd>(d.data(), d.size());
  }
  return B;
}

Eigen::MatrixXd LdaModel::between_scatter() const {
  if (classes_.empty()) return Eigen::MatrixXd::Zero(scatter_size(), scatter_size());
  const Eigen::MatrixXd B = weighted_offsets();
  Eigen::MatrixXd S = B * B.transpose();
  return S;
}

Eigen::MatrixXd LdaModel::total_scatter() const { return within_scatter() + between_scatter(); }

double LdaModel::within_trace() const {
  double t = 0.0;
  for (const auto& c : classes_) t += c.scatter_trace;
  return t;
}

double LdaModel::between_trace() const {
  const Eigen::MatrixXd m = mean();
  double t = 0.0;
  for (const auto& c : classes_) t += double(c.n) * (c.mean - m).squaredNorm();
  return t;
}

LdaModel::EigenBehaviours LdaModel::eigen_behaviours(std::optional<std::size_t> k) const {
  EigenBehaviours eb;
  const Eigen::Index size = scatter_size();
  if (classes_.empty() || size == 0) {
    eb.vectors.resize(size, 0);
    return eb;
  }
  // S_B = B B^T, so its eigenvectors are B's left singular vectors and its eigenvalues the squared
  // singular values: no (dims*l*q)^2 matrix is ever formed.
  const Eigen::MatrixXd B = weighted_offsets();
  Eigen::BDCSVD<Eigen::MatrixXd> svd(B, Eigen::ComputeThinU);
  const Eigen::VectorXd& s = svd.singularValues();
  const double tol = (s.size() ? s(0) : 0.0) * double(std::max(B.rows(), B.cols())) *
                     std::numeric_limits<double>::epsilon() * 10.0;
  Eigen::Index rank = 0;
  while (rank < s.size() && s(rank) > tol) ++rank;
  const std::size_t want = k.value_or(classes_.size() > 0 ? classes_.size() - 1 : 0);
  const Eigen::Index kk = std::min<Eigen::Index>(rank, Eigen::Index(want));
  eb.vectors = svd.matrixU().leftCols(kk);
  eb.values = s.head(kk).array().square();
  for (Eigen::Index j = 0; j < kk; ++j) {
    Eigen::Index at = 0;
    eb.vectors.col(j).cwiseAbs().maxCoeff(&at);
    if (eb.vectors(at, j) < 0) eb.vectors.col(j) = -eb.vectors.col(j);
  }
  return eb;
}

Eigen::MatrixXd LdaModel::coefficients(std::size_t i, const EigenBehaviours& eb) const {
  const Eigen::MatrixXd d = class_statistics(i).mean - mean();
  if (options_.space == SampleSpace::kSpatial) return eb.vectors.transpose() * d;
  return eb.vectors.transpose() * Eigen::Map<const Eigen::VectorXd>(d.data(), d.size());
}

Sequence LdaModel::synthesise(std::size_t i, SynthesisAnchor anchor,
                              std::optional<std::size_t> k) const {
  return synthesise(i, eigen_behaviours(k), anchor);
}

Sequence LdaModel::synthesise(std::size_t i, const EigenBehaviours& eb,
                              SynthesisAnchor anchor) const {
  const ClassStatistics& c = class_statistics(i);
  if (eb.vectors.rows() != scatter_size())
    throw Error("lda: eigen behaviours of size " + std::to_string(eb.vectors.rows()) +
                " do not belong to this model (scatter size " + std::to_string(scatter_size()) +
                ")");
  const Eigen::MatrixXd a = coefficients(i, eb);
  Eigen::MatrixXd proj = eb.vectors * a;  // E_B a_i
  proj.resize(rows_, frames_);            // no-op in the spatial space; un-vectorises otherwise
  Sequence out;
  out.X = proj + (anchor == SynthesisAnchor::kClassMean ? c.mean : mean());
  out.label = c.label;
  return out;
}

Eigen::VectorXd LdaModel::rest_pose(std::size_t frames) const {
  if (classes_.empty()) throw Error("lda: no classes yet, so no rest pose can be estimated");
  const Eigen::Index f = std::clamp<Eigen::Index>(Eigen::Index(frames), 1, frames_);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(rows_);
  for (const auto& c : classes_) r += double(c.n) * c.mean.leftCols(f).rowwise().mean();
  return r / double(n());
}

LdaModel LdaModel::from_statistics(LdaOptions options, Eigen::Index rows, Eigen::Index frames,
                                   std::vector<ClassStatistics> classes) {
  LdaModel m(options);
  if (classes.empty()) return m;
  if (rows <= 0 || frames <= 0) throw Error("lda: statistics need rows and frames > 0");
  m.rows_ = rows;
  m.frames_ = frames;
  const Eigen::Index s = m.scatter_size();
  if (std::string why = shape_problem(options, rows, frames); !why.empty())
    throw Error("lda: " + why);
  for (auto& c : classes) {
    const std::string name = "lda: class '" + c.label + "': ";
    if (c.label.empty()) throw Error("lda: a class has an empty label");
    if (std::string why = label_problem(c.label); !why.empty()) throw Error("lda: " + why);
    if (m.index_of(c.label)) throw Error(name + "appears twice");
    if (c.n == 0) throw Error(name + "n must be at least 1");
    if (c.mean.rows() != rows || c.mean.cols() != frames)
      throw Error(name + "mean is " + std::to_string(c.mean.rows()) + " x " +
                  std::to_string(c.mean.cols()) + ", expected " + std::to_string(rows) + " x " +
                  std::to_string(frames));
    if (!c.mean.allFinite()) throw Error(name + "mean has non-finite values");
    if (!std::isfinite(c.scatter_trace) || c.scatter_trace < 0)
      throw Error(name + "scatter trace must be finite and >= 0");
    if (options.keep_scatter) {
      if (c.scatter.rows() != s || c.scatter.cols() != s)
        throw Error(name + "scatter is " + std::to_string(c.scatter.rows()) + " x " +
                    std::to_string(c.scatter.cols()) + ", expected " + std::to_string(s) + " x " +
                    std::to_string(s));
      if (!c.scatter.allFinite()) throw Error(name + "scatter has non-finite values");
    } else {
      c.scatter.resize(0, 0);
    }
    m.classes_.push_back(std::move(c));
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Serialisation.

namespace {

constexpr int kFormatVersion = 1;

void put_double(std::string& out, double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void put_matrix(std::string& out, const char* key, const Eigen::MatrixXd& M) {
  out += key;
  out += ' ' + std::to_string(M.rows()) + ' ' + std::to_string(M.cols()) + '\n';
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    for (Eigen::Index c = 0; c < M.cols(); ++c) {
      if (c) out += ' ';
      put_double(out, M(r, c));
    }
    out += '\n';
  }
}

std::string hex8(std::uint32_t v) {
  static const char* digits = "0123456789abcdef";
  std::string s(8, '0');
  for (int i = 7; i >= 0; --i, v >>= 4) s[std::size_t(i)] = digits[v & 0xFu];
  return s;
}

// Line-oriented reader that knows where it is, so every error names line and column.
class Reader {
 public:
  Reader(std::string_view body, const std::string& source) : body_(body), source_(source) {}

  [[noreturn]] void fail(std::size_t column, const std::string& msg) const {
    throw ParseError(source_, line_no_, column, msg);
  }

  bool next_line() {
    if (pos_ >= body_.size()) return false;
    std::size_t nl = body_.find('\n', pos_);
    if (nl == std::string_view::npos) nl = body_.size();
    line_ = body_.substr(pos_, nl - pos_);
    pos_ = nl + 1;
    ++line_no_;
    return true;
  }

  // Reads the next line, which must start with `key` and a space (or be exactly `key`); returns
  // the rest of the line.
  std::string_view expect(std::string_view key) {
    if (!next_line()) {
      ++line_no_;
      fail(0, "file ends early: expected '" + std::string(key) + "' (truncated?)");
    }
    if (line_.substr(0, key.size()) != key ||
        (line_.size() > key.size() && line_[key.size()] != ' '))
      fail(1,
           "expected '" + std::string(key) + "', found '" + std::string(line_.substr(0, 40)) + "'");
    return line_.size() > key.size() ? line_.substr(key.size() + 1) : std::string_view{};
  }

  std::size_t column_of(std::string_view within) const {
    return std::size_t(within.data() - line_.data()) + 1;
  }

  // Whitespace-separated tokens of a string_view into the current line.
  static std::vector<std::string_view> tokens(std::string_view s) {
    std::vector<std::string_view> out;
    std::size_t i = 0;
    while (i < s.size()) {
      while (i < s.size() && s[i] == ' ') ++i;
      std::size_t j = i;
      while (j < s.size() && s[j] != ' ') ++j;
      if (j > i) out.push_back(s.substr(i, j - i));
      i = j;
    }
    return out;
  }

  double number(std::string_view tok) const {
    double v = 0;
    auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(v))
      fail(column_of(tok), "'" + std::string(tok) + "' is not a finite number");
    return v;
  }

  long long integer(std::string_view tok, long long lo, long long hi) const {
    long long v = 0;
    auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || v < lo || v > hi)
      fail(column_of(tok), "'" + std::string(tok) + "' is not an integer in [" +
                               std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return v;
  }

  long long single_integer(std::string_view key, long long lo, long long hi) {
    auto toks = tokens(expect(key));
    if (toks.size() != 1)
      fail(key.size() + 2, "expected one integer after '" + std::string(key) + "'");
    return integer(toks[0], lo, hi);
  }

  Eigen::MatrixXd matrix(std::string_view key, Eigen::Index rows, Eigen::Index cols) {
    auto toks = tokens(expect(key));
    if (toks.size() != 2) fail(key.size() + 2, "expected '" + std::string(key) + " ROWS COLS'");
    const long long r = integer(toks[0], 0, 1 << 24), c = integer(toks[1], 0, 1 << 24);
    if (r != rows || c != cols)
      fail(column_of(toks[0]), std::string(key) + " is " + std::to_string(r) + " x " +
                                   std::to_string(c) + ", expected " + std::to_string(rows) +
                                   " x " + std::to_string(cols));
    // Every value takes at least two bytes ("0" and a separator): a matrix larger than the rest of
    // the file could hold is refused before it is allocated.
    if (std::uint64_t(rows) * std::uint64_t(cols) >
        (body_.size() - std::min(pos_, body_.size())) / 2)
      fail(column_of(toks[0]), std::string(key) + " of " + std::to_string(rows) + " x " +
                                   std::to_string(cols) +
                                   " values is larger than the rest of the file (truncated?)");
    Eigen::MatrixXd M(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i) {
      if (!next_line()) {
        ++line_no_;
        fail(0, "file ends inside " + std::string(key) + " (truncated?)");
      }
      auto vals = tokens(line_);
      if (Eigen::Index(vals.size()) != cols)
        fail(
            vals.size() < std::size_t(cols) ? line_.size() + 1 : column_of(vals[std::size_t(cols)]),
            std::string(key) + " row " + std::to_string(i + 1) + " has " +
                std::to_string(vals.size()) + " values, expected " + std::to_string(cols));
      for (Eigen::Index j = 0; j < cols; ++j) M(i, j) = number(vals[std::size_t(j)]);
    }
    return M;
  }

  std::size_t line_no() const { return line_no_; }

 private:
  std::string_view body_;
  const std::string& source_;
  std::size_t pos_ = 0;
  std::size_t line_no_ = 0;
  std::string_view line_;
};

}  // namespace

std::string LdaModel::to_text() const {
  std::string out;
  out += "mimic-lda " + std::to_string(kFormatVersion) + '\n';
  out += "space " + std::string(to_string(options_.space)) + '\n';
  out += std::string("keep_scatter ") + (options_.keep_scatter ? "1" : "0") + '\n';
  out += "rows " + std::to_string(rows_) + '\n';
  out += "frames " + std::to_string(frames_) + '\n';
  if (layout_) {
    const std::string bones = layout_->bones_string();
    out += "layout " + std::to_string(layout_->dims()) + ' ' + layout_->names_string() + ' ' +
           (bones.empty() ? "-" : bones) + '\n';
  } else {
    out += "layout -\n";
  }
  out += "classes " + std::to_string(classes_.size()) + '\n';
  for (const auto& c : classes_) {
    out += "class " + c.label + '\n';
    out += "n " + std::to_string(c.n) + '\n';
    out += "trace ";
    put_double(out, c.scatter_trace);
    out += '\n';
    put_matrix(out, "mean", c.mean);
    if (options_.keep_scatter) put_matrix(out, "scatter", c.scatter);
  }
  out += "end\n";
  out += "crc32 " + hex8(crc32(out)) + '\n';
  return out;
}

LdaModel LdaModel::from_text(std::string_view text, const std::string& source) {
  // Integrity first: the last line must be "crc32 XXXXXXXX" over everything before it.
  std::string_view t = text;
  std::size_t total_lines = std::size_t(std::count(text.begin(), text.end(), '\n'));
  if (!t.empty() && t.back() != '\n')
    throw ParseError(source, total_lines + 1, 0,
                     "file does not end with a newline (truncated or damaged)");
  const std::size_t body_end = t.size() < 2 ? std::string_view::npos : t.rfind('\n', t.size() - 2);
  const std::string_view last =
      body_end == std::string_view::npos ? t : t.substr(body_end + 1, t.size() - body_end - 2);
  if (last.substr(0, 6) != "crc32 " || last.size() != 14)
    throw ParseError(source, total_lines, 1,
                     "no 'crc32' line at the end (truncated or not a mimic LDA state)");
  const std::string_view body = t.substr(0, body_end + 1);
  const std::string want = hex8(crc32(body));
  if (last.substr(6) != want)
    throw ParseError(source, total_lines, 7,
                     "checksum mismatch: file says " + std::string(last.substr(6)) +
                         ", contents give " + want + " (damaged file)");

  Reader rd(body, source);
  {
    auto v = Reader::tokens(rd.expect("mimic-lda"));
    if (v.size() != 1) rd.fail(11, "expected a version number after 'mimic-lda'");
    const long long version = rd.integer(v[0], 0, 1 << 30);
    if (version != kFormatVersion)
      rd.fail(11, "format version " + std::to_string(version) + " is not supported (this build " +
                      "reads version " + std::to_string(kFormatVersion) + ")");
  }
  LdaOptions opt;
  {
    std::string_view s = rd.expect("space");
    try {
      opt.space = parse_sample_space(s);
    } catch (const Error& e) {
      rd.fail(7, e.what());
    }
  }
  opt.keep_scatter = rd.single_integer("keep_scatter", 0, 1) == 1;
  const Eigen::Index rows = Eigen::Index(rd.single_integer("rows", 0, kLdaMaxRows));
  const Eigen::Index frames = Eigen::Index(rd.single_integer("frames", 0, kLdaMaxFrames));
  std::optional<Layout> layout;
  {
    std::string_view rest = rd.expect("layout");
    if (rest != "-") {
      auto toks = Reader::tokens(rest);
      if (toks.size() != 3) rd.fail(8, "expected 'layout DIMS NAMES BONES' or 'layout -'");
      const int dims = int(rd.integer(toks[0], 2, 3));
      try {
        layout = Layout::from_strings(toks[1], dims, toks[2] == "-" ? "" : toks[2]);
      } catch (const Error& e) {
        rd.fail(rd.column_of(toks[1]), e.what());
      }
      if (rows != 0 && Eigen::Index(layout->rows()) != rows)
        rd.fail(rd.column_of(toks[1]), "layout has " + std::to_string(layout->rows()) +
                                           " rows but the model says rows " + std::to_string(rows));
    }
  }
  if (std::string why = shape_problem(opt, rows, frames); !why.empty()) rd.fail(0, why);
  const long long count = rd.single_integer("classes", 0, kLdaMaxClasses);
  if (count > 0 && (rows == 0 || frames == 0)) rd.fail(0, "classes present but rows/frames are 0");
  const Eigen::Index ssize = opt.space == SampleSpace::kSpatial ? rows : rows * frames;
  std::vector<ClassStatistics> classes;
  for (long long i = 0; i < count; ++i) {
    ClassStatistics c;
    c.label = std::string(rd.expect("class"));
    if (c.label.empty()) rd.fail(7, "empty class label");
    std::size_t at = 0;
    if (std::string why = label_problem(c.label, &at); !why.empty()) rd.fail(7 + at, why);
    for (const auto& o : classes)
      if (o.label == c.label) rd.fail(7, "class '" + c.label + "' appears twice");
    c.n = std::size_t(rd.single_integer("n", 1, std::numeric_limits<long long>::max()));
    {
      auto toks = Reader::tokens(rd.expect("trace"));
      if (toks.size() != 1) rd.fail(7, "expected one number after 'trace'");
      c.scatter_trace = rd.number(toks[0]);
      if (c.scatter_trace < 0) rd.fail(7, "a scatter trace cannot be negative");
    }
    c.mean = rd.matrix("mean", rows, frames);
    if (opt.keep_scatter) c.scatter = rd.matrix("scatter", ssize, ssize);
    classes.push_back(std::move(c));
  }
  if (!Reader::tokens(rd.expect("end")).empty()) rd.fail(5, "unexpected text after 'end'");
  if (rd.next_line()) rd.fail(1, "unexpected line after 'end'");
  LdaModel m;
  try {
    m = from_statistics(opt, rows, frames, std::move(classes));
  } catch (const ParseError&) {
    throw;
  } catch (const Error& e) {
    throw ParseError(source, 0, 0, e.what());
  }
  if (count == 0) {
    m.rows_ = rows;
    m.frames_ = frames;
  }
  m.layout_ = std::move(layout);
  return m;
}

namespace {
constexpr char kLdaMagic[] = "MIMICLDA";
constexpr char kLdaTag[] = "LDA ";
constexpr std::uint16_t kLdaRecordVersion = 1;
constexpr std::uint64_t kMaxLayoutText = 1u << 20;
}  // namespace

std::string LdaModel::serialise(CheckpointId checkpoint) const {
  ContainerWriter file(kLdaMagic, checkpoint);
  FieldWriter& w = file.record(kLdaTag, kLdaRecordVersion);
  w.u8(std::uint8_t(options_.space));
  w.flag(options_.keep_scatter);
  w.i64(rows_);
  w.i64(frames_);
  w.str(layout_ ? layout_->names_string() : std::string());
  w.i64(layout_ ? layout_->dims() : 0);
  w.str(layout_ ? layout_->bones_string() : std::string());
  w.u64(classes_.size());
  auto mat = [&](const Eigen::MatrixXd& m, const std::string& label) {
    if (!m.allFinite())
      throw Error("lda: class '" + label +
                  "' holds values that are not finite (an overflow?); the state was not saved");
    write_matrix(w, m);
  };
  for (const auto& c : classes_) {
    w.str(c.label);
    w.u64(c.n);
    if (!std::isfinite(c.scatter_trace))
      throw Error("lda: class '" + c.label + "' has a scatter trace that is not finite");
    w.f64(c.scatter_trace);
    mat(c.mean, c.label);
    if (options_.keep_scatter) mat(c.scatter, c.label);
  }
  return file.finish();
}

std::optional<CheckpointId> LdaModel::checkpoint_of(std::string_view bytes) {
  return Container::peek(bytes, kLdaMagic);
}

LdaModel LdaModel::deserialise(std::string_view bytes, const std::string& name) {
  if (bytes.substr(0, 10) == "mimic-lda ") return from_text(bytes, name);
  const Container file = Container::parse(bytes, kLdaMagic, "LDA state file", name, {kLdaTag});
  const Container::Record* rec = file.find(kLdaTag);
  if (!rec) file.fail("damaged LDA state file: it holds no state (record 'LDA ' missing)");
  if (rec->version != kLdaRecordVersion)
    file.fail("LDA record version " + std::to_string(rec->version) +
              " is not supported (this mimic reads version " + std::to_string(kLdaRecordVersion) +
              "; a newer mimic wrote it?)");
  FieldReader r = file.reader(*rec);
  LdaOptions opt;
  opt.space = r.enumeration<SampleSpace>(2, "space");
  opt.keep_scatter = r.flag("keep_scatter");
  const auto rows = r.integer<Eigen::Index>(0, kLdaMaxRows, "rows");
  const auto frames = r.integer<Eigen::Index>(0, kLdaMaxFrames, "frames");
  if (std::string why = shape_problem(opt, rows, frames); !why.empty()) r.fail(why);
  const std::string names = r.str(kMaxLayoutText, "marker names");
  const int dims = r.integer<int>(0, 3, "dims");
  const std::string bones = r.str(kMaxLayoutText, "bones");
  std::optional<Layout> layout;
  if (!names.empty()) {
    try {
      layout = Layout::from_strings(names, dims, bones);
    } catch (const Error& e) {
      r.fail(std::string("layout: ") + e.what());
    }
    if (rows != 0 && Eigen::Index(layout->rows()) != rows)
      r.fail("the layout has " + std::to_string(layout->rows()) + " rows but the state says " +
             std::to_string(rows));
  }
  // A class takes at least 8 (label) + 8 (n) + 8 (trace) + 16 (mean) bytes.
  const std::size_t count = r.items(std::uint64_t(kLdaMaxClasses), 40, "class count");
  if (count > 0 && (rows == 0 || frames == 0)) r.fail("classes present but rows/frames are 0");
  std::vector<ClassStatistics> classes;
  for (std::size_t i = 0; i < count; ++i) {
    ClassStatistics c;
    c.label = r.str(kMaxLabelBytes, "class label");
    if (std::string why = label_problem(c.label); !why.empty())
      r.fail("class " + std::to_string(i + 1) + ": " + why);
    for (const auto& o : classes)
      if (o.label == c.label) r.fail("class '" + c.label + "' appears twice");
    c.n = r.count(std::numeric_limits<std::int64_t>::max(), "class count n");
    if (c.n == 0) r.fail("class '" + c.label + "': n must be at least 1");
    c.scatter_trace = r.finite("scatter trace");
    if (c.scatter_trace < 0) r.fail("class '" + c.label + "': a scatter trace cannot be negative");
    c.mean = read_matrix(r, "mean of class '" + c.label + "'");
    if (opt.keep_scatter) c.scatter = read_matrix(r, "scatter of class '" + c.label + "'");
    classes.push_back(std::move(c));
  }
  r.expect_end();
  LdaModel m;
  try {
    m = from_statistics(opt, rows, frames, std::move(classes));
  } catch (const Error& e) {
    file.fail(std::string("mismatched LDA state file: ") + e.what());
  }
  m.rows_ = rows;
  m.frames_ = frames;
  m.layout_ = std::move(layout);
  return m;
}

void LdaModel::save(const std::string& path, CheckpointId checkpoint) const {
  write_file_atomically(path, serialise(checkpoint));
}

LdaModel LdaModel::load(const std::string& path) {
  return deserialise(read_file(path, kLdaStateFileKind), path);
}

}  // namespace mimic
