#include "talus/core/error.hpp"

namespace talus {

std::string Diagnostic::format() const {
  std::ostringstream os;
  if (!file.empty()) {
    os << file;
    if (line > 0) os << ':' << line;
    os << ": ";
  }
  if (!key.empty()) os << key << ": ";
  os << message;
  return os.str();
}

namespace {
std::string join(const std::vector<Diagnostic>& diagnostics) {
  std::ostringstream os;
  for (std::size_t k = 0; k < diagnostics.size(); ++k) {
    if (k) os << '\n';
    os << diagnostics[k].format();
  }
  return os.str();
}
}  // namespace

InputError::InputError(std::vector<Diagnostic> diagnostics)
    : std::runtime_error(join(diagnostics)), diagnostics_(std::move(diagnostics)) {}

InputError::InputError(const std::string& message)
    : std::runtime_error(message), diagnostics_{Diagnostic{"", 0, "", message}} {}

namespace detail {
void require_failed(const char* condition, const std::string& message, const char* file, int line) {
  std::ostringstream os;
  os << message << " [check `" << condition << "` failed at " << file << ':' << line << ']';
  throw RuntimeError(os.str());
}
}  // namespace detail

}  // namespace talus
