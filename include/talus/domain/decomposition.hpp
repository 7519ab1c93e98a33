// Domain decomposition of the disks over MPI ranks (the solver::Coupling of a parallel run):
//  - partition by weighted recursive coordinate bisection (weights 1 + contacts per disk),
//    repartition when the load imbalance exceeds a threshold;
//  - migration of disks that leave their subdomain, with the warm-start impulses and bonds
//    of the contacts they own (a contact belongs to the owner of its disk i);
//  - ghost layers: every disk within reach of another rank's box (reach = 2 r_max + the
//    larger of the next step's detection distance and the bond reach), periodic images
//    included;
//  - interface bodies: a disk touched by contacts of m ranks has a copy on each, with mass
//    and inertia divided by m; after every sweep the copies are glued to their average
//    through the owner (copies -> owner -> copies), with fixed-size messages built once per
//    step. Dynamic walls are shared by all ranks and glued by a reduction.
// No rank ever holds the whole sample during a run. All member functions are collective.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <vector>

#include "talus/core/archive.hpp"
#include "talus/domain/partition.hpp"
#include "talus/geometry/periodic_box.hpp"
#include "talus/solver/coupling.hpp"
#include "talus/solver/simulation.hpp"

namespace talus::domain {

struct DecompositionSettings {
  Real imbalance_threshold = 1.2;  ///< repartition when max/mean load exceeds this
  int check_every = 50;            ///< steps between imbalance checks
};

class Decomposition final : public solver::Coupling {
 public:
  Decomposition(MPI_Comm comm, DecompositionSettings settings);
  Decomposition(const Decomposition&) = delete;
  Decomposition& operator=(const Decomposition&) = delete;

  /// Takes each rank's initial share of the disks (any split, e.g. round robin), partitions,
  /// moves every disk to its owner and builds the ghosts. Attaches itself to `sim`.
  void distribute(solver::Simulation& sim);

  void sum(double* values, int n) override;
  void max(double* values, int n) override;
  void gather(std::vector<GlobalId>& ids) override;
  void begin_step(solver::Simulation& sim) override;
  void build_interface(const solver::Simulation& sim, solver::SolverBodies& bodies) override;
  void average_interface(solver::SolverBodies& bodies, double& glue) override;
  int wall_glue_values() const override;
  void average_interface_deferred(solver::SolverBodies& bodies, double& glue,
                                  double* walls) override;
  double glue_walls(solver::SolverBodies& bodies, const double* summed) override;
  bool take_speed_max(Real& v_max) override;
  void end_step(solver::Simulation& sim, std::vector<double>& sums,
                std::vector<double>& maxima) override;

  int rank() const { return rank_; }
  int size() const { return size_; }
  const Partition& partition() const { return partition_; }
  /// Ranks this rank exchanges ghosts and interface values with.
  const std::vector<int>& neighbours() const { return neighbours_; }
  std::int64_t repartitions() const { return repartitions_; }
  /// Load imbalance (max/mean of 1 + contacts per disk) at the last check.
  Real last_imbalance() const { return last_imbalance_; }
  /// Number of interface disks owned by this rank at the current step.
  std::int64_t n_interface_owned() const;

  /// Saves or loads the partition and the counters (between steps, where the ghosts are
  /// gone and the next step rebuilds them). Loading needs the same rank count.
  void checkpoint(core::Archive& ar);
  /// Reads past a saved decomposition section of any rank count.
  static void skip_checkpoint(core::Archive& ar);
  /// A restart at another rank count: every rank holds every disk and contact (merged from
  /// the saved states); keeps a share, repartitions by the current positions and contacts,
  /// and builds the ghosts, as distribute() does for a new run.
  void adopt(solver::Simulation& sim);

 private:
  void repartition(solver::Simulation& sim, bool initial);
  /// Moves the owned disks whose owner changed; `general` uses all-to-all (after a
  /// repartition), otherwise neighbours only.
  /// `found`: find_destinations() has run on the current positions and `general` holds
  /// for every rank; otherwise they are found here (with a reduction when !general).
  void migrate(solver::Simulation& sim, bool general, bool found);
  /// Fills dest_ with the owner of each owned disk; true when one lies beyond the
  /// neighbours. Throws for a disk that no box holds.
  bool find_destinations(const solver::Simulation& sim);
  void update_neighbours();
  void build_ghosts(solver::Simulation& sim);
  Real ghost_reach(const solver::Simulation& sim);
  /// The interface disks' part of the gluing (point-to-point with the neighbours).
  void average_disks(solver::SolverBodies& bodies, double& glue);
  /// Sums `sums` over the ranks and takes the maxima of `maxima`, in place, in one reduction.
  void sum_and_max(std::vector<double>& sums, std::vector<double>& maxima);
  Real distance_to_box(const Vec2& x, const Box& b) const;

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  DecompositionSettings settings_;
  geometry::PeriodicBox box_;
  Partition partition_;
  std::vector<int> neighbours_;
  std::vector<int> ghost_owner_;  ///< per ghost (index - n_local): the owning rank
  Real reach_ = 0;
  // Interface plan of the current step.
  std::vector<std::vector<Index>> copies_to_owner_;  ///< per neighbour: my ghost copies it owns
  std::vector<std::vector<Index>> owned_shared_;     ///< per neighbour: my disks it copies
  std::vector<int> multiplicity_;                    ///< per disk (owned and ghost)
  std::vector<Real> copy_mass_, copy_inertia_;       ///< per disk: split mass and inertia
  std::vector<Index> shared_;                        ///< owned disks with m > 1, once each
  std::vector<std::vector<Index>> shared_slot_;      ///< per neighbour entry: index in shared_
  std::vector<Vec2> sum_v_;                          ///< work arrays of the averaging
  std::vector<Real> sum_w_;
  std::vector<Vec2> mean_v_;
  std::vector<Real> mean_w_;
  std::vector<std::vector<double>> up_, down_, from_copies_, to_copies_;  ///< per neighbour
  std::vector<MPI_Request> requests_;
  std::vector<Index> dynamic_walls_;  ///< solver indices of dynamic walls
  std::vector<Real> wall_copy_mass_;
  std::vector<int> dest_;       ///< per owned disk: its owner, from find_destinations
  std::vector<Vec2> wall_ref_;  ///< per dynamic wall: its last glued velocity
  static constexpr int kWallGlueValues = 5;
  Real speed_max_ = 0;            ///< the last ghost_reach's global largest speed
  bool speed_max_fresh_ = false;  ///< not yet handed out by take_speed_max
  std::int64_t repartitions_ = 0;
  std::int64_t steps_ = 0;
  Real last_imbalance_ = 1;
};

}  // namespace talus::domain
