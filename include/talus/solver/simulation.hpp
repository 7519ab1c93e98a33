// Simulation: the state of one rank (disks, walls, contacts) and the Moreau-Jean time step
// with its NLGS solve. One object per run; not copyable. In a parallel run each rank holds
// its own share (owned disks first, then ghosts).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "talus/bodies/disk_store.hpp"
#include "talus/bodies/wall.hpp"
#include "talus/contacts/contact_list.hpp"
#include "talus/contacts/law_table.hpp"
#include "talus/detection/cell_list.hpp"
#include "talus/detection/verlet_pairs.hpp"
#include "talus/geometry/periodic_box.hpp"
#include "talus/solver/apgd.hpp"
#include "talus/solver/coupling.hpp"
#include "talus/solver/nlgs.hpp"

namespace talus::solver {

/// Settings of the time stepping (solver settings are in NlgsSettings).
struct StepSettings {
  Real dt = 1e-4;               ///< s
  Real theta = 0.5;             ///< theta in [0.5, 1]
  Real alert_distance = 0;      ///< m, > 0
  Vec2 gravity = Vec2::Zero();  ///< m/s^2
  /// m: margin of the reused detection candidates (detection/verlet_pairs.hpp; in a parallel
  /// run while the ghost layer holds the same disks; the pairs are the same); 0: a new
  /// detection every step.
  Real detection_skin = 0;
  /// Steps between two reorderings of the disks along a Z-order curve (reorder_disks), at the
  /// steps that are multiples of it; 0: never; kReorderAuto: every kReorderAutoEvery steps
  /// when the run holds at least kReorderAutoDisks disks at that step.
  std::int64_t reorder_every = 0;
  static constexpr std::int64_t kReorderAuto = -1, kReorderAutoEvery = 1000,
                                kReorderAutoDisks = 50000;
};

/// What happened in one step; a row of the observables.
struct StepReport {
  std::int64_t step = 0;          ///< index of the step just completed (1 for the first)
  Real time = 0;                  ///< s, at the end of the step
  std::int64_t n_contacts = 0;    ///< contacts in the problem (within alert distance)
  std::int64_t n_active = 0;      ///< contacts with a non-zero impulse
  SolveReport solve;              ///< sweeps, convergence measures
  Real kinetic_energy = 0;        ///< J/m, disks and dynamic walls, end of step
  std::int64_t bonds_intact = 0;  ///< cement bonds (membrane links are not counted)
  std::int64_t links = 0;         ///< membrane links
  std::int64_t bonds_broken_tension = 0, bonds_broken_sliding = 0, bonds_broken_rolling = 0;
  Real max_penetration = 0;  ///< m, largest overlap at the end of the step (>= 0)
};

class Simulation {
 public:
  Simulation(bodies::DiskStore disks, std::vector<bodies::Wall> walls, contacts::LawTable laws,
             geometry::PeriodicBox box, StepSettings step, NlgsSettings nlgs);
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// Advances one time step. Throws RuntimeError on a NaN or a lost contact.
  const StepReport& step();

  /// Creates cement bonds now for every contact with gap < delta_cre * l (whose law has
  /// sigma_a > 0), except the contacts of the disks listed in `excluded` (global ids); returns
  /// the number created. Needs up-to-date contacts: detects first.
  std::int64_t create_bonds(const std::vector<GlobalId>& excluded = {});

  /// Turns the contacts between the given pairs of disks (global ids) into membrane links
  /// (unbreakable ropes: see contacts::BondState::link). A link's length, the largest gap it
  /// lets its two disks reach, is max(gap, 0) + stretch * (r_i + r_j) at this call. Detects
  /// first; a pair must be within the detection distance. Returns the number of pairs linked
  /// on this rank (each contact lives on one rank: sum over the ranks). Collective in a
  /// parallel run. `gap_fraction`: the pairs' gaps are below gap_fraction * (r_i + r_j); the
  /// ghost layer is widened to (gap_fraction + stretch) * 2 r_max for the rest of the run.
  std::int64_t add_links(const std::vector<std::pair<GlobalId, GlobalId>>& pairs, Real gap_fraction,
                         Real stretch);

  /// Anchors disks to walls: the contact between each given disk (global id) and wall (index)
  /// becomes a link (contacts::BondState::link) of length max(gap, 0) at this call, so the
  /// disk slides and rolls freely along the wall but cannot move away from it. Detects first;
  /// the disk must be within the detection distance of the wall. Returns the number anchored
  /// on this rank (sum over the ranks). Collective in a parallel run.
  std::int64_t anchor_to_walls(const std::vector<std::pair<GlobalId, int>>& disk_wall);

