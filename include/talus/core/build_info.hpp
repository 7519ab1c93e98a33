// Build information, stored in every output file and printed by `talus --version`.
#pragma once

namespace talus {
const char* version();
const char* git_hash();
const char* build_type();
const char* compiler();
bool have_petsc();
}  // namespace talus
