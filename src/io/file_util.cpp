#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <system_error>
#include <vector>

#include "chainshift/io.h"
#include "io_util.h"

namespace chainshift::io {

namespace fs = std::filesystem;

int lowest_common_ancestor(const std::vector<std::vector<int>>& paths, size_t from_depth) {
  int lca = -1;
  if (paths.empty()) return lca;
  const std::vector<int>& first = paths[0];
  for (size_t depth = from_depth; depth < first.size(); ++depth) {
    const int candidate = first[first.size() - 1 - depth];
    for (const auto& p : paths)
      if (p.size() <= depth || p[p.size() - 1 - depth] != candidate) return lca;
    lca = candidate;
  }
  return lca;
}

void resize_joint_tables(Skeleton& s, size_t n, std::uint8_t deforms) {
  s.names.resize(n);
  s.parents.resize(n);
  s.rest_local.resize(n);
  s.node_local.resize(n);
  s.bind_world.resize(n);
  s.offset.resize(n);
  s.deforms.assign(n, deforms);
  s.end_site.assign(n, 0);
}

LoadOptions& default_load_options() {
  static LoadOptions options;
  return options;
}

void fail_limit(const std::string& file, const std::string& what, uint64_t value, uint64_t limit, const char* limit_name) {
  throw Error(file + ": " + what + " is " + std::to_string(value) + ", over the limit of " + std::to_string(limit) +
                  " (LoadLimits::" + limit_name + ")",
              ErrorCode::kLimit);
}

namespace {

// Opens a regular file of at most max_bytes; returns its size.
uintmax_t open_limited(const std::string& path, uint64_t max_bytes, std::ifstream& in) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path + ": no such file", ErrorCode::kIo);
  if (!fs::is_regular_file(path, ec)) throw Error(path + ": not a regular file", ErrorCode::kIo);
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw Error(path + ": cannot read the file size: " + ec.message(), ErrorCode::kIo);
  if (size > max_bytes) fail_limit(path, "the file size in bytes", size, max_bytes, "max_file_bytes");
  in.open(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the file", ErrorCode::kIo);
  return size;
}

}  // namespace

std::string read_file_limited(const std::string& path, uint64_t max_bytes) {
  std::ifstream in;
  const uintmax_t size = open_limited(path, max_bytes, in);
  std::string bytes(static_cast<size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  bytes.resize(static_cast<size_t>(in.gcount()));  // a file that grew since its size was read is not read further
  if (in.bad()) throw Error(path + ": read error", ErrorCode::kIo);
  return bytes;
}

FileBuffer::FileBuffer(const std::string& path, uint64_t max_bytes) {
  std::ifstream probe;
  const uintmax_t size = open_limited(path, max_bytes, probe);  // the checks and messages of read_file_limited
  probe.close();
  if (size == 0) return;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(path + ": cannot open the file", ErrorCode::kIo);
  // Read into a buffer that is not zero-filled first. Never mapped: a mapped file that another
  // process truncates while it is parsed ends this one with SIGBUS (issue 15: never a crash); a read
  // sees the bytes the file held, and a file that shrinks reads shorter (the parsers' own checks then
  // report it truncated).
  data_.reset(new char[static_cast<size_t>(size)]);
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::read(fd, data_.get() + done, static_cast<size_t>(size) - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      ::close(fd);
      throw Error(path + ": read error: " + std::strerror(errno), ErrorCode::kIo);
    }
    if (n == 0) break;  // the file shrank since its size was read
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  size_ = done;
}

FileBuffer::~FileBuffer() = default;

void read_file_blocks(const std::string& path, uint64_t max_bytes, const std::function<void(const char*, size_t)>& on_block) {
  std::ifstream in;
  const uintmax_t size = open_limited(path, max_bytes, in);
  // No larger than the file and not zero-filled: a small file (most .gltf) costs no 1 MiB memset,
  // which was a third of the .gltf fuzz harness's time.
  const size_t block_size = static_cast<size_t>(std::clamp<uintmax_t>(size, 1, uintmax_t{1} << 20));
  const std::unique_ptr<char[]> block(new char[block_size]);
  for (uintmax_t done = 0; done < size && in;) {
    in.read(block.get(), static_cast<std::streamsize>(std::min<uintmax_t>(block_size, size - done)));
    const size_t n = static_cast<size_t>(in.gcount());
    if (n == 0) break;
    on_block(block.get(), n);
    done += n;
  }
  if (in.bad()) throw Error(path + ": read error", ErrorCode::kIo);
}

std::string read_file_range(const std::string& path, uint64_t offset, size_t n) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the file", ErrorCode::kIo);
  in.seekg(static_cast<std::streamoff>(offset));
  std::string bytes(n, '\0');
  if (in) in.read(bytes.data(), static_cast<std::streamsize>(n));
  bytes.resize(in ? n : static_cast<size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  return bytes;
}

namespace {
int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

std::string percent_decode(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%' && i + 2 < text.size() && hex_digit(text[i + 1]) >= 0 && hex_digit(text[i + 2]) >= 0) {
      out += static_cast<char>(hex_digit(text[i + 1]) * 16 + hex_digit(text[i + 2]));
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

bool has_uri_scheme(const std::string& uri) {
  if (uri.empty() || !std::isalpha(static_cast<unsigned char>(uri[0]))) return false;
  for (size_t i = 1; i < uri.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(uri[i]);
    if (c == ':') return true;
    if (!std::isalnum(c) && c != '+' && c != '-' && c != '.') return false;
  }
  return false;
}

fs::path canonical_folder(const fs::path& folder) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(folder, ec), ec);
  if (ec) p = fs::absolute(folder, ec).lexically_normal();
  return p;
}

bool resolves_inside(const fs::path& canonical_root, const fs::path& path) {
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(path, ec);
  if (ec) return false;
  auto p = resolved.begin();
  for (const fs::path& part : canonical_root) {
    if (part.empty()) continue;  // the empty last element of a root written with a trailing '/'
    if (p == resolved.end() || *p != part) return false;
    ++p;
  }
  return p != resolved.end() && !p->empty();  // strictly inside: the folder itself is no file in it
}

bool write_file_checked(const fs::path& path, std::string_view bytes) { return write_file_checked(path, std::vector{bytes}); }

bool write_file_checked(const fs::path& path, const std::vector<std::string_view>& pieces) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  for (const std::string_view piece : pieces)
    if (out) out.write(piece.data(), static_cast<std::streamsize>(piece.size()));
  if (out) out.close();
  if (out) return true;
  std::error_code ec;
  fs::remove(path, ec);
  return false;
}

Status write_file_atomically(const std::string& path, std::string_view bytes) {
  const fs::path target(path);
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return Error(path + ": output folder '" + folder.string() + "' does not exist", ErrorCode::kIo);
  std::random_device rd;
  const fs::path temp = folder / ("." + target.filename().string() + ".tmp" + std::to_string(rd()));
  {
    std::ofstream probe(temp, std::ios::binary | std::ios::trunc);
    if (!probe) return Error(path + ": cannot create a temporary file in '" + folder.string() + "'");
  }
  if (!write_file_checked(temp, bytes)) return Error(path + ": write failed (disk full?)", ErrorCode::kIo);
  fs::rename(temp, target, ec);
  if (ec) {
    const std::string reason = ec.message();
    fs::remove(temp, ec);
    return Error(path + ": cannot move the finished file into place: " + reason);
  }
  return ok_status();
}

}  // namespace chainshift::io
