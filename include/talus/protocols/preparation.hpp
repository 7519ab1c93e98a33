// The preparation of a prepared sample (`talus prepare` with [sample]; docs/model.md "Sample
// preparation"; keys in docs/input.md): geometric deposition of the [sample] disks between two
// lateral walls (prep/deposition.hpp), a top wall fixed at the top of the deposit, then a
// relaxation with frictionless, cohesionless contacts under a force p H on the right wall
// until static (rms disk speed and wall speed below static_velocity * sqrt(p / rho) for
// static_steps consecutive steps); then the membrane chains along both lateral walls are
// selected (prep/membrane.hpp), and the sample is written (prep/sample_file.hpp) with its
// packing fraction and coordination number. A periodic [sample] (the simple shear test) has a
// floor and a top wall pushed down instead, and no membranes. The tests load it with
// protocols/prepared_sample.hpp.
//
// [sample] is a registered preparation section (protocols/registry.cpp): read and resolved
// here, found by the tests with sample_spec().
#pragma once

#include <memory>
#include <string>

#include "talus/io/scene_section.hpp"
#include "talus/protocols/protocol.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// How the prepared sample of a test is made (`talus prepare`) and where it is kept:
/// geometric deposition in a box of the given width, relaxation of frictionless disks under
/// a force on the right wall until static, selection of the membrane chains.
struct SampleSpec {
  bool enabled = false;
  std::string file;  ///< prepared sample (HDF5), relative to the working folder
  std::string material, wall_material;
  std::int64_t count = 0;
  Real d_min = 0, d_max = 0;  ///< m
  std::string distribution = "uniform_volume";
  Real width = 0;  ///< m: deposition between x = 0 and x = width, floor at y = 0
  /// Periodic along x over [0, width] (the simple shear test): no lateral walls, the top wall
  /// is pushed down during the relaxation; else walls at x = 0 and width, the right one pushed.
  bool periodic = false;
  std::uint64_t seed = 1;
  Real membrane_gap = 0.02;  ///< neighbours of the membrane chains: gap < this * (r_i + r_j)
  // Relaxation ([sample.relaxation]).
  Real relax_pressure = 1e6;  ///< N/m^2 (N/m in 2D): the right wall is pushed by p H
  Real relax_wall_mass = 0;   ///< kg/m; 0: the mass of one column of disks along the wall
  Real relax_dt = 0;          ///< s; 0: solver.dt
  std::int64_t relax_max_steps = 200000;
  std::int64_t relax_min_steps = 200;
  Real relax_damping = 0.02;       ///< fraction of every velocity removed before each step
  Real static_velocity = 1e-4;     ///< static: rms disk speed and wall speed < this sqrt(p/rho)
  std::int64_t static_steps = 50;  ///< ... over this many consecutive steps
  int line = 0;
};

/// The scene's [sample], as its reader resolved it.
struct SampleSection final : scenes::ProtocolSection {
  SampleSpec sample;
  /// "[sample]\nfile = ...", then sample_section_toml without its header.
  std::string resolved_toml() const override;
};

/// Reads and validates [sample] (every problem into the scene's InputError): its keys, its
/// materials and their [[laws]], and the scene around it (no other disks or walls, no gravity).
std::shared_ptr<scenes::ProtocolSection> read_sample_section(io::SectionReader& r,
                                                             const scenes::SceneSpec& scene);

/// The scene's [sample], or a disabled one (enabled == false) when it has none.
const SampleSpec& sample_spec(const scenes::SceneSpec& scene);

/// The [sample] section as TOML without its `file` key: what a prepared sample was made
/// from, stored in the sample file and compared when a test loads it.
std::string sample_section_toml(const SampleSpec& sample);

/// The file `talus prepare` of a scene with [sample] writes (sample.file).
std::string sample_product(const scenes::SceneSpec& scene);

/// `talus prepare`: deposition and relaxation of the scene's [sample]; writes the sample file
/// at the end. Every rank deposits the same sample (deterministic) and keeps its share of the
/// disks.
ProtocolRun make_preparation(const scenes::SceneSpec& spec, int rank, int n_ranks);

}  // namespace talus::protocols
