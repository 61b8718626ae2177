#include "base/checkpoint.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <random>
#include <vector>

#include "base/crc32.hpp"
#include "base/error.hpp"

namespace mimic {

std::string previous_generation_path(const std::string& path) { return path + ".prev"; }

std::uint64_t new_lineage() {
  std::random_device rd;
  std::uint64_t v = 0;
  while (v == 0) v = (std::uint64_t(rd()) << 32) ^ rd();
  return v;
}

std::optional<CheckpointId> peek_generation(const std::string& path, const FileKind& kind,
                                            std::string_view magic) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::nullopt;
  InputFile f = InputFile::open(path, kind);
  char head[kContainerHeader];
  std::size_t have = 0;
  while (have < sizeof head) {
    const std::size_t n = f.read(head + have, sizeof head - have);
    if (n == 0) break;
    have += n;
  }
  return Container::peek(std::string_view(head, have), magic);
}

void save_generation(const WriterLock& lock, std::string_view bytes, std::string_view magic) {
  if (!lock.held()) throw Error("save_generation: the lock is not held");
  const std::string& path = lock.path();
  const auto next = Container::peek(bytes, magic);
  if (!next) throw Error(path + ": save_generation: not a container");
  remove_stale_temporaries(path);
  remove_stale_temporaries(previous_generation_path(path));
  // Keep the current file (whatever it holds) as the previous generation, unless it already is
  // this checkpoint (saved again after going back to it); with no current file, keep none.
  const FileKind any{"a state file", ~std::uint64_t(0)};
  std::optional<CheckpointId> current;
  try {
    current = peek_generation(path, any, magic);
  } catch (const Error&) {
    current.reset();  // not a container of this magic (an old file, a damaged one): kept as is
  }
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  const std::string prev = previous_generation_path(path);
  if (!exists && ::unlink(prev.c_str()) != 0 && errno != ENOENT)
    throw Error(prev + ": cannot remove the previous generation of a file that is gone: " +
                std::strerror(errno));
  if (exists && !(current && *current == *next)) {
    // A hidden temporary name beside it (removed first: a writer killed here left it).
    std::string tmp = temporary_pattern(prev);
    tmp.replace(tmp.size() - 6, 6, "link00");
    ::unlink(tmp.c_str());
    if (::link(path.c_str(), tmp.c_str()) != 0 || ::rename(tmp.c_str(), prev.c_str()) != 0) {
      const int err = errno;
      ::unlink(tmp.c_str());
      throw Error(path + ": cannot keep the previous generation as " + prev + ": " +
                  std::strerror(err));
    }
  }
  write_file_atomically(path, bytes);
}

std::optional<LoadedGeneration> load_generation(const std::string& path, const FileKind& kind,
                                                std::string_view magic,
                                                std::optional<CheckpointId> at_most) {
  // PATH is only ever replaced by rename, never removed: absent means nothing was saved yet.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 && errno == ENOENT) return std::nullopt;
  LoadedGeneration out{read_file(path, kind), path, {}};
  if (auto id = Container::peek(out.bytes, magic)) out.id = *id;
  if (at_most && at_most->lineage != 0 && out.id.lineage == at_most->lineage &&
      out.id.generation > at_most->generation) {
    const std::string prev = previous_generation_path(path);
    std::optional<CheckpointId> p;
    try {
      p = peek_generation(prev, kind, magic);
    } catch (const Error&) {
      p.reset();
    }
    if (p && p->lineage == at_most->lineage && p->generation <= at_most->generation) {
      out.bytes = read_file(prev, kind);
      out.path = prev;
      if (auto id = Container::peek(out.bytes, magic)) out.id = *id;
    }
  }
  return out;
}

}  // namespace mimic

