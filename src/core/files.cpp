#include "talus/core/files.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "talus/core/error.hpp"

namespace talus::core {

namespace fs = std::filesystem;

std::string temporary_path(const std::string& path) {
  return path + ".tmp";
}

void create_parent_folder(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw RuntimeError("cannot create the folder of " + path + ": " + ec.message());
}

void move_into_place(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw RuntimeError("cannot rename " + tmp + " to " + path + ": " + ec.message());
  }
}

void write_text_atomically(const std::string& path, const std::string& text) {
  create_parent_folder(path);
  const std::string tmp = temporary_path(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw RuntimeError("cannot write " + tmp);
    out << text;
    if (!out.flush()) {
      out.close();
      std::remove(tmp.c_str());
      throw RuntimeError("cannot write " + tmp);
    }
  }
  move_into_place(tmp, path);
}

}  // namespace talus::core
