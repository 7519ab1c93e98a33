// Prepared slopes: the landslide's slope at the end of its preparation (deposition into the
// layers of a cross-section, settling under gravity, cement bonds), saved as a small HDF5 file
// so that one prepared slope serves every trigger run, as a prepared sample serves the tests
// of a study. Layout in docs/output.md ("Prepared slope files").
//
// Written by one rank (serial HDF5 calls on rank 0 only), as "<path>.tmp" renamed into place,
// so a failed preparation never leaves a half-written slope. Read by every rank.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "talus/core/types.hpp"

namespace talus::prep {

/// A wall line of the slope (from the cross-section's SR, BF, SS and boundary lines).
struct SlopeWall {
  std::string name;          ///< the line's name in the cross-section ("SR")
  std::string role;          ///< its role ("rupture_surface", "boundary", ...)
  std::string material;      ///< the wall material of its laws
  std::vector<Vec2> points;  ///< m, the polyline's vertices
};

struct PreparedSlope {
  std::vector<Vec2> position;       ///< m, disk centres, row = global id
  std::vector<Real> radius;         ///< m
  std::vector<std::int64_t> layer;  ///< index into layer_names of each disk's layer
  std::vector<std::string> layer_names, layer_materials;  ///< per layer
  std::vector<Real> layer_density;                        ///< kg/m^2, per layer
  std::vector<SlopeWall> walls;
  Vec2 gravity = Vec2::Zero();     ///< m/s^2, the settling's
  std::string cross_section;       ///< the cross-section file as the scene names it
  std::string cross_section_text;  ///< its GeoJSON text
  // What the preparation measured.
  Real packing_fraction = 0;              ///< disk area / layers' area at rest
  Real coordination = 0;                  ///< Z: force-carrying contacts (disks and walls) per disk
  Real coordination_nonrattler = 0;       ///< Z over disks with >= 2 force-carrying contacts
  std::vector<std::int64_t> layer_disks;  ///< disks per layer
  std::vector<std::int64_t> layer_bonds;  ///< bonds between two disks of a layer, per layer
  std::int64_t interlayer_bonds = 0;      ///< bonds between disks of two layers (0 by the laws)
  std::int64_t interlayer_contacts = 0;   ///< touching disk pairs of two layers
  std::int64_t wall_bonds = 0;            ///< bonds of disks with the wall lines
  std::int64_t settling_steps = 0;
  Real settling_time = 0;       ///< s
  Real deposition_seconds = 0;  ///< wall-clock time of the geometric deposition (s)
  std::string preparation;      ///< the resolved [slope] section (TOML) that made it
  std::string talus_version;    ///< version+hash of the talus that made it
};

/// Writes the slope to `path` (through "<path>.tmp"). Serial: call on one rank only.
/// Throws RuntimeError on an I/O failure (the temporary file is removed).
void write_slope(const std::string& path, const PreparedSlope& slope);

/// Reads a slope. Throws InputError naming the file when it is missing, not HDF5, or not a
/// talus prepared slope (or a dataset is missing or inconsistent).
PreparedSlope read_slope(const std::string& path);

}  // namespace talus::prep
