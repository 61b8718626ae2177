#include "pipelines/studio/paths.hpp"

#include <stdexcept>

namespace mimic::studio {

namespace fs = std::filesystem;

namespace {

// The canonical form of a path that may not exist yet: its deepest existing ancestor resolved
// (symlinks followed), the rest appended.
fs::path canonical_for_write(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(p, ec);
  if (ec) throw PathRefused(p.string() + ": " + ec.message());
  return c;
}

bool inside(const fs::path& root, const fs::path& p) {
  auto r = root.begin(), q = p.begin();
  for (; r != root.end(); ++r, ++q)
    if (q == p.end() || *r != *q) return false;
  return true;
}

}  // namespace

PathPolicy::PathPolicy(const fs::path& root) : root_(fs::canonical(root)) {}

void PathPolicy::allow(const fs::path& file) {
  allowed_.insert(canonical_for_write(fs::absolute(file)));
}

fs::path PathPolicy::resolve(const std::string& path) const {
  if (path.empty()) throw PathRefused("no file name given");
  for (unsigned char c : path)
    if (c < 0x20 || c == 0x7f) throw PathRefused("the file name has a control byte");
  const fs::path p(path);
  for (const fs::path& part : p)
    if (part == "..") throw PathRefused(path + ": '..' is not allowed in a file name");
  const fs::path full = canonical_for_write(p.is_absolute() ? p : root_ / p);
  if (allowed_.count(full)) return full;
  if (!inside(root_, full) || full == root_)
    throw PathRefused(path + ": outside the studio's folder " + root_.string() +
                      " (start mimic studio with --root to work elsewhere)");
  return full;
}

std::string PathPolicy::display(const fs::path& p) const {
  if (inside(root_, p) && p != root_) return p.lexically_relative(root_).string();
  return p.string();
}

}  // namespace mimic::studio
