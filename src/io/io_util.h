// Helpers shared by the readers and writers: bounded file reads, limit errors, URI paths and
// confinement to a folder. Internal to src/io.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <new>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "chainshift/io.h"

namespace chainshift::io {

// The readers on bytes in memory (`name` stands for the file in messages); load_character
// dispatches to them.
Result<Character> read_gltf_bytes(std::string_view bytes, bool binary, const std::string& name, const LoadOptions& options,
                                  const UriResolver& resolver);
Result<Character> read_bvh_bytes(std::string_view bytes, const std::string& name, const LoadOptions& options);
Result<Character> read_fbx_bytes(std::string_view bytes, const std::string& name, const LoadOptions& options);

// Runs a reader's or writer's body and turns whatever it throws into the Result's Error, named after `file`.
template <class F>
auto guarded_result(const std::string& file, F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const Error& e) {
    return e;
  } catch (const std::bad_alloc&) {
    return Error(file + ": out of memory", ErrorCode::kLimit);
  } catch (const std::exception& e) {
    return Error(file + ": " + e.what());
  }
}

// The lowest node shared by every path (each path from a node up to its root, root last), looked
// for from `from_depth` below the root (0: the root may be it); -1 when they share none.
int lowest_common_ancestor(const std::vector<std::vector<int>>& paths, size_t from_depth = 0);

// Sizes every per-joint table of `s` for n joints (deforms and end_site to `deforms` and 0).
void resize_joint_tables(Skeleton& s, size_t n, std::uint8_t deforms = 0);

// "<file>: <what> is N, over the limit of M (LoadLimits::<name>)".
[[noreturn]] void fail_limit(const std::string& file, const std::string& what, uint64_t value, uint64_t limit,
                             const char* limit_name);

// The whole file, after checking that it is a regular file of at most max_bytes (its size is read
// first, so an oversized file is refused before any byte of it is read).
std::string read_file_limited(const std::string& path, uint64_t max_bytes);

// The same checks, then the whole file read into one buffer that is not zero-filled first (no
// std::string's memset) for a reader that parses it in place. Not mapped: a mapped input that
// another process truncates ends the process with SIGBUS. A file that shrinks while it is read
// gives fewer bytes (the parsers report it truncated); one that grows is read to its first size.
class FileBuffer {
 public:
  FileBuffer(const std::string& path, uint64_t max_bytes);
  ~FileBuffer();
  FileBuffer(const FileBuffer&) = delete;
  FileBuffer& operator=(const FileBuffer&) = delete;
  std::string_view bytes() const { return {data_.get(), size_}; }

 private:
  std::unique_ptr<char[]> data_;
  size_t size_ = 0;
};

// The same checks, then the file's bytes handed to `on_block` 1 MiB at a time through one buffer
// (nothing kept); `on_block` may throw to stop the read.
void read_file_blocks(const std::string& path, uint64_t max_bytes, const std::function<void(const char*, size_t)>& on_block);

// The bytes [offset, offset + n) of `path`; fewer when the file ends first.
std::string read_file_range(const std::string& path, uint64_t offset, size_t n);

// Writes `bytes` to `path` (created or truncated) and checks every step, the close included; on a
// failure the file is removed and false returned.
bool write_file_checked(const std::filesystem::path& path, std::string_view bytes);
// The same for a file made of `pieces` one after the other, written from where they are (no copy
// of them joined).
bool write_file_checked(const std::filesystem::path& path, const std::vector<std::string_view>& pieces);

// "%2e%2e/my%20skin.png" -> "../my skin.png" (a '%' not followed by two hex digits stays as it is).
std::string percent_decode(const std::string& text);

// True when `uri` starts with a scheme ("http:", "file:", "data:"): a letter, then letters, digits,
// '+', '-' or '.', then ':'.
bool has_uri_scheme(const std::string& uri);

// The folder's canonical path (symlinks and `..` resolved; weakly_canonical).
std::filesystem::path canonical_folder(const std::filesystem::path& folder);

// True when `path` (made absolute against nothing: pass an absolute path), with `..` and symlinks
// resolved, lies inside `canonical_root`, compared path component by path component.
bool resolves_inside(const std::filesystem::path& canonical_root, const std::filesystem::path& path);

}  // namespace chainshift::io
