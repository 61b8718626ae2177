// Progress of long work, on stderr, for every `mimic` subcommand that can take more than a moment
// (README.md, "The mimic command"). One helper, so every command shows progress the same way.
//
//   on a terminal   one line redrawn in place at most 8 times a second, after the work has run
//                   for half a second (quick work shows nothing):
//                     figure 4  [#########-------]  56%  13/23 k  0:07, ETA 0:05  k 14
//                   (no bar, percentage or ETA while the total is unknown)
//   off a terminal  a plain line every 5 s, the first after 2 s (a log or CI keeps a record of a
//                   long run without a line per step; quick work prints nothing):
//                     mimic: figure 4: 56% (13/23 k), 0:07 elapsed, ETA 0:05, k 14
//   quiet           nothing (--quiet of the command, or MIMIC_PROGRESS=off)
//
// MIMIC_PROGRESS=bar|lines|off overrides the choice made from the terminal (bar: the terminal
// form; lines: the plain form); MIMIC_PROGRESS_INTERVAL=SECONDS sets the plain form's interval
// (its first line then comes after one interval too). Thread-safe: update() may be called from
// any thread.
#pragma once

#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace mimic::cli {

enum class ProgressStyle { off, bar, lines };

// --quiet of the running command: no progress at all (set before the work starts).
void set_progress_quiet(bool quiet);
// The style in effect: MIMIC_PROGRESS, else off when quiet, else bar on a terminal, else lines.
ProgressStyle progress_style();

// "0:07", "1:05", "1:02:03" (hours only when needed), "0:07.3" with tenths; "?" for a negative or
// non-finite value.
std::string format_duration(double seconds, bool tenths = false);

class Progress {
 public:
  // `what` names the work ("figure 4", the pipeline's name); `total` is the amount of work in
  // `unit`s (0: unknown). With time_unit, done and total are seconds, shown as clock times.
  explicit Progress(std::string what, double total = 0, std::string unit = {},
                    bool time_unit = false);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void set_total(double total);
  // `done` units finished; `detail` is free text shown after the numbers (a file, counts).
  void update(double done, const std::string& detail = {});
  // Erases the terminal line so the caller can print; the next update() draws it again.
  void clear();
  // Ends the display (erases the terminal line); later updates are ignored.
  void finish();
  double elapsed() const;  // seconds since construction

 private:
  using Clock = std::chrono::steady_clock;
  std::string line_locked(bool plain) const;
  void draw_locked(Clock::time_point now);

  mutable std::mutex mu_;
  std::string what_, unit_, detail_;
  double total_ = 0, done_ = 0;
  bool time_unit_ = false;
  ProgressStyle style_;
  double interval_ = 5.0, first_ = 2.0;
  bool shown_ = false, finished_ = false;
  Clock::time_point start_, last_draw_;
  bool drawn_once_ = false;
};

}  // namespace mimic::cli
