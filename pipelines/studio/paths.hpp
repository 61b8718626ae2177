// Where the studio's page may read and write files: under one folder (the root), or exactly the
// files named on the command line. Everything else a request names is refused, so a page (or
// anything else holding the token) cannot reach ../../etc/passwd or a symlink out of the folder.
#pragma once

#include <filesystem>
#include <set>
#include <stdexcept>
#include <string>

namespace mimic::studio {

class PathPolicy {
 public:
  // `root` must exist; it is made absolute and canonical.
  explicit PathPolicy(const std::filesystem::path& root);

  // Also allows this exact file (a path the user gave on the command line), wherever it is.
  void allow(const std::filesystem::path& file);

  // The absolute path a request's `path` names, or throws PathRefused with the reason. Refused: an
  // empty path, a NUL or control byte, a '..' component, a path (absolute, or through symlinks)
  // that leaves the root, unless it is one of the allowed files.
  std::filesystem::path resolve(const std::string& path) const;

  // How the page shows an absolute path: relative to the root when inside it.
  std::string display(const std::filesystem::path& p) const;

  const std::filesystem::path& root() const { return root_; }

 private:
  std::filesystem::path root_;
  std::set<std::filesystem::path> allowed_;
};

struct PathRefused : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace mimic::studio