  /// Removes owned disks (this rank's global ids `ids`; every rank calls it, with its own,
  /// between steps: collective in a parallel run) with every contact and bond they have, on
  /// every rank (the ids are gathered), neither counted as a broken bond. Their records as
  /// they were (velocities zeroed) are kept in removed_disks() on this rank for the output,
  /// checkpointed with the state. Returns the number removed over all ranks.
  std::int64_t remove_disks(const std::vector<GlobalId>& ids);
  /// Stores the owned disks along a Z-order curve over cells of twice the largest radius (the
  /// same curve on every rank), so that the sweeps and the detection reach neighbours with
  /// locality; the contacts are re-attached to the new indices. Between steps; the results
  /// change only by the sweep order. Called by step() as StepSettings::reorder_every says.
  void reorder_disks();
  /// Disk reorderings so far in this process (reorder_disks).
  std::int64_t reorders() const { return reorders_; }
  /// The disks this rank removed (owned entries only), in removal order.
  const bodies::DiskStore& removed_disks() const { return removed_; }

  /// Re-derives the kernel features from the laws and the walls' drives (after a wall changes
  /// drive).
  void refresh_kernel();

  /// Index of the wall named `name` (bodies::Wall::name()) in walls(); RuntimeError when there
  /// is none. Walls keep their index for the whole run.
  int wall_index(std::string_view name) const;
  bodies::Wall& wall(std::string_view name) {
    return walls_[static_cast<std::size_t>(wall_index(name))];
  }
  const bodies::Wall& wall(std::string_view name) const {
    return walls_[static_cast<std::size_t>(wall_index(name))];
  }
  /// Gives one axis of wall `index` a new drive and re-derives the kernel features (a wall that
  /// becomes force-driven, or stops being so, changes what the sweep kernel must handle).
  void set_wall_drive(int index, int axis, const bodies::AxisDrive& drive);

  std::int64_t step_index() const { return step_index_; }
  Real time() const { return time_; }

  /// Starts a new force window: every contact's window sums (ContactInfo::window_rn, _rt,
  /// _rs) are zeroed and each following step adds its impulses to them, so that a contact
  /// snapshot can give the contacts' mean force over a fixed time instead of one step's
  /// impulse (rigid contacts: the force of one step is impulsive, its support fluctuates
  /// from step to step; docs/model.md, "Force windows"). Contacts that enter the list later
  /// start from zero. Local; call on every rank at the same step.
  void start_force_window();
  /// Steps summed since the last start_force_window() (since step 0 when never called).
  std::int64_t force_window_steps() const { return window_steps_; }
  /// The run's force windows, set once by the run driver: their length in steps
  /// (output.contacts_average / dt; 1: the snapshots take one step's impulses) and the steps
  /// between the contact snapshots they end at. With length > 1 and snapshot_every > 0, step()
  /// starts each window itself, `length` steps before every multiple of snapshot_every (the
  /// one place of that rule). force_window_full(): this step is the step of a windowed contact
  /// snapshot and its window is complete.
  void set_force_windows(std::int64_t length, std::int64_t snapshot_every) {
    window_length_ = length;
    window_every_ = snapshot_every;
  }
  std::int64_t force_window_length() const { return window_length_; }

  /// The region a disk's centre must stay in (along x only when the box is not periodic):
  /// outside it, or with a non-finite kinetic energy, step() stops the run naming the disk
  /// (a "lost" disk, like LAMMPS's lost-atoms check: a time step too large for the speeds, a
  /// disk through a wall, a runaway). Set by the run driver (solver.lost_disks); unset, only
  /// non-finite states stop a run.
  void set_lost_region(const Vec2& lo, const Vec2& hi) {
    lost_lo_ = lo;
    lost_hi_ = hi;
    lost_check_ = true;
  }
  /// The smallest box holding this rank's disks (with their radii) and the walls' points at
  /// their current positions; lo > hi when there is nothing.
  std::pair<Vec2, Vec2> extent() const;
  bool force_window_full() const {
    return window_length_ > 1 && window_every_ > 0 && step_index_ % window_every_ == 0 &&
           window_steps_ == window_length_;
  }
  const StepReport& last_report() const { return report_; }

  bodies::DiskStore& disks() { return disks_; }
  const bodies::DiskStore& disks() const { return disks_; }
  std::vector<bodies::Wall>& walls() { return walls_; }
  const std::vector<bodies::Wall>& walls() const { return walls_; }
  const contacts::ContactList& contacts() const { return contacts_; }
  const contacts::LawTable& laws() const { return laws_; }
  /// Replaces the contact laws by a table over the same materials (the slope's preparation
  /// settles with its own laws, then bonds with the scene's): the next step's contacts take the
  /// new laws, the bonds keep their state, the kernel features are re-derived. Local; call on
  /// every rank at the same step.
  void set_laws(contacts::LawTable laws);
  const geometry::PeriodicBox& box() const { return box_; }
  const StepSettings& step_settings() const { return step_settings_; }
  const NlgsSettings& nlgs_settings() const { return nlgs_.settings(); }
  /// The solve's stopping tolerance from the next step on (a protocol's phase; every rank
  /// alike).
  void set_solver_tolerance(Real tolerance) {
    nlgs_.set_tolerance(tolerance);
    apgd_.set_tolerance(tolerance);
  }
  /// Name of the sweep kernel picked for this scene, e.g. "frictional", "full".
  std::string kernel_name() const { return nlgs_.kernel_name(); }

