// The README is true to the command: every long flag of every subcommand's --help appears in its
// "## Commands" section, and that section shows no flag that no subcommand has. CHAINSHIFT_README is
// the source tree's README.md (set by CMake).
#include <gtest/gtest.h>

#include <cctype>
#include <regex>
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

std::set<std::string> long_flags(const std::string& text) {
  std::set<std::string> flags;
  static const std::regex flag("--[A-Za-z0-9][A-Za-z0-9-]*");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), flag); it != std::sregex_iterator(); ++it) {
    const size_t at = static_cast<size_t>(it->position());
    if (at > 0 && (std::isalnum(static_cast<unsigned char>(text[at - 1])) || text[at - 1] == '-')) continue;
    flags.insert(it->str());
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
  EXPECT_EQ(subs, (std::vector<std::string>{"inspect", "match", "retarget", "bake"}));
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
