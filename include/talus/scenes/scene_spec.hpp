// SceneSpec: a scene as the user described it, fully resolved (defaults filled in),
// independent of the file format it came from. io::read_scene fills it from TOML;
// scenes::build_simulation turns it into bodies, walls and solver settings.
// Units: SI, 2D (lengths m, forces per unit thickness N/m, "density" kg/m^2).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "talus/core/types.hpp"
#include "talus/laws/registry.hpp"

namespace talus::scenes {

/// A material: a name that pair laws refer to, and a surface density.
struct MaterialSpec {
  std::string name;
  Real density = 2600.0;  ///< kg/m^2 (disk mass m = density * pi r^2)
};

/// The contact law between two materials (order does not matter): the parameters of the law
/// parts (laws/registry.hpp; keys, units and defaults in the parts' headers).
struct PairLawSpec : laws::PairLawParams {
  std::string material_a, material_b;
  int line = 0;  ///< source line, for messages
};

/// One disk given explicitly.
struct DiskSpec {
  Vec2 position = Vec2::Zero();  ///< m
  Real radius = 0.0;             ///< m
  Real angle = 0.0;              ///< rad
  Vec2 velocity = Vec2::Zero();  ///< m/s
  Real omega = 0.0;              ///< rad/s
  std::string material;
  int line = 0;
};

/// Disks generated in a box from a seed (random sequential addition, no overlap).
struct DiskGeneratorSpec {
  Real x_min = 0, x_max = 0, y_min = 0, y_max = 0;  ///< box (m)
  std::int64_t count = 0;
  Real d_min = 0, d_max = 0;  ///< diameter range (m)
  /// "uniform_volume": diameters uniform by volume fraction (thesis); "uniform": uniform in d.
  std::string distribution = "uniform_volume";
  std::string material;
  std::uint64_t seed = 1;
  int max_attempts = 1000;  ///< per disk, before giving up with an error
  int line = 0;
};

/// Disks read from a text file: one disk per line "x y radius [material]"; '#' comments.
struct DiskFileSpec {
  std::string path;      ///< resolved relative to the scene file's folder
  std::string material;  ///< default material when the line has none
  /// Largest overlap accepted between two disks of the file (or one and a wall), as a
  /// fraction of the smaller radius: a settled sample from a run has small overlaps.
  Real max_overlap = 0.0;
  int line = 0;
};

/// How one axis of a wall moves.
struct AxisDriveSpec {
  enum class Kind { fixed, velocity, force, pressure };
  Kind kind = Kind::fixed;
  /// velocity: m/s; force: N/m; pressure: N/m^2 (force = value * wall length * normal component)
  Real value = 0.0;
  Real ramp_time = 0.0;  ///< s: value grows linearly from 0 over [0, ramp_time] (0: no ramp)
};

/// A wall: an infinite line, a segment or a polyline, moving as one rigid body (translation).
struct WallSpec {
  enum class Shape { line, segment, polyline };
  std::string name;
  Shape shape = Shape::segment;
  /// line: a point on it; segment: the two ends; polyline: the vertices in order (m).
  std::vector<Vec2> points;
  /// line only: the unit normal pointing to the side where the disks are.
  Vec2 normal = Vec2(0, 1);
  std::string material;
  AxisDriveSpec drive_x, drive_y;
  Real mass = 0.0;  ///< kg/m; required (> 0) when an axis is force- or pressure-driven
  int line = 0;
};

/// An external force applied to a set of disks, for the whole run (N/m, N).
struct DiskLoadSpec {
  std::int64_t first = 0,
               last = 0;      ///< range of disk ids (inclusive), in the order disks are created
  Vec2 force = Vec2::Zero();  ///< N/m
  Real torque = 0.0;          ///< N (N m/m)
  int line = 0;
};

/// Periodicity along x: a disk at x touches disks near x + (x_max - x_min).
struct PeriodicSpec {
  bool enabled = false;
  Real x_min = 0, x_max = 0;
};

/// Settings of the time stepping and the NLGS solver. Defaults are documented in docs/input.md.
struct SolverSpec {
  Real dt = 1e-4;                      ///< s
  Real theta = 0.5;                    ///< theta of the Moreau-Jean scheme, in [0.5, 1]
  std::int64_t steps = 0;              ///< number of steps (0: use duration)
  Real duration = 0.0;                 ///< s (used when steps == 0)
  std::string method = "nlgs";         ///< solver/methods.hpp: "nlgs" (default) or "apgd"
  Real tolerance = 1e-4;               ///< stopping tolerance of the chosen criterion
  std::string criterion = "residual";  ///< "residual" (default), "sum_n" (thesis), "quad", "lmgc90"
  Real residual_guard = 1e-3;          ///< sum_n, quad: also need residual <= guard (0: off)
  int max_sweeps = 10000;              ///< iteration cap per step (a warning when reached)
  int min_sweeps = 1;                  ///< never stop before this many sweeps
  int check_every = 1;                 ///< check convergence every k sweeps
  std::string order = "fixed";         ///< "fixed" or "shuffled" (seeded, reshuffled each step)
  std::uint64_t seed = 12345;          ///< seed of the shuffled order
  Real relaxation = 1.0;               ///< omega in (0, 2): r <- (1-omega) r_old + omega r_local
  Real alert_distance = -1.0;          ///< m; < 0: default 0.1 * smallest disk radius
  std::string kernel = "auto";         ///< "auto" (specialised to the scene's features) or "full"
  std::string lost_disks = "stop";     ///< "stop": a disk leaving the scene's region stops the run
  /// m: the detection keeps the pairs within alert + skin and reuses them while no disk has
  /// moved far enough to matter (serial runs; the pairs are the same); < 0: the alert
  /// distance; 0: a new detection every step.
  Real detection_skin = -1.0;
  /// Steps between two reorderings of the disks along a Z-order curve (locality of the sweeps
  /// at large sizes); 0: never; -1: every 1000 steps when the run has at least 50 000 disks.
  std::int64_t reorder_every = -1;
};

/// Domain decomposition settings of a parallel run (ignored on one rank).
struct ParallelSpec {
  Real imbalance_threshold = 1.2;  ///< repartition when max/mean load exceeds this (>= 1)
  std::int64_t check_every = 50;   ///< steps between load-imbalance checks (>= 1)
};

/// When cement bonds are created (once).
struct BondCreationSpec {
  bool enabled = false;
  std::int64_t at_step = 0;  ///< step index at which bonds are created (0: before the first step)
};

/// What is written, and how often.
struct OutputSpec {
  std::string file = "talus.h5";  ///< HDF5 file name inside the output folder
  std::int64_t frame_every =
      100;  ///< steps between frames (positions, velocities); 0: first/last only
  std::int64_t contacts_every = 0;  ///< steps between contact snapshots; 0: with every frame
  /// Seconds over which a contact snapshot also averages each contact's force (the steps
  /// up to the snapshot; round(contacts_average / dt) of them, at most the steps between
  /// two snapshots); 0 or one step: the snapshot's step only.
  Real contacts_average = 0;
  std::int64_t observables_every = 1;  ///< steps between observable rows
  Real progress_seconds = 10.0;        ///< wall-clock seconds between progress lines (rank 0)
};

/// A scene section that its protocol reads, validates and resolves itself ([biaxial], [shear]:
/// the protocol's files; protocols/registry.hpp lists them). The scene holds it without
/// knowing its type; the protocol finds its own with SceneSpec::find_section.
struct ProtocolSection {
  virtual ~ProtocolSection() = default;
  /// The section as resolved TOML ("[name]\nkey = value\n..."), for SceneSpec::resolved_text.
  virtual std::string resolved_toml() const = 0;
  std::string name;  ///< its top-level key ("biaxial")
  int line = 0;      ///< line of its header, for messages
};

/// The whole scene.
struct SceneSpec {
  std::string title;
  std::string source_file;    ///< path of the scene file, for messages
  std::string resolved_text;  ///< the resolved scene (TOML text), stored in the output file
  std::vector<MaterialSpec> materials;
  std::vector<PairLawSpec> pair_laws;
  std::vector<DiskSpec> disks;
  std::vector<DiskGeneratorSpec> disk_generators;
  std::vector<DiskFileSpec> disk_files;
  /// The disks read from the disk files, in file order (filled by the scene reader, which
  /// parses and checks every line once).
  std::vector<DiskSpec> file_disks;
  std::vector<WallSpec> walls;
  std::vector<DiskLoadSpec> loads;
  PeriodicSpec periodic;
  Vec2 gravity = Vec2::Zero();  ///< m/s^2
  SolverSpec solver;
  BondCreationSpec bonds;
  ParallelSpec parallel;
  OutputSpec output;
  /// The protocols' own sections, as their protocols resolved them (at most one test).
  std::vector<std::shared_ptr<const ProtocolSection>> protocol_sections;

  /// The protocol section of type T, or nullptr.
  template <class T>
  const T* find_section() const {
    for (const auto& p : protocol_sections)
      if (const auto* t = dynamic_cast<const T*>(p.get())) return t;
    return nullptr;
  }
  /// The protocol section of type T, or a default-constructed T (its documented defaults,
  /// `enabled` false) when the scene has none.
  template <class T>
  const T& section_or_default() const {
    static const T none;
    const T* t = find_section<T>();
    return t ? *t : none;
  }
};

}  // namespace talus::scenes
