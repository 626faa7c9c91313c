// chainshift SUBCOMMAND ...: dispatch and exit codes.
//
// Exit codes: 0 success; 1 a bad input file or a failed job (a chainshift::Error); 2 a usage
// error (no or an unknown subcommand, an unknown flag, a missing or bad flag value). Every error
// line starts with "chainshift:" and names the flag or file.
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "chainshift/error.h"
#include "commands.h"
#include "common.h"

namespace {

constexpr int kFailed = 1;
constexpr int kUsage = 2;

std::string subcommand_list(const CLI::App& app) {
  std::string list;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    list += (list.empty() ? "" : ", ") + sub->get_name();
  return list;
}

const CLI::App* find_subcommand(const CLI::App& app, const std::string& name) {
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    if (sub->check_name(name)) return sub;
  return nullptr;
}

int usage_error(const std::string& message, const std::string& subcommand) {
  std::cerr << "chainshift: " << message << "\n"
            << "chainshift: run 'chainshift" << (subcommand.empty() ? "" : " " + subcommand) << " --help' for the "
            << (subcommand.empty() ? "subcommands" : "options") << "\n";
  return kUsage;
}

// CLI11's message for a parse error, in the user's terms.
std::string parse_error_message(const CLI::App& app, const CLI::App* sub, const CLI::ParseError& e) {
  if (dynamic_cast<const CLI::ExtrasError*>(&e)) {
    std::vector<std::string> extra = app.remaining(true);
    std::string message;
    for (const std::string& arg : extra) {
      message += message.empty() ? "" : "; ";
      message += (arg.size() > 1 && arg[0] == '-' ? "unknown flag '" : "unexpected argument '") + arg + "'";
    }
    if (!message.empty()) return message;
  }
  std::string what = e.what();
  if (sub == nullptr && dynamic_cast<const CLI::RequiredError*>(&e))
    return "a subcommand is required (one of " + subcommand_list(app) + ")";
  return what;
}

// One run allocates and frees tens of MB of frame arrays (sampling, the floor, forward kinematics,
// the output's buffer): glibc hands every block over 128 KiB back to the kernel when it is freed
// (munmap, heap trim) and the next one is faulted in again page by page, which was about a third of
// the main job's time (issue 13). Freed memory is kept for the next allocation instead, in one heap
// grown 64 MiB at a time whose pages are transparent huge pages where the kernel gives them on
// request (THP "madvise"): one fault per 2 MiB instead of per 4 KiB.
void keep_freed_memory() {
  constexpr int kMiB = 1 << 20;
  mallopt(M_MMAP_THRESHOLD, 32 * kMiB);  // glibc's largest; bigger blocks are still mapped on their own
  mallopt(M_TRIM_THRESHOLD, 1024 * kMiB);
  mallopt(M_TOP_PAD, 64 * kMiB);
  const auto before = reinterpret_cast<std::uintptr_t>(sbrk(0));
  void* volatile grow = malloc(kMiB);  // the heap grows by the block and the pad: one region to advise (volatile: kept)
  const auto after = reinterpret_cast<std::uintptr_t>(sbrk(0));
  free(grow);
  constexpr std::uintptr_t kHuge = 2 * kMiB;
  const std::uintptr_t from = (before + kHuge - 1) & ~(kHuge - 1), to = after & ~(kHuge - 1);
  if (before != static_cast<std::uintptr_t>(-1) && to > from + 2 * kHuge)
    madvise(reinterpret_cast<void*>(from), to - from, MADV_HUGEPAGE);  // a hint: refused or ignored, nothing changes
}

}  // namespace

int main(int argc, char** argv) {
  keep_freed_memory();
  CLI::App app{"chainshift: kinematic-chain motion retargeting"};
  app.require_subcommand(1);
  chainshift::cli::register_inspect(app);
  chainshift::cli::register_match(app);
  chainshift::cli::register_retarget(app);
  chainshift::cli::register_bake(app);
#ifdef CHAINSHIFT_WITH_RENDER
  chainshift::cli::register_preview(app);
#endif
#ifdef CHAINSHIFT_WITH_VIEW
  chainshift::cli::register_view(app);
#endif

  if (argc < 2) return usage_error("a subcommand is required (one of " + subcommand_list(app) + ")", "");
  const std::string first = argv[1];
  if (first != "-h" && first != "--help" && find_subcommand(app, first) == nullptr) {
    if (first.size() > 1 && first[0] == '-')
      return usage_error("unknown flag '" + first + "' (a subcommand comes first: " + subcommand_list(app) + ")", "");
    return usage_error("unknown subcommand '" + first + "' (subcommands: " + subcommand_list(app) + ")", "");
  }
  const CLI::App* sub = find_subcommand(app, first);
  const std::string sub_name = sub ? sub->get_name() : "";
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help: the help text on stdout, exit code 0
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a subcommand that already said why (bake: failed jobs)
  } catch (const CLI::ParseError& e) {
    return usage_error((sub ? sub_name + ": " : "") + parse_error_message(app, sub, e), sub_name);
  } catch (const chainshift::cli::UsageError& e) {
    return usage_error(e.what(), sub_name);
  } catch (const chainshift::Error& e) {
    std::cerr << "chainshift: error: " << e.what() << "\n";
    return kFailed;
  } catch (const std::exception& e) {
    std::cerr << "chainshift: error: " << e.what() << "\n";
    return kFailed;
  }
  return 0;
}
