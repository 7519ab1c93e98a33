// Build information, stored in every output file and printed by `talus --version`.
#pragma once

#include <string>

namespace talus {
const char* version();
const char* git_hash();
const char* build_type();
const char* compiler();
bool have_petsc();
/// "<version>+<git hash>": the build named in every output, summary and checkpoint.
inline std::string version_string() {
  return std::string(version()) + "+" + git_hash();
}
}  // namespace talus
