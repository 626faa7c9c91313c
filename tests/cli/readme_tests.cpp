// The README is true to the command: every long flag of every subcommand's --help appears in its
// "## Commands" section, and that section shows no flag that no subcommand has. CHAINSHIFT_README is
// the source tree's README.md (set by CMake).
#include <gtest/gtest.h>

#include <cctype>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "run_chainshift.h"

namespace chainshift {
namespace {

using testing::lines_of;
using testing::read_all;
using testing::run_chainshift;
using testing::RunResult;

// Every "--name" (a letter or digit, then letters, digits and '-') not inside a longer word.
// Scanned by hand: std::regex trips GCC 12's -Wmaybe-uninitialized under the sanitizers.
std::set<std::string> long_flags(const std::string& text) {
  std::set<std::string> flags;
  auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '-'; };
  for (size_t at = text.find("--"); at != std::string::npos; at = text.find("--", at + 2)) {
    if (at > 0 && word(text[at - 1])) continue;
    size_t end = at + 2;
    if (end >= text.size() || !std::isalnum(static_cast<unsigned char>(text[end]))) continue;
    while (end < text.size() && word(text[end])) ++end;
    flags.insert(text.substr(at, end - at));
    at = end - 2;
  }
  return flags;
}

std::vector<std::string> subcommands() {
  const RunResult r = run_chainshift({"--help"});
  EXPECT_TRUE(r.succeeded()) << r.describe();
  std::vector<std::string> names;
  bool in_list = false;
  for (const std::string& l : lines_of(r.out)) {
    if (l.rfind("Subcommands:", 0) == 0) {
      in_list = true;
    } else if (in_list && l.size() > 2 && l.compare(0, 2, "  ") == 0 && l[2] != ' ') {  // not a continuation
      std::istringstream in(l);
      std::string name;
      in >> name;
      names.push_back(name);
    } else if (in_list && !l.empty() && l[0] != ' ') {
      in_list = false;
    }
  }
  return names;
}

TEST(CliReadme, CommandsSectionListsEveryFlagOfEveryHelp) {
  const std::string readme = read_all(CHAINSHIFT_README);
  const size_t start = readme.find("\n## Commands");
  ASSERT_NE(start, std::string::npos) << "README.md has no '## Commands' section";
  const size_t end = readme.find("\n## ", start + 1);
  const std::string section = readme.substr(start, end == std::string::npos ? std::string::npos : end - start);
  const std::set<std::string> in_readme = long_flags(section);

  const std::vector<std::string> subs = subcommands();
#if defined(CHAINSHIFT_WITH_VIEW)
  EXPECT_EQ(subs, (std::vector<std::string>{"inspect", "match", "retarget", "bake", "preview", "view"}));
#elif defined(CHAINSHIFT_WITH_RENDER)
  EXPECT_EQ(subs, (std::vector<std::string>{"inspect", "match", "retarget", "bake", "preview"}));
#else
  EXPECT_EQ(subs, (std::vector<std::string>{"inspect", "match", "retarget", "bake"}));
#endif
  std::set<std::string> in_help;
  for (const std::string& sub : subs) {
    const RunResult r = run_chainshift({sub, "--help"});
    ASSERT_TRUE(r.succeeded()) << r.describe();
    EXPECT_NE(section.find("chainshift " + sub), std::string::npos) << "README's Commands do not show `chainshift " << sub << "`";
    for (const std::string& f : long_flags(r.out)) {
      in_help.insert(f);
      EXPECT_TRUE(in_readme.count(f)) << "`chainshift " << sub << " --help` lists " << f << ", README's Commands section does not";
    }
  }
  EXPECT_GT(in_help.size(), 20u);
  // And no flag in the README that no subcommand has (a misnamed or removed flag).
  for (const std::string& f : in_readme) EXPECT_TRUE(in_help.count(f)) << "README's Commands section shows " << f << ", no --help has it";
}

}  // namespace
}  // namespace chainshift
