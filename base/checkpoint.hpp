// State files saved as checkpoints, so that two files written by two elements (ipca's model and
// lda-synth's LDA state) can be brought back to the same point after a crash. docs/formats.md,
// "Checkpoints".
//
// Each save of a file is a generation: the container header (base/container.hpp) holds its
// number and a lineage shared by the files saved together. Each save keeps the file it replaces
// as PATH.prev, so after a crash between the two saves of a pair (one file at G, the other still
// at G-1) the one ahead can go back (rewind_leader, reconcile_pair). load_generation takes, of
// PATH and PATH.prev, the newest generation not beyond the partner's.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "base/atomic_file.hpp"
#include "base/container.hpp"
#include "base/read_file.hpp"

namespace mimic {

// "PATH.prev": the previous generation kept beside PATH.
std::string previous_generation_path(const std::string& path);

// A random lineage (never 0).
std::uint64_t new_lineage();

// Writes `bytes` (a finished container with checkpoint id X) to lock.path() atomically, holding
// its WriterLock: removes the temporaries a killed writer left, keeps the current file (whatever it
// holds) as PATH.prev (a hard link replacing PATH.prev atomically) unless it already is checkpoint
// X, or removes
// PATH.prev when there is no current file, then renames the new file over PATH. So PATH.prev is
// always the file the last save replaced (none when that save created PATH). Throws mimic::Error
// naming the path.
void save_generation(const WriterLock& lock, std::string_view bytes, std::string_view magic);

struct LoadedGeneration {
  std::string bytes;
  std::string path;  // PATH or PATH.prev
  CheckpointId id;
};

// Reads PATH, or PATH.prev when PATH is beyond `at_most` (same lineage, higher generation) and
// PATH.prev is at most it. nullopt when PATH does not exist. Throws mimic::Error as read_file does.
std::optional<LoadedGeneration> load_generation(const std::string& path, const FileKind& kind,
                                                std::string_view magic,
                                                std::optional<CheckpointId> at_most = std::nullopt);

// The checkpoint PATH holds (header only), or nullopt when it does not exist or is not a container
// of this magic.
std::optional<CheckpointId> peek_generation(const std::string& path, const FileKind& kind,
                                            std::string_view magic);

// The optional record "PAIR" (version 1): the path of the file saved as the same checkpoints
// (lda-synth's state names ipca's model). Written by the follower of a pair.
inline constexpr char kPairTag[] = "PAIR";
void write_pair_record(ContainerWriter& w, std::string_view partner_path);
// The partner's path, or "" when the file has no PAIR record.
std::string pair_of(const Container& c);
// `bytes` (a finished container of `magic`, e.g. IncrementalPca::serialise's) with a PAIR record
// naming `partner` added (the length and CRC-32 made anew). Throws mimic::Error when `bytes` is
// not such a container.
std::string with_pair_record(std::string_view bytes, std::string_view magic,
                             std::string_view partner);
// The PAIR record's path of a container of `magic` ("" when it has none or `bytes` is not such a
// container, e.g. a file of mimic 0.1). Throws mimic::Error naming `name` when it is damaged.
std::string partner_in(std::string_view bytes, std::string_view magic, const std::string& name);

// One writer's handle on a state file saved as checkpoints: holds the file's WriterLock from
// construction to destruction (a second writer is refused at once), and numbers the saves.
class CheckpointFile {
 public:
  // Throws mimic::Error when another process writes `path`.
  CheckpointFile(std::string path, std::string_view magic, std::string_view who);
  const std::string& path() const { return lock_.path(); }
  const WriterLock& lock() const { return lock_; }
  // What was loaded (or saved) last: the next save continues its series.
  void continue_from(CheckpointId id) { last_ = id; }
  const CheckpointId& last() const { return last_; }
  // The id of the next save of this file's own series: generation + 1, the same lineage (a new
  // one when there is none yet).
  CheckpointId next();
  // Saves `bytes`, a container holding `id` (next() or a partner's), through save_generation.
  void save(std::string_view bytes, CheckpointId id);

 private:
  WriterLock lock_;
  std::string magic_;
  CheckpointId last_;
};

// A pair saved leader first (ipca's model, then lda-synth's state, for each checkpoint; the
// leader's file names the follower in its PAIR record from the first checkpoint they share). Run by
// the leader at start, holding its lock, before loading: when the leader's file is a checkpoint
// the follower never reached (the run before stopped between the two saves), the leader goes back
// to the file that save replaced (PATH.prev), or is removed when that save created it. That is the
// case when the leader names the follower, the follower is not at the leader's checkpoint, and the
// file the save replaced either is the follower's checkpoint or did not name the follower yet (the
// first checkpoint of the pair). `names_follower(bytes)` says whether a leader file names it.
// Returns what it did, in words for a log line ("" when nothing was to be done, or a sentence
// saying why the files are left as they are when they were saved apart).
std::string rewind_leader(const WriterLock& leader, std::string_view leader_magic,
                          const std::string& follower, std::string_view follower_magic,
                          const FileKind& kind,
                          const std::function<bool(std::string_view)>& names_follower);

// After a crash between the two saves of a pair's checkpoint, the leader (the file saved first:
// ipca's model) is at generation G and the follower (lda-synth's state, saved after it) still at
// G-1. reconcile_pair then puts the leader's previous generation back
// (under the leader's WriterLock, taken for the change; nothing happens when another process holds
// it), or rolls the follower back when it is the one ahead. Returns what it did, in words for a
// log line ("" when the pair was already consistent or unrelated).
std::string reconcile_pair(const std::string& follower, std::string_view follower_magic,
                           const std::string& leader, std::string_view leader_magic,
                           const FileKind& kind);

}  // namespace mimic
