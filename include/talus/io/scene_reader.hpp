// Reading and validating TOML scene files (toml++).
// Every problem is collected (never only the first) with file, line and key, and thrown
// together as one InputError; nothing is written before validation has passed.
#pragma once

#include <string>
#include <vector>

#include "talus/io/scene_section.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::io {

/// Parses `path`, applies `overrides` ("dotted.key=value", TOML value syntax, e.g.
/// "solver.dt=1e-4", "output.file=\"a.h5\""), fills defaults, validates every key, type and
/// range, resolves data files relative to the scene's folder, and returns the resolved scene
/// (SceneSpec::resolved_text holds it as TOML). Throws InputError listing all problems.
/// `sections`: the protocols' sections the scene may have besides the reader's own, each read
/// by its parser (protocols::read_scene passes every registered one); any other top-level key
/// is reported as unknown.
scenes::SceneSpec read_scene(const std::string& path,
                             const std::vector<std::string>& overrides = {},
                             const std::vector<SceneSection>& sections = {});

/// Same, from a string (`name` stands for the file name in messages).
scenes::SceneSpec read_scene_string(const std::string& text, const std::string& name,
                                    const std::vector<std::string>& overrides = {},
                                    const std::vector<SceneSection>& sections = {});

}  // namespace talus::io
