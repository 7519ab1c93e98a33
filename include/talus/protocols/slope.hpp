// The preparation of a landslide's slope (thesis chapter 5, §5.2–5.3.3; `talus prepare` with
// [slope]; keys in docs/input.md, the procedure in docs/model.md "Slope preparation"):
//
// 1. the cross-section (geology/cross_section.hpp) gives the layers, whose union is the
//    domain, and the wall lines (SR, BF, SS, boundaries), each with its wall material;
// 2. polydisperse disks (d in [d_min, d_max], as in chapters 3–4) are deposited geometrically
//    into the layers' union until it is full, each at its lowest position reachable by a fall
//    along -y (prep/deposition.hpp, polygon box: its lower boundary is the floor, its upper
//    boundary a lid); a disk takes the material of the layer holding its centre;
// 3. the deposit settles under the scene's gravity between the wall lines (the lid is gone)
//    with the scene's laws without any adhesion (no cement yet), the disk–wall friction
//    optionally replaced (settling.wall_friction), until static: the mass-weighted rms disk
//    speed below static_velocity * sqrt(|g| <d>) for static_steps consecutive steps;
// 4. the scene's laws are put in place and the cement bonds created (every pair whose law has
//    a bond strength and whose gap is below delta_cre l: within a layer and with the lines;
//    none between layers when their laws have none);
// 5. the cemented slope is held for hold_steps steps with the scene's laws: it is reported
//    stable when 99 % of the disks moved less than hold_displacement <d> and the rms speed is
//    below the static limit at the end (a warning otherwise: such a slope fails by itself,
//    before any trigger);
// 6. the slope is written (prep/slope_file.hpp) with its packing fraction (in the bulk: points
//    farther than d_max from the domain's outline), coordination, disks and bonds per layer,
//    the bonds between layers and with the walls, the balance of the wall reactions against
//    the weight, and the hold's largest displacement. The positions are those at the bonds'
//    creation, so that a run on the slope creates the same bonds again.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "talus/io/scene_section.hpp"
#include "talus/protocols/protocol.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// The [slope] section.
struct SlopeSpec final : scenes::ProtocolSection {
  std::string cross_section;       ///< as the scene gives it (relative to the scene's folder)
  std::string cross_section_path;  ///< resolved against the scene's folder
  std::string file;                ///< the prepared slope (HDF5), relative to the working folder
  Real d_min = 0, d_max = 0;       ///< m
  std::string distribution = "uniform_volume";
  std::uint64_t seed = 1;
  /// Layer name -> material, wall line name -> wall material (every one of the section's).
  std::map<std::string, std::string> layer_materials, wall_materials;
  // Settling ([slope.settling]).
  Real settle_dt = 0;  ///< s; 0: solver.dt
  std::int64_t max_steps = 100000;
  std::int64_t min_steps = 100;
  Real static_velocity = 1e-4;      ///< static: rms disk speed < this sqrt(|g| <d>) ...
  std::int64_t static_steps = 50;   ///< ... over this many consecutive steps
  Real damping = 0;                 ///< fraction of every velocity removed before each step
  Real wall_friction = -1;          ///< disk–wall friction while settling; < 0: the laws'
  Real wall_rolling_friction = -1;  ///< disk–wall rolling friction while settling; < 0: the laws'
  /// After the bonds: steps run with the scene's laws, over which the cemented slope must stay
  /// in place to be reported stable (99th percentile of the disks' displacements below
  /// hold_displacement <d>, rms speed below the static limit at the end).
  std::int64_t hold_steps = 200;
  Real hold_displacement = 0.01;
  std::string summary;  ///< summary JSON name ("": <stem>.summary.json)

  std::string resolved_toml() const override;
};

/// Reads and validates [slope] (the registry's reader): the cross-section is read and checked
/// here, so `talus check` reports its problems; every layer and wall line needs a material,
/// every pair of them a law.
std::shared_ptr<scenes::ProtocolSection> read_slope_section(io::SectionReader& reader,
                                                            const scenes::SceneSpec& scene);

/// The prepared slope file of the scene's [slope] (the registry's product).
std::string slope_product(const scenes::SceneSpec& scene);

/// `talus prepare` of a [slope]: deposition and settling; writes the slope file at the end.
/// Every rank deposits the same slope (deterministic) and keeps its share of the disks.
ProtocolRun make_slope(const scenes::SceneSpec& scene, int rank, int n_ranks);

}  // namespace talus::protocols
