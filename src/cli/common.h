// What every subcommand shares: usage errors (exit code 2), flag-value checks with short messages,
// clip lookup and unique clip names, and the rule that no output of a run replaces one of its inputs.
#pragma once

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "chainshift/character.h"
#include "chainshift/error.h"

namespace chainshift::cli {

// A bad command line (a flag value that makes no sense): main() prints it and exits with code 2.
// Every other Error (a bad file, a failed job) exits with code 1.
class UsageError : public Error {
 public:
  using Error::Error;
};

// `s` in lower case (ASCII), for file extensions.
std::string lower(std::string s);

// Flag-value checks for CLI11's check(): a short message naming the value (CLI11 adds "--flag: ").
CLI::Validator number_at_least(double min, bool integer);
CLI::Validator one_of(const std::vector<std::string>& choices);
CLI::Validator axis_value();
CLI::Validator weights_value();

// --size WIDTHxHEIGHT (preview's cells, view's window): each side 32 to 2048 pixels, else a
// UsageError naming --size and showing `example`.
struct PixelSize {
  int width = 0, height = 0;
};
PixelSize parse_size(const std::string& text, const std::string& example);

// The index of `file`'s clip named `name`; an Error naming the file and listing its clips otherwise.
int find_clip_or_fail(const Character& character, const std::string& file, const std::string& name);

// A name as part of a file name: letters, digits and -._ kept, the rest '_' (never empty, "." or
// "..", so never a path of its own).
std::string file_safe(const std::string& name);

// `wanted`, or `wanted.1`, `wanted.2`, ... : the first not in `used`, which it is then added to.
std::string unique_clip_name(const std::string& wanted, std::set<std::string>& used);

// The files a run reads, by identity (device and inode, after resolving links), each with what it
// is ("the source", "--settings", ...). A .gltf input brings the buffer and image files it refers to.
class RunInputs {
 public:
  void add(const std::string& path, const std::string& what);
  // Throws Error when writing `output` would replace one of the inputs (compared by identity).
  void check_output(const std::string& output, const std::string& what) const;

 private:
  struct Input {
    std::filesystem::path path;
    std::string what;
  };
  std::vector<Input> inputs_;
};

// Every file write_gltf(target, ..., out) may write: OUT itself and, for a .gltf, the .bin files
// beside it and the copies of the target's image files.
std::vector<std::string> gltf_output_files(const std::string& out, const std::string& target_file);

}  // namespace chainshift::cli
