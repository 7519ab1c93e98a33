// Errors of talus. Two kinds, as in LAMMPS and MFEM:
//  - InputError: a problem with what the user gave (scene file, options, data files).
//    Carries every problem found, each naming file, line and key. Exit status 2.
//  - RuntimeError: the run itself failed (NaN, solver breakdown, I/O failure). Exit status 1.
// TALUS_REQUIRE is always on; TALUS_ASSERT only in debug builds.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace talus {

/// One problem in the user's input: where it is and what is wrong.
struct Diagnostic {
  std::string file;     ///< file name as given by the user ("" if not from a file)
  int line = 0;         ///< 1-based line, 0 when unknown
  std::string key;      ///< dotted key path, e.g. "solver.dt"
  std::string message;  ///< what is wrong and what is expected
  /// "file:line: key: message", leaving out empty parts.
  std::string format() const;
};

/// Bad input; holds every diagnostic found (never just the first).
class InputError : public std::runtime_error {
 public:
  explicit InputError(std::vector<Diagnostic> diagnostics);
  explicit InputError(const std::string& message);
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }

 private:
  std::vector<Diagnostic> diagnostics_;
};

/// A failure during a run that valid input does not explain.
class RuntimeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {
[[noreturn]] void require_failed(const char* condition, const std::string& message,
                                 const char* file, int line);
}  // namespace detail

}  // namespace talus

/// Always-on check: throws talus::RuntimeError naming the condition and the source location.
#define TALUS_REQUIRE(condition, message)                                                       \
  do {                                                                                          \
    if (!(condition)) {                                                                         \
      std::ostringstream talus_require_os_;                                                     \
      talus_require_os_ << message;                                                             \
      ::talus::detail::require_failed(#condition, talus_require_os_.str(), __FILE__, __LINE__); \
    }                                                                                           \
  } while (false)

#ifdef NDEBUG
#define TALUS_ASSERT(condition, message) \
  do {                                   \
  } while (false)
#else
#define TALUS_ASSERT(condition, message) TALUS_REQUIRE(condition, message)
#endif
