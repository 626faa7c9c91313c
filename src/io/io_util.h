// Helpers shared by the readers and writers: bounded file reads, limit errors, URI paths and
// confinement to a folder. Internal to src/io.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace chainshift::io {

// "<file>: <what> is N, over the limit of M (LoadLimits::<name>)".
[[noreturn]] void fail_limit(const std::string& file, const std::string& what, uint64_t value, uint64_t limit,
                             const char* limit_name);

// The whole file, after checking that it is a regular file of at most max_bytes (its size is read
// first, so an oversized file is refused before any byte of it is read).
std::string read_file_limited(const std::string& path, uint64_t max_bytes);

// The same checks, then the file's bytes handed to `on_block` 1 MiB at a time through one buffer
// (nothing kept); `on_block` may throw to stop the read.
void read_file_blocks(const std::string& path, uint64_t max_bytes, const std::function<void(const char*, size_t)>& on_block);

// The bytes [offset, offset + n) of `path`; fewer when the file ends first.
std::string read_file_range(const std::string& path, uint64_t offset, size_t n);

// Writes `bytes` to `path` (created or truncated) and checks every step, the close included; on a
// failure the file is removed and false returned.
bool write_file_checked(const std::filesystem::path& path, std::string_view bytes);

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