namespace mimic {

void write_pair_record(ContainerWriter& w, std::string_view partner_path) {
  w.record(kPairTag, 1, /*optional=*/true).str(partner_path);
}

std::string pair_of(const Container& c) {
  auto r = c.reader(kPairTag);
  if (!r) return {};
  std::string p = r->str(1u << 16, "partner path");
  r->expect_end();
  return p;
}

std::string with_pair_record(std::string_view bytes, std::string_view magic,
                             std::string_view partner) {
  if (!Container::peek(bytes, magic) || bytes.size() < kContainerHeader + 4)
    throw Error("with_pair_record: not a container");
  FieldWriter payload;
  payload.str(partner);
  FieldWriter w;
  // The exact size, reserved: growing by doubling would make every save of a model hold twice
  // its size for a moment (the soak's resident memory, docs/reliability.md).
  w.out.reserve(bytes.size() + 16 + payload.out.size());
  w.out.assign(bytes.substr(0, bytes.size() - 4));  // without the CRC
  w.out.append(kPairTag, 4);
  w.u16(1);
  w.u16(1);  // optional: a reader that does not know it skips it
  w.u64(payload.out.size());
  w.out += payload.out;
  const std::uint64_t total = w.out.size() + 4;
  std::memcpy(w.out.data() + 16, &total, 8);
  w.u32(crc32(w.out));
  return std::move(w.out);
}

std::string partner_in(std::string_view bytes, std::string_view magic, const std::string& name) {
  if (!Container::peek(bytes, magic) || bytes.size() < kContainerHeader + 4) return {};
  // The tags it holds (a record is tag, u16 version, u16 flags, u64 length, then the length's
  // bytes), so that the check below takes every record as known; parse() checks the rest.
  std::vector<std::string> tags;
  for (std::size_t pos = kContainerHeader; pos + 16 <= bytes.size() - 4;) {
    std::uint64_t n = 0;
    std::memcpy(&n, bytes.data() + pos + 8, 8);
    tags.emplace_back(bytes.substr(pos, 4));
    if (n > bytes.size() - 4 - pos - 16) break;
    pos += 16 + n;
  }
  const std::vector<std::string_view> known(tags.begin(), tags.end());
  return pair_of(Container::parse(bytes, magic, "state file", name, known));
}

CheckpointFile::CheckpointFile(std::string path, std::string_view magic, std::string_view who)
    : lock_(WriterLock::acquire(path, who)), magic_(magic) {}

CheckpointId CheckpointFile::next() {
  CheckpointId id = last_;
  if (id.lineage == 0) id.lineage = new_lineage();
  ++id.generation;
  return id;
}

void CheckpointFile::save(std::string_view bytes, CheckpointId id) {
  save_generation(lock_, bytes, magic_);
  last_ = id;
}

namespace {

// Puts PATH.prev back as PATH (a hard link renamed over it), keeping nothing else.
void restore_previous(const WriterLock& lock) {
  const std::string& path = lock.path();
  const std::string prev = previous_generation_path(path);
  std::string tmp = temporary_pattern(path);
  tmp.replace(tmp.size() - 6, 6, "back00");
  ::unlink(tmp.c_str());
  if (::link(prev.c_str(), tmp.c_str()) != 0 || ::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw Error(path + ": cannot go back to its previous generation " + prev + ": " +
                std::strerror(err));
  }
}

}  // namespace

std::string rewind_leader(const WriterLock& leader, std::string_view leader_magic,
                          const std::string& follower, std::string_view follower_magic,
                          const FileKind& kind,
                          const std::function<bool(std::string_view)>& names_follower) {
  if (!leader.held()) throw Error("rewind_leader: the lock is not held");
  const std::string& path = leader.path();
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return {};
  std::optional<CheckpointId> l, f, p;
  std::string bytes;
  try {
    bytes = read_file(path, kind);
    l = Container::peek(bytes, leader_magic);
  } catch (const Error&) {
    return {};  // the loader reports what is wrong with it
  }
  if (!l || l->lineage == 0 || !names_follower(bytes)) return {};
  try {
    f = peek_generation(follower, kind, follower_magic);
  } catch (const Error&) {
    f.reset();
  }
  if (f && *f == *l) return {};
  const std::string prev = previous_generation_path(path);
  const bool has_prev = ::stat(prev.c_str(), &st) == 0;
  if (has_prev) {
    bool paired_before = false;
    try {
      const std::string pb = read_file(prev, kind);
      p = Container::peek(pb, leader_magic);
      paired_before = names_follower(pb);
    } catch (const Error&) {
      p.reset();
    }
    if (paired_before && !(p && f && *p == *f))
      return path + " (checkpoint " + std::to_string(l->generation) + ") and " + follower + " (" +
             (f ? "checkpoint " + std::to_string(f->generation) : std::string("none")) +
             ") were saved apart (one learned without the other): left as they are";
    restore_previous(leader);
    return path + " went back from checkpoint " + std::to_string(l->generation) +
           " to the file it replaced, the checkpoint " + follower +
           " holds (the run before stopped between their two saves)";
  }
  if (::unlink(path.c_str()) != 0)
    throw Error(path + ": cannot remove an unfinished first checkpoint: " + std::strerror(errno));
  return path + " was removed: its first checkpoint " + std::to_string(l->generation) +
         " never reached " + follower + " (the run before stopped between their two saves)";
}

std::string reconcile_pair(const std::string& follower, std::string_view follower_magic,
                           const std::string& leader, std::string_view leader_magic,
                           const FileKind& kind) {
  std::optional<CheckpointId> f, l;
  try {
    f = peek_generation(follower, kind, follower_magic);
    l = peek_generation(leader, kind, leader_magic);
  } catch (const Error&) {
    return {};  // the loaders report what is wrong with the files
  }
  if (!f || !l || f->lineage == 0 || f->lineage != l->lineage || f->generation == l->generation)
    return {};
  auto prev_at = [&](const std::string& p, std::string_view magic) {
    try {
      return peek_generation(previous_generation_path(p), kind, magic);
    } catch (const Error&) {
      return std::optional<CheckpointId>();
    }
  };
  const std::string at_f = std::to_string(f->generation), at_l = std::to_string(l->generation);
  if (l->generation == f->generation + 1) {
    const auto lp = prev_at(leader, leader_magic);
    if (!lp || !(*lp == *f)) return {};
    WriterLock lock;
    try {
      lock = WriterLock::acquire(leader, "putting a checkpoint pair back together");
    } catch (const Error&) {
      return leader + " is at checkpoint " + at_l + " and " + follower + " at " + at_f +
             ", but another process writes " + leader + ": left as they are";
    }
    restore_previous(lock);
    return leader + " went back from checkpoint " + at_l + " to " + at_f + ", the checkpoint " +
           follower + " holds (the run before stopped between their two saves)";
  }
  if (f->generation == l->generation + 1) {
    const auto fp = prev_at(follower, follower_magic);
    if (!fp || !(*fp == *l)) return {};
    WriterLock lock = WriterLock::acquire(follower, "putting a checkpoint pair back together");
    restore_previous(lock);
    return follower + " went back from checkpoint " + at_f + " to " + at_l + ", the checkpoint " +
           leader + " holds";
  }
  return leader + " is at checkpoint " + at_l + " and " + follower + " at " + at_f +
         ": they were saved apart (one learned without the other) and are left as they are";
}

}  // namespace mimic
