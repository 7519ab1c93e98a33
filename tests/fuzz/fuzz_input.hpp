// What every fuzz target shares (tests/fuzz, docs/development.md "Fuzzing"): the input as a
// string, a scratch file for the readers that take a path, and the one rule of the targets: a
// reader either returns or throws talus::InputError (a clean input error); any other exception
// escapes the target, and libFuzzer reports it as a crash, as it does a sanitizer report.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

namespace talus::fuzz {

inline std::string text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// A file of this process (one per target and process, overwritten by each input) holding
/// `contents`; its path.
inline std::string scratch_file(const std::string& name, const std::string& contents) {
  const char* dir = std::getenv("TMPDIR");
  const std::string path = std::string(dir && *dir ? dir : "/tmp") + "/talus_fuzz_" +
                           std::to_string(::getpid()) + "_" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << contents;
  return path;
}

}  // namespace talus::fuzz
