// Writing many files, each atomically, with one filesystem sync for the lot instead of one fsync
// per file (567 marker files: about 0.3 s instead of 8 s on this machine's ext4).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace mimic {

class AtomicFileBatch {
 public:
  AtomicFileBatch() = default;
  AtomicFileBatch(const AtomicFileBatch&) = delete;
  AtomicFileBatch& operator=(const AtomicFileBatch&) = delete;
  // Removes the temporary files of a batch that was not committed.
  ~AtomicFileBatch();

  // Writes `contents` to a temporary file beside `path` (nothing at `path` changes yet). Throws
  // mimic::Error naming the path and the system's reason.
  void add(const std::string& path, std::string_view contents);
  // Syncs the temporaries to disk (syncfs), renames each over its target, then syncs the folders.
  // After it returns every file is in place and durable; throws mimic::Error on failure.
  void commit();
  std::size_t size() const { return pending_.size(); }

 private:
  struct Pending {
    std::string tmp, target, dir;
  };
  std::vector<Pending> pending_;
};

}  // namespace mimic
