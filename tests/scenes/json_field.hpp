// Numbers from the summary JSON files in the end-to-end tests, without std::regex (GCC 12's
// std::regex trips -Wmaybe-uninitialized in the sanitizer build).
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>

namespace talus_test {

/// The number after `"key": ` in `json`, searching from the first occurrence of `after` (""
/// : from the start); NaN when either is missing or no number follows.
inline double json_number(const std::string& json, const std::string& key,
                          const std::string& after = "") {
  const std::size_t from = after.empty() ? 0 : json.find(after);
  if (from == std::string::npos) return NAN;
  const std::string tag = "\"" + key + "\": ";
  const std::size_t at = json.find(tag, from);
  if (at == std::string::npos) return NAN;
  const char* begin = json.c_str() + at + tag.size();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  return end == begin ? NAN : v;
}

}  // namespace talus_test
