// Logging: lines go to stderr, prefixed with the level; by default only rank 0 prints
// info lines (every rank prints warnings and errors, tagged with its rank).
// core never calls MPI: the parallel module tells the logger which rank this is.
#pragma once

#include <sstream>
#include <string>

namespace talus::log {

enum class Level { debug = 0, info = 1, warning = 2, error = 3, quiet = 4 };

/// Set by parallel::Environment at start-up. Not thread-safe; call before logging.
void set_rank(int rank, int size);
/// Minimum level that is printed (default info).
void set_level(Level level);
Level level();
int rank();

void write(Level level, const std::string& message);

inline void info(const std::string& m) {
  write(Level::info, m);
}
inline void warning(const std::string& m) {
  write(Level::warning, m);
}
inline void error(const std::string& m) {
  write(Level::error, m);
}
inline void debug(const std::string& m) {
  write(Level::debug, m);
}
/// A warning about a global event that every rank sees alike (e.g. a non-converged parallel
/// solve): counted on every rank, printed by rank 0 only.
void global_warning(const std::string& message);

/// Number of warnings written so far on this rank (tests use it).
long warning_count();

}  // namespace talus::log
