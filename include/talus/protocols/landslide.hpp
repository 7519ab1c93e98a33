// The landslide of thesis chapter 5 (§5.2.3, §5.3.4-5.3.5) on a prepared slope ([slope],
// protocols/slope.hpp; scene keys in docs/input.md, the model in docs/model.md "Landslide"):
//
// - the slope file is loaded (it must have been made from the scene's [slope]), its disks
//   with their layers' materials and its wall lines, fixed; the cement bonds are created again
//   from the positions they were made at (their count is checked against the file's);
// - a water table rises parallel to the bedding (the rupture surface SR): its height h_w(t)
//   above SR, normal to it, is interpolated in the table (water_time, water_level); every
//   disk below it gets the buoyancy F_p = A_sub gamma_w cos(theta) along SR's normal (eq. 5.8-
//   5.9; A_sub the disk's area below the table, theta SR's dip);
// - slip weakening: a disk that has moved more than D_c (weakening_distance) from where it
//   started is weakened for good: its buoyancy is switched off and its contacts with SR take
//   the weakened friction (§5.3.3-5.3.4, the thesis's step law); or, with the linear law, its
//   friction with SR falls with its displacement in weakening_levels levels. Implemented as a
//   change of the disk's material to its layer material's twin at its level, which migrates
//   with the disk;
// - an earthquake ([landslide.earthquake]): the base acceleration a(t) of an accelerogram,
//   applied as the inertial body force -m a(t) in the frame of the box (walls fixed);
// - erosion ([landslide.erosion]): the disks whose centres enter a window moving in time are
//   removed from the run (Simulation::remove_disks), counted and weighed;
// - per-disk fields in the frames: slip D, submerged fraction, weakened level / levels,
//   eroded;
// - observables every step: h_w, for SR, BF and SS the contact forces in the line's frame
//   (N' normal, T tangential), U_SR the pore-pressure resultant (the sum of the buoyancies,
//   consistent with the field), N_SR = N' + U, T_SR / N'_SR; the mass's largest, mean and front
//   speeds, its front and centre of mass, the weakened and submerged disk counts.
// - the summary: the water level at failure (the first of a streak of steps with a
//   mass-weighted mean speed above failure_velocity sqrt(g <d>) in which the mass-weighted
//   mean displacement passes failure_displacement <d>: a burst of motion that stops before
//   is not a failure), the peak speeds, the run-out of the front; the run ends at the deposit
//   (the mass at rest again for rest_steps steps) or at solver.duration;
// - after the failure the solve may take another tolerance (avalanche_tolerance): the static
//   phase needs a tight solve (a loose one creeps the bonds with SR to rupture), the
//   avalanche's collisions are costly to solve tightly.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "talus/io/scene_section.hpp"
#include "talus/protocols/protocol.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::protocols {

/// The [landslide] section.
struct LandslideSpec final : scenes::ProtocolSection {
  std::vector<Real> water_time{0.0};  ///< s
  std::vector<Real> water_level{
      0.0};                       ///< m above SR, normal to it (linear in between, constant after)
  Real unit_weight = 9810;        ///< gamma_w (N/m^3)
  Real weakening_distance = 5.0;  ///< D_c (m)
  Real weakened_friction = 0.0;   ///< mu of a weakened disk with SR
  /// "step" (the thesis: the friction with SR drops at D_c) or "linear" (from the layer's mu at
  /// weakening_start to weakened_friction at D_c, in weakening_levels steps).
  std::string weakening = "step";
  Real weakening_start = 0.0;          ///< linear: D at which the friction starts to fall (m)
  std::int64_t weakening_levels = 16;  ///< linear: friction levels (error <= |dmu| / levels)
  /// [landslide.earthquake]: a base acceleration a(t) = scale a_record(t - start) (m/s^2, linear
  /// between the record's samples, 0 outside it), applied to every disk as the inertial body
  /// force -m a(t) in the frame of the box (the walls move with the ground).
  struct Earthquake {
    bool on = false;
    std::string file;  ///< where the record came from ("" : given inline)
    std::vector<Real> time, ax, ay;
    Real scale = 1.0, start = 0.0;
  } earthquake;
  /// [landslide.erosion]: a removal window, the rectangle [x_min, x_max] x [y_min, y_max]
  /// whose sides are linear in time between the table's rows (none before the first time,
  /// the last row's after the last): every `every` steps the disks whose centres are in it
  /// are removed from the run, with their contacts and bonds (river erosion at the toe).
  struct Erosion {
    bool on = false;
    std::vector<Real> time, x_min, x_max, y_min, y_max;
    std::int64_t every = 1;
    /// The window at time t: false before the first time.
    bool window(Real t, Vec2& lo, Vec2& hi) const;
  } erosion;
  Real failure_velocity = 1e-2;  ///< failure: mean speed above this sqrt(g <d>) ...
  /// ... for at least 10 steps in a row, during which the mass-weighted mean displacement
  /// since the prepared slope passes this <d>.
  Real failure_displacement = 0.1;
  /// The solver's tolerance after the failure (0: solver.tolerance throughout).
  Real avalanche_tolerance = 0.0;
  /// After the failure, the run ends at the deposit: the mean speed below the same limit for
  /// this many steps in a row (0: the run lasts solver.duration).
  std::int64_t rest_steps = 200;
  std::string summary;  ///< summary JSON name ("": <stem>.summary.json)

  /// h_w at time t (m).
  Real level_at(Real t) const;
  /// The base acceleration at time t (m/s^2; zero without an earthquake).
  Vec2 base_acceleration(Real t) const;
  std::string resolved_toml() const override;
};

std::shared_ptr<scenes::ProtocolSection> read_landslide_section(io::SectionReader& reader,
                                                                const scenes::SceneSpec& scene);

/// `talus run` of a [landslide] on the scene's prepared slope.
ProtocolRun make_landslide(const scenes::SceneSpec& scene, int rank, int n_ranks);

}  // namespace talus::protocols
