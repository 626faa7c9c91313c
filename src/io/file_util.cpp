#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <system_error>

#include "chainshift/io.h"

namespace chainshift::io {

namespace fs = std::filesystem;

Status write_file_atomically(const std::string& path, std::string_view bytes) {
  const fs::path target(path);
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return Error(path + ": output folder '" + folder.string() + "' does not exist");
  std::random_device rd;
  const fs::path temp = folder / ("." + target.filename().string() + ".tmp" + std::to_string(rd()));
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) return Error(path + ": cannot create a temporary file in '" + folder.string() + "'");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      out.close();
      fs::remove(temp, ec);
      return Error(path + ": write failed (disk full?)");
    }
  }
  fs::rename(temp, target, ec);
  if (ec) {
    const std::string reason = ec.message();
    fs::remove(temp, ec);
    return Error(path + ": cannot move the finished file into place: " + reason);
  }
  return ok_status();
}

}  // namespace chainshift::io
