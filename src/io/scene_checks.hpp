// Private to src/io: geometric checks of a scene (overlaps, walls, periodic range) and the
// TOML emitter of a resolved scene. Used by scene_reader.cpp only.
#pragma once

#include <string>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::io::detail {

/// A disk known before the run (explicit or read from a disk file), with where it came from.
struct DiskRef {
  Vec2 position = Vec2::Zero();
  Real radius = 0.0;
  std::string file;  ///< scene file or disk file
  int line = 0;
  std::string key;         ///< e.g. "disks.3" or "disk_file.0"
  Real max_overlap = 0.0;  ///< accepted overlap, fraction of the smaller radius (disk files)
};

/// At most this many diagnostics of one kind are listed; the rest are counted in one line.
inline constexpr int kMaxListed = 20;

/// Relative tolerance of the overlap checks: an interpenetration smaller than
/// kOverlapTolerance * (r_i + r_j) (or * r for a wall) is accepted (rounding in written files,
/// the residual interpenetration of a previous run).
inline constexpr Real kOverlapTolerance = 1e-4;

/// Checks the disks against each other (cell list, O(n)), against the walls, the walls'
/// bounding box and the periodic range; checks generator boxes against walls and periodic
/// range. Appends every problem to `out`.
void check_geometry(const scenes::SceneSpec& spec, const std::vector<DiskRef>& disks,
                    std::vector<Diagnostic>& out);

/// The resolved scene as TOML text (every key written, defaults included, floats written in
/// their shortest round-trip form).
std::string emit_scene_toml(const scenes::SceneSpec& spec);

/// Shortest decimal text of `v` that reads back to the same double.
std::string format_real(Real v);

}  // namespace talus::io::detail