  /// Called in every step just before the NLGS solve, with the contact problem of the step:
  /// the contacts (warm-start impulses in place) and the bodies, whose velocities are the free
  /// velocities plus the warm start's contribution (see Nlgs::solve). Used to save one-step
  /// problems (io/problem_file); an empty function removes the hook.
  using ProblemHook =
      std::function<void(const Simulation&, const contacts::ContactList&, const SolverBodies&)>;
  void set_problem_hook(ProblemHook hook) { problem_hook_ = std::move(hook); }

  /// Attaches a domain decomposition (nullptr: serial). The Simulation does not own it.
  void set_coupling(Coupling* coupling) { coupling_ = coupling; }
  Coupling* coupling() const { return coupling_; }
  /// Detection distance for a largest body speed v_max (m/s): the alert distance, widened to
  /// what two bodies at v_max can close in one step (with gravity).
  Real detection_distance_for(Real v_max) const;
  /// Largest gap (m) at which an intact bond can still exist: 2 r_max (delta_cre + eps_n + eps_t)
  /// over the bonded laws, for a largest radius r_max (m).
  Real bond_reach(Real r_max) const;
  /// Detection distance used in the last step (m): the alert distance, widened for fast disks.
  Real detection_distance() const { return detection_distance_; }
  /// The contact list, for the domain decomposition (migration of warm starts and bonds).
  contacts::ContactList& mutable_contacts() { return contacts_; }

  /// Contact force of contact k over the last step (N/m, in the global frame, on body i).
  Vec2 contact_force(std::size_t k) const;

  /// Saves or loads the state that carries from one step to the next (between steps): disks,
  /// walls, contacts with their impulses and bonds, counters, time and step index. Loading
  /// needs a simulation built from the same scene; it refreshes the kernel features.
  void checkpoint(core::Archive& ar);
  /// A restart at another rank count, after checkpoint() loaded the first saved rank's state:
  /// appends the disks and contacts of another saved rank's state (read past the rest, which
  /// every rank saved alike) and adds its bond-rupture counts.
  void merge_checkpoint(core::Archive& ar);
  /// After the merges: the disks by global id, the contacts re-attached (reattach_contacts);
  /// the rupture counts kept on one rank only (`keep_counts`), since they are summed over the
  /// ranks.
  void finish_merge(bool keep_counts);
  /// The contacts' body indices from their keys, between steps: i the owned disk of key.a
  /// (a contact whose disk i is not owned is dropped), j unresolved (-1) until the next
  /// contact update finds it again by its key.
  void reattach_contacts();

 private:
  void prepare_bodies();
  void update_contacts();
  void build_local_blocks();
  void prepare_impacts();
  void rupture_bonds();
  void unflip_links();
  void integrate();
  void check_finite() const;

  bodies::DiskStore disks_;
  bodies::DiskStore removed_;  // removed by remove_disks, for the output
  std::int64_t reorders_ = 0;
  std::vector<bodies::Wall> walls_;
  contacts::LawTable laws_;
  geometry::PeriodicBox box_;
  StepSettings step_settings_;
  Nlgs nlgs_;
  Apgd apgd_;  // used when the settings' method is apgd (its counters are nlgs_'s)
  contacts::ContactList contacts_;
  contacts::ContactList prev_contacts_;  // last step's contacts while the new list is built
  contacts::KeyIndex prev_index_;        // their keys, for the warm start
  std::vector<char> prev_matched_;
  detection::CellList cells_;
  detection::VerletPairs verlet_;  // the pairs' candidates, reused between detections
  std::vector<detection::DiskPair> pairs_;
  std::vector<detection::WallPair> wall_pairs_;
  SolverBodies bodies_;        // velocities and inverse masses, disks then walls
  std::vector<Vec2> v_minus_;  // start-of-step velocities, same indexing
  std::vector<Real> w_minus_;
  Coupling* coupling_ = nullptr;
  ProblemHook problem_hook_;
  Real detection_distance_ = 0;
  std::int64_t step_index_ = 0;
  Real time_ = 0;
  StepReport report_;
  std::int64_t broken_tension_ = 0, broken_sliding_ = 0, broken_rolling_ = 0;
  bool has_links_ = false;
  Real link_gap_fraction_ = 0;      // links exist up to this gap / (r_i + r_j)
  std::int64_t window_steps_ = 0;   // steps in the contacts' window sums
  std::int64_t window_length_ = 1;  // the run's force window, in steps
  std::int64_t window_every_ = 0;   // steps between the snapshots the windows end at
  bool lost_check_ = false;         // set_lost_region() was called
  Vec2 lost_lo_ = Vec2::Zero(), lost_hi_ = Vec2::Zero();
  Real min_detection_ = 0;  // m: a floor on the detection distance (while adding links)
};

}  // namespace talus::solver
