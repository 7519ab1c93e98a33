// Helpers shared by the protocols (src/protocols only): scene look-ups and the small text
// files (summary JSON) a protocol writes.
#pragma once

#include <string>

#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols::detail {

/// "<version>+<git hash>" of this talus.
std::string version_string();
/// The [[laws]] entry of the pair (a, b) in either order, or nullptr.
const scenes::PairLawSpec* find_law(const scenes::SceneSpec& spec, const std::string& a,
                                    const std::string& b);
/// A JSON number (null when not finite).
std::string json_number(double v);
/// A JSON string literal (quotes, backslashes and control characters escaped).
std::string json_string(const std::string& s);
/// Writes `text` to `path` through "<path>.tmp"; returns "" or an error message.
std::string write_text_file(const std::string& path, const std::string& text);

}  // namespace talus::protocols::detail
