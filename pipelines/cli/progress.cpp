// Progress display shared by every subcommand (progress.hpp).
#include "pipelines/cli/progress.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace mimic::cli {

namespace {

std::atomic<bool> g_quiet{false};

std::string number(double v) {
  char b[32];
  if (std::fabs(v - std::round(v)) < 1e-9 && std::fabs(v) < 1e15)
    std::snprintf(b, sizeof b, "%.0f", v);
  else
    std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

// Columns of the terminal on stderr (0 when unknown).
int terminal_columns() {
  winsize w{};
  if (ioctl(STDERR_FILENO, TIOCGWINSZ, &w) == 0 && w.ws_col > 0) return w.ws_col;
  return 0;
}

}  // namespace

void set_progress_quiet(bool quiet) { g_quiet = quiet; }

ProgressStyle progress_style() {
  if (const char* e = std::getenv("MIMIC_PROGRESS")) {
    const std::string_view v(e);
    if (v == "off") return ProgressStyle::off;
    if (v == "bar") return ProgressStyle::bar;
    if (v == "lines") return ProgressStyle::lines;
  }
  if (g_quiet) return ProgressStyle::off;
  return isatty(STDERR_FILENO) == 1 ? ProgressStyle::bar : ProgressStyle::lines;
}

std::string format_duration(double s, bool tenths) {
  if (!std::isfinite(s) || s < 0) return "?";
  const auto units = static_cast<long long>(std::llround(tenths ? s * 10 : s));
  const long long total = tenths ? units / 10 : units;
  const long long h = total / 3600, m = (total / 60) % 60, sec = total % 60;
  char b[64];
  if (h > 0)
    std::snprintf(b, sizeof b, "%lld:%02lld:%02lld", h, m, sec);
  else
    std::snprintf(b, sizeof b, "%lld:%02lld", m, sec);
  std::string out = b;
  if (tenths) out += "." + std::to_string(units % 10);
  return out;
}

Progress::Progress(std::string what, double total, std::string unit, bool time_unit)
    : what_(std::move(what)),
      unit_(std::move(unit)),
      total_(total),
      time_unit_(time_unit),
      style_(progress_style()),
      start_(Clock::now()) {
  if (const char* e = std::getenv("MIMIC_PROGRESS_INTERVAL")) {
    char* end = nullptr;
    const double v = std::strtod(e, &end);
    if (end != e && v > 0 && std::isfinite(v)) interval_ = first_ = v;
  }
}

Progress::~Progress() { finish(); }

double Progress::elapsed() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

void Progress::set_total(double total) {
  std::lock_guard<std::mutex> lock(mu_);
  total_ = total;
}

void Progress::update(double done, const std::string& detail) {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_ || style_ == ProgressStyle::off) return;
  done_ = done;
  detail_ = detail;
  const auto now = Clock::now();
  const double since_start = std::chrono::duration<double>(now - start_).count();
  const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
  if (style_ == ProgressStyle::bar) {
    if (since_start < 0.5 || (drawn_once_ && since_draw < 0.125)) return;
  } else {
    if (since_start < first_ || (drawn_once_ && since_draw < interval_)) return;
  }
  draw_locked(now);
}

std::string Progress::line_locked(bool plain) const {
  const double t = std::chrono::duration<double>(Clock::now() - start_).count();
  // Stream times of a short stream with tenths of a second ("0:00.5 of 0:01.0").
  const bool tenths = time_unit_ && std::max(done_, total_) < 60;
  const auto amount = [&](double v) { return time_unit_ ? format_duration(v, tenths) : number(v); };
  const bool known = total_ > 0;
  const double frac = known ? std::clamp(done_ / total_, 0.0, 1.0) : 0.0;
  std::string eta;
  if (known && done_ > 0 && t > 0) eta = format_duration((total_ - done_) * t / done_);
  std::string counts = amount(done_);
  if (known) counts += (time_unit_ ? " of " : "/") + amount(total_);
  if (!unit_.empty())
    counts += " " + unit_;
  else if (time_unit_ && !known)
    counts += " of stream";
  char pct[16];
  std::snprintf(pct, sizeof pct, "%3.0f%%", 100.0 * frac);
  std::string s;
  if (plain) {
    s = "mimic: " + what_ + ": ";
    if (known) {
      char p[16];
      std::snprintf(p, sizeof p, "%.0f%%", 100.0 * frac);
      s += std::string(p) + " (" + counts + ")";
    } else {
      s += counts;
    }
    s += ", " + format_duration(t) + " elapsed";
    if (!eta.empty()) s += ", ETA " + eta;
    if (!detail_.empty()) s += ", " + detail_;
  } else {
    s = what_ + "  ";
    if (known) {
      constexpr int kWidth = 20;
      const int full = static_cast<int>(std::floor(frac * kWidth));
      s += "[" + std::string(full, '#') + std::string(kWidth - full, '-') + "] " + pct + "  ";
    }
    s += counts + "  " + format_duration(t);
    if (!eta.empty()) s += ", ETA " + eta;
    if (!detail_.empty()) s += "  " + detail_;
  }
  return s;
}

void Progress::draw_locked(Clock::time_point now) {
  last_draw_ = now;
  drawn_once_ = true;
  if (style_ == ProgressStyle::bar) {
    std::string s = line_locked(false);
    const int cols = terminal_columns();
    if (cols > 1 && s.size() >= std::size_t(cols)) s.resize(std::size_t(cols - 1));
    std::fprintf(stderr, "\r\033[K%s", s.c_str());
    shown_ = true;
  } else {
    std::fprintf(stderr, "%s\n", line_locked(true).c_str());
  }
  std::fflush(stderr);
}

void Progress::clear() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!shown_) return;
  std::fprintf(stderr, "\r\033[K");
  std::fflush(stderr);
  shown_ = false;
  drawn_once_ = false;  // redraw at the next update
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  finished_ = true;
  if (shown_) {
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    shown_ = false;
  }
}

}  // namespace mimic::cli
