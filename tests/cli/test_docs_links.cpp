// The repository's documentation is self-contained (issue #16 item 7): every link and image of
// README.md, pipelines/README.md and docs/*.md names a file inside the repository that exists
// (docs/reproduce.md's figures included), every #anchor names a heading of its page, and nothing
// points at the notes outside the repository (../shared, learning-notes.md) — the facts they held
// are stated in docs/learning.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "run_test_util.hpp"

namespace fs = std::filesystem;
using mimic_run_test::slurp;

namespace {

std::vector<fs::path> pages() {
  const fs::path src(MIMIC_SOURCE_DIR);
  std::vector<fs::path> v = {src / "README.md", src / "pipelines/README.md"};
  for (const auto& e : fs::directory_iterator(src / "docs"))
    if (e.path().extension() == ".md") v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

// The text outside code: fenced blocks, indented blocks and `code spans` removed.
std::string prose(const std::string& md) {
  std::string out;
  bool fenced = false;
  for (const std::string& line : mimic_run_test::lines(md)) {
    if (line.rfind("```", 0) == 0) {
      fenced = !fenced;
      continue;
    }
    if (fenced || line.rfind("    ", 0) == 0) continue;
    out += std::regex_replace(line, std::regex("`[^`]*`"), "") + "\n";
  }
  return out;
}

// GitHub's anchor of a heading: lower case, punctuation dropped (but - and _), spaces to -.
std::string slug(const std::string& heading) {
  std::string s;
  for (unsigned char c : heading) {
    if (std::isalnum(c) || c == '-' || c == '_' || c >= 0x80)
      s += char(std::tolower(c));
    else if (c == ' ')
      s += '-';
  }
  return s;
}

std::set<std::string> anchors(const fs::path& page) {
  std::set<std::string> a;
  bool fenced = false;
  for (const std::string& line : mimic_run_test::lines(slurp(page))) {
    if (line.rfind("```", 0) == 0) fenced = !fenced;
    if (fenced || line.empty() || line[0] != '#') continue;
    const std::size_t text = line.find_first_not_of('#');
    if (text == std::string::npos || line[text] != ' ') continue;
    std::string h = line.substr(text + 1);
    h.erase(std::remove(h.begin(), h.end(), '`'), h.end());
    std::string base = slug(h), s = base;
    for (int n = 1; a.count(s); ++n) s = base + "-" + std::to_string(n);
    a.insert(s);
  }
  return a;
}

}  // namespace

TEST(DocsLinks, EveryLinkNamesAFileOfTheRepositoryAndEveryAnchorAHeading) {
  const fs::path src = fs::canonical(MIMIC_SOURCE_DIR);
  const std::regex link(R"(\]\(([^)\s]+)\))");
  std::size_t checked = 0;
  for (const fs::path& page : pages()) {
    SCOPED_TRACE(page.lexically_relative(src).string());
    const std::string text = prose(slurp(page));
    EXPECT_EQ(text.find("learning-notes"), std::string::npos)
        << "names the notes outside the repository";
    for (auto it = std::sregex_iterator(text.begin(), text.end(), link);
         it != std::sregex_iterator(); ++it) {
      const std::string target = (*it)[1];
      if (target.rfind("http://", 0) == 0 || target.rfind("https://", 0) == 0 ||
          target.rfind("mailto:", 0) == 0)
        continue;
      ++checked;
      const std::size_t hash = target.find('#');
      const std::string file = target.substr(0, hash);
      const fs::path to = file.empty() ? page : fs::weakly_canonical(page.parent_path() / file);
      const std::string rel = to.lexically_relative(src).string();
      EXPECT_FALSE(rel.empty() || rel.rfind("..", 0) == 0) << target << ": outside the repository";
      EXPECT_TRUE(fs::exists(to)) << target << ": no such file";
      if (hash != std::string::npos && fs::exists(to) && to.extension() == ".md") {
        const std::string anchor = target.substr(hash + 1);
        EXPECT_TRUE(anchors(to).count(anchor)) << target << ": no heading '" << anchor << "'";
      }
    }
  }
  EXPECT_GE(checked, 20u) << "the pages lost their links?";
}

// The reading of a page: anchors as GitHub makes them, code left out.
TEST(DocsLinks, AnchorsAndCodeAreReadAsGitHubReadsThem) {
  EXPECT_EQ(slug("Marker stream files (CSV)"), "marker-stream-files-csv");
  EXPECT_EQ(slug("Robot profiles (YAML)"), "robot-profiles-yaml");
  EXPECT_EQ(prose("a `x](y)` b\n    c](d)\n```\ne](f)\n```\ng\n"), "a  b\ng\n");
}
