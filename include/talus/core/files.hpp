// Files that appear whole or not at all: written under <path>.tmp, then renamed onto <path>
// (the same folder, so an atomic replace on POSIX). Every self-contained output of talus ends
// through move_into_place (HDF5 files, run outputs included, through h5::commit_temporary; JSON
// summaries and CSV traces through write_text_atomically), so a run stopped half-way never
// leaves a half-written file under the final name.
#pragma once

#include <string>

namespace talus::core {

/// The temporary name a file is written under before move_into_place: `path` + ".tmp".
std::string temporary_path(const std::string& path);

/// Creates the folder `path` will be written to, if it has one and it is missing. Throws
/// RuntimeError naming the folder when it cannot.
void create_parent_folder(const std::string& path);

/// Renames the finished file `tmp` onto `path`, replacing it. On failure removes `tmp` and
/// throws RuntimeError naming both paths and the reason.
void move_into_place(const std::string& tmp, const std::string& path);

/// Writes `text` to `path` through temporary_path(path) and move_into_place, creating the
/// folder. Throws RuntimeError (nothing is left under either name).
void write_text_atomically(const std::string& path, const std::string& text);

}  // namespace talus::core
