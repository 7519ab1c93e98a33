#include "talus/domain/decomposition.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/parallel/environment.hpp"
#include "talus/parallel/neighbour_exchange.hpp"

namespace talus::domain {

using contacts::BondState;
using contacts::ContactInfo;
using contacts::ContactSolve;

namespace {

// A contact's record when it migrates: key, wall, piece, impulses and bond state; the bond's
// history (the law parts' records, laws::ContactHistory, of their size); law, normal, point, gap
// and force-window sums.
constexpr int kContactHead = 8, kContactTail = 9;
constexpr int kContactPacked = kContactHead + contacts::Bond::kPacked + kContactTail;
constexpr int kTagUp = 7301, kTagDown = 7302;

void pack_contact(const ContactSolve& s, const ContactInfo& c, std::vector<double>& out) {
  double v[kContactPacked];
  const double head[kContactHead] = {static_cast<double>(c.key.a),
                                     static_cast<double>(c.key.b),
                                     static_cast<double>(c.wall),
                                     static_cast<double>(c.piece),
                                     s.rn,
                                     s.rt,
                                     s.rs,
                                     static_cast<double>(static_cast<int>(c.bond))};
  const double tail[kContactTail] = {static_cast<double>(c.law),
                                     s.n.x(),
                                     s.n.y(),
                                     c.point.x(),
                                     c.point.y(),
                                     c.gap,
                                     c.window_rn,
                                     c.window_rt,
                                     c.window_rs};
  std::copy(head, head + kContactHead, v);
  c.bond_data.pack(v + kContactHead);
  std::copy(tail, tail + kContactTail, v + kContactHead + contacts::Bond::kPacked);
  out.insert(out.end(), v, v + kContactPacked);
}

void unpack_contact(const double* in, contacts::ContactList& list) {
  ContactSolve s;
  ContactInfo c;
  c.key.a = static_cast<std::int64_t>(in[0]);
  c.key.b = static_cast<std::int64_t>(in[1]);
  c.wall = static_cast<Index>(in[2]);
  c.piece = static_cast<Index>(in[3]);
  s.rn = in[4];
  s.rt = in[5];
  s.rs = in[6];
  c.bond = static_cast<BondState>(static_cast<int>(in[7]));
  c.bond_data.unpack(in + kContactHead);
  const double* tail = in + kContactHead + contacts::Bond::kPacked;
  c.law = static_cast<int>(tail[0]);
  s.n = Vec2(tail[1], tail[2]);
  c.point = Vec2(tail[3], tail[4]);
  c.gap = tail[5];
  c.window_rn = tail[6];
  c.window_rt = tail[7];
  c.window_rs = tail[8];
  s.i = s.j = -1;  // resolved again from the key at the next contact update
  list.solve().push_back(s);
  list.info().push_back(c);
}

/// Distance from x to [lo, hi] along one axis (0 inside; infinite sides allowed).
inline Real axis_distance(Real x, Real lo, Real hi) {
  return std::max({lo - x, Real(0), x - hi});
}

/// Distance between intervals [a0, a1] and [b0, b1].
inline Real interval_distance(Real a0, Real a1, Real b0, Real b1) {
  return std::max({b0 - a1, a0 - b1, Real(0)});
}

}  // namespace

Decomposition::Decomposition(MPI_Comm comm, DecompositionSettings settings)
    : comm_(comm), settings_(settings) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  TALUS_REQUIRE(settings_.imbalance_threshold >= 1.0, "imbalance threshold must be >= 1");
  TALUS_REQUIRE(settings_.check_every >= 1, "imbalance check interval must be >= 1");
}

void Decomposition::sum(double* values, int n) {
  MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_SUM, comm_);
}

void Decomposition::max(double* values, int n) {
  MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_MAX, comm_);
}

void Decomposition::gather(std::vector<GlobalId>& ids) {
  parallel::all_gather(ids, comm_);
}

Real Decomposition::distance_to_box(const Vec2& x, const Box& b) const {
  const Real dy = axis_distance(x.y(), b.lo.y(), b.hi.y());
  Real dx;
  if (box_.periodic()) {
    // A periodic box's subdomains live in [x_min, x_max); images of x cover the wrap.
    const Real lo = std::max(b.lo.x(), box_.x_min());
    const Real hi = std::min(b.hi.x(), box_.x_min() + box_.length());
    const Real L = box_.length();
    dx = std::min({axis_distance(x.x(), lo, hi), axis_distance(x.x() + L, lo, hi),
                   axis_distance(x.x() - L, lo, hi)});
  } else {
    dx = axis_distance(x.x(), b.lo.x(), b.hi.x());
  }
  return std::hypot(dx, dy);
}

Real Decomposition::ghost_reach(const solver::Simulation& sim) {
  const auto& d = sim.disks();
  double m[2] = {0, 0};  // r_max, v_max
  for (Index k = 0; k < d.n_local(); ++k) {
    m[0] = std::max(m[0], d.radius()[k]);
    m[1] = std::max(m[1], d.velocity()[k].norm());
  }
  for (const auto& w : sim.walls()) m[1] = std::max(m[1], w.velocity().norm());
  max(m, 2);
  speed_max_ = m[1];
  speed_max_fresh_ = true;
  const Real detect = sim.detection_distance_for(m[1]);
  return (2 * m[0] + std::max(detect, sim.bond_reach(m[0]))) * (1 + 1e-9);
}

void Decomposition::update_neighbours() {
  neighbours_.clear();
  const Box& me = partition_.boxes[rank_];
  for (int q = 0; q < size_; ++q) {
    if (q == rank_) continue;
    const Box& b = partition_.boxes[q];
    const Real dy = interval_distance(me.lo.y(), me.hi.y(), b.lo.y(), b.hi.y());
    Real dx;
    if (box_.periodic()) {
      const Real x0 = box_.x_min(), x1 = box_.x_min() + box_.length(), L = box_.length();
      const Real a0 = std::max(me.lo.x(), x0), a1 = std::min(me.hi.x(), x1);
      const Real b0 = std::max(b.lo.x(), x0), b1 = std::min(b.hi.x(), x1);
      dx = std::min({interval_distance(a0, a1, b0, b1), interval_distance(a0, a1, b0 + L, b1 + L),
                     interval_distance(a0, a1, b0 - L, b1 - L)});
    } else {
      dx = interval_distance(me.lo.x(), me.hi.x(), b.lo.x(), b.hi.x());
    }
    if (std::hypot(dx, dy) < reach_) neighbours_.push_back(q);
  }
}

void Decomposition::build_ghosts(solver::Simulation& sim) {
  bodies::DiskStore& d = sim.disks();
  d.clear_ghosts();
  reach_ = ghost_reach(sim);
  update_neighbours();
  std::vector<std::vector<double>> send(neighbours_.size());
  for (std::size_t q = 0; q < neighbours_.size(); ++q) {
    const Box& b = partition_.boxes[neighbours_[q]];
    for (Index k = 0; k < d.n_local(); ++k)
      if (distance_to_box(d.position()[k], b) < reach_) d.record(k).pack(send[q]);
  }
  const auto recv = parallel::exchange(neighbours_, send, comm_, 7201);
  ghost_owner_.clear();
  for (std::size_t q = 0; q < neighbours_.size(); ++q) {
    const auto& buf = recv[q];
    for (std::size_t o = 0; o + bodies::DiskRecord::kPacked <= buf.size();
         o += bodies::DiskRecord::kPacked) {
      d.add_ghost(bodies::DiskRecord::unpack(buf.data() + o));
      ghost_owner_.push_back(neighbours_[q]);
    }
  }
}

bool Decomposition::find_destinations(const solver::Simulation& sim) {
  const bodies::DiskStore& d = sim.disks();
  const Index n = d.n_local();
  dest_.resize(static_cast<std::size_t>(n));
  bool far = false;
  for (Index k = 0; k < n; ++k) {
    dest_[k] = partition_.owner_of(d.position()[k]);
    if (dest_[k] < 0) {
      std::ostringstream os;
      os << "disk " << d.global_id()[k] << " has no owner (position " << d.position()[k].x() << ", "
         << d.position()[k].y() << ")";
      throw RuntimeError(os.str());
    }
    if (dest_[k] != rank_ && !std::binary_search(neighbours_.begin(), neighbours_.end(), dest_[k]))
      far = true;
  }
  return far;
}

void Decomposition::migrate(solver::Simulation& sim, bool general, bool found) {
  bodies::DiskStore& d = sim.disks();
  contacts::ContactList& list = sim.mutable_contacts();
  if (!found) {
    const bool far = find_destinations(sim);
    if (!general) {
      // A disk that jumped past the neighbours (a very fast disk) needs the general path;
      // every rank must take the same path.
      int any = far ? 1 : 0;
      MPI_Allreduce(MPI_IN_PLACE, &any, 1, MPI_INT, MPI_MAX, comm_);
      general = any != 0;
    }
  }
  d.clear_ghosts();
  const Index n = d.n_local();
  const std::vector<int>& dest = dest_;
  // Contacts travel with their disk i. Most steps no disk leaves: then neither the contacts'
  // owners nor a new list are needed (they were a twelfth of a one-sweep step's work).
  bool leaving = false;
  for (Index k = 0; k < n && !leaving; ++k) leaving = dest[k] != rank_;
  std::vector<std::vector<std::size_t>> contacts_of(leaving ? n : 0);
  if (leaving) {
    for (std::size_t c = 0; c < list.size(); ++c) {
      const Index i = list.solve()[c].i;
      if (i >= 0 && i < n) contacts_of[i].push_back(c);
    }
  }
  const int n_dest = general ? size_ : static_cast<int>(neighbours_.size());
  auto slot = [&](int r) -> int {
    if (general) return r;
    return static_cast<int>(std::lower_bound(neighbours_.begin(), neighbours_.end(), r) -
                            neighbours_.begin());
  };
  std::vector<std::vector<double>> disk_out(n_dest), contact_out(n_dest);
  std::vector<char> keep(n, 1);
  std::vector<char> keep_contact(leaving ? list.size() : 0, 1);
  for (Index k = 0; leaving && k < n; ++k) {
    if (dest[k] == rank_) continue;
    keep[k] = 0;
    const int s = slot(dest[k]);
    d.record(k).pack(disk_out[s]);
    for (std::size_t c : contacts_of[k]) {
      pack_contact(list.solve()[c], list.info()[c], contact_out[s]);
      keep_contact[c] = 0;
    }
  }
  // One buffer per destination: [n_disks, disks..., contacts...].
  std::vector<std::vector<double>> out(n_dest);
  for (int s = 0; s < n_dest; ++s) {
    out[s].push_back(static_cast<double>(disk_out[s].size() / bodies::DiskRecord::kPacked));
    out[s].insert(out[s].end(), disk_out[s].begin(), disk_out[s].end());
    out[s].insert(out[s].end(), contact_out[s].begin(), contact_out[s].end());
  }
  std::vector<std::vector<double>> in;
  if (general) {
    std::vector<int> send_counts(size_), recv_counts(size_), sdispl(size_), rdispl(size_);
    std::vector<double> flat;
    for (int r = 0; r < size_; ++r) {
      if (r == rank_) out[r].clear();
      sdispl[r] = static_cast<int>(flat.size());
      send_counts[r] = static_cast<int>(out[r].size());
      flat.insert(flat.end(), out[r].begin(), out[r].end());
    }
    MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, comm_);
    int total = 0;
    for (int r = 0; r < size_; ++r) {
      rdispl[r] = total;
      total += recv_counts[r];
    }
    std::vector<double> rflat(static_cast<std::size_t>(total));
    MPI_Alltoallv(flat.data(), send_counts.data(), sdispl.data(), MPI_DOUBLE, rflat.data(),
                  recv_counts.data(), rdispl.data(), MPI_DOUBLE, comm_);
    in.resize(size_);
    for (int r = 0; r < size_; ++r)
      in[r].assign(rflat.begin() + rdispl[r], rflat.begin() + rdispl[r] + recv_counts[r]);
  } else {
    in = parallel::exchange(neighbours_, out, comm_, 7202);
  }

  // Keep what stays, add what arrived (nothing to do when nothing left or arrived: the owned
  // disks and the list stand as they are, in the same order).
  bool arriving = false;
  for (const auto& buf : in) arriving = arriving || buf.size() > 1;
  if (!leaving && !arriving) return;
  d.keep_owned(keep);
  if (leaving) {
    contacts::ContactList kept;
    for (std::size_t c = 0; c < list.size(); ++c) {
      if (!keep_contact[c]) continue;
      kept.solve().push_back(list.solve()[c]);
      kept.info().push_back(list.info()[c]);
    }
    list = std::move(kept);
  }
  for (const auto& buf : in) {
    if (buf.empty()) continue;
    const std::size_t nd = static_cast<std::size_t>(buf[0]);
    std::size_t o = 1;
    for (std::size_t k = 0; k < nd; ++k, o += bodies::DiskRecord::kPacked)
      d.add_owned(bodies::DiskRecord::unpack(buf.data() + o));
    for (; o + kContactPacked <= buf.size(); o += kContactPacked)
      unpack_contact(buf.data() + o, list);
  }
  d.sort_owned();
}

void Decomposition::repartition(solver::Simulation& sim, bool initial) {
  bodies::DiskStore& d = sim.disks();
  d.clear_ghosts();
  const Index n = d.n_local();
  std::vector<Vec2> points(d.position().begin(), d.position().begin() + n);
  std::vector<Real> weights(n, 1.0);
  if (!initial) {
    // Weight 1 + contacts: the sweep's cost follows the contacts, not the area.
    for (const auto& c : sim.contacts().solve()) {
      if (c.i >= 0 && c.i < n) weights[c.i] += 1;
      if (c.j >= 0 && c.j < n) weights[c.j] += 1;
    }
  }
  partition_ = recursive_bisection(points, weights, comm_);
  migrate(sim, true, false);
}

void Decomposition::distribute(solver::Simulation& sim) {
  box_ = sim.box();
  sim.set_coupling(this);
  bodies::DiskStore& d = sim.disks();
  d.clear_ghosts();
  // Start from a round-robin share of the disks every rank built.
  std::vector<char> keep(d.n_local());
  for (Index k = 0; k < d.n_local(); ++k) keep[k] = (d.global_id()[k] % size_) == rank_;
  d.keep_owned(keep);
  repartition(sim, true);
  build_ghosts(sim);
  std::ostringstream os;
  os << "domain decomposition: " << size_ << " ranks, ghost reach " << reach_ << " m";
  log::info(os.str());
}

void Decomposition::build_interface(const solver::Simulation& sim, solver::SolverBodies& bodies) {
  const bodies::DiskStore& d = sim.disks();
  const Index n_local = d.n_local(), n = d.size();
  std::vector<char> touched(n, 0);
  for (const auto& c : sim.contacts().solve()) {
    if (c.i >= 0 && c.i < n) touched[c.i] = 1;
    if (c.j >= 0 && c.j < n) touched[c.j] = 1;
  }
  const std::size_t nq = neighbours_.size();
  copies_to_owner_.assign(nq, {});
  std::vector<std::vector<std::int64_t>> gids_up(nq);
  for (Index k = n_local; k < n; ++k) {
    if (!touched[k]) continue;
    const int owner = ghost_owner_[k - n_local];
    const std::size_t q = static_cast<std::size_t>(
        std::lower_bound(neighbours_.begin(), neighbours_.end(), owner) - neighbours_.begin());
    copies_to_owner_[q].push_back(k);
    gids_up[q].push_back(d.global_id()[k]);
  }
  const auto gids_in = parallel::exchange(neighbours_, gids_up, comm_, 7203);
  multiplicity_.assign(n, 1);
  owned_shared_.assign(nq, {});
  for (std::size_t q = 0; q < nq; ++q) {
    for (std::int64_t g : gids_in[q]) {
      const Index k = d.find_owned(g);
      TALUS_REQUIRE(k >= 0, "rank " << neighbours_[q] << " copies disk " << g << " that rank "
                                    << rank_ << " does not own");
      owned_shared_[q].push_back(k);
      ++multiplicity_[k];
    }
  }
  // The owned interface disks, each once, and where each neighbour's entry goes.
  shared_.clear();
  shared_slot_.assign(nq, {});
  {
    std::vector<Index> slot(n_local, -1);
    for (std::size_t q = 0; q < nq; ++q)
      for (Index k : owned_shared_[q]) {
        if (slot[k] < 0) {
          slot[k] = static_cast<Index>(shared_.size());
          shared_.push_back(k);
        }
        shared_slot_[q].push_back(slot[k]);
      }
  }
  sum_v_.resize(shared_.size());
  sum_w_.resize(shared_.size());
  mean_v_.resize(shared_.size());
  mean_w_.resize(shared_.size());
  up_.assign(nq, {});
  down_.assign(nq, {});
  from_copies_.assign(nq, {});
  to_copies_.assign(nq, {});
  for (std::size_t q = 0; q < nq; ++q) {
    up_[q].reserve(3 * copies_to_owner_[q].size());
    to_copies_[q].resize(3 * copies_to_owner_[q].size());
    down_[q].reserve(3 * owned_shared_[q].size());
    from_copies_[q].resize(3 * owned_shared_[q].size());
  }
  requests_.reserve(2 * nq);
  std::vector<std::vector<double>> m_down(nq);
  for (std::size_t q = 0; q < nq; ++q)
    for (Index k : owned_shared_[q]) m_down[q].push_back(multiplicity_[k]);
  const auto m_in = parallel::exchange(neighbours_, m_down, comm_, 7204);
  for (std::size_t q = 0; q < nq; ++q)
    for (std::size_t a = 0; a < copies_to_owner_[q].size(); ++a)
      multiplicity_[copies_to_owner_[q][a]] = static_cast<int>(m_in[q][a]);

  copy_mass_.assign(n, 0);
  copy_inertia_.assign(n, 0);
  for (Index k = 0; k < n; ++k) {
    const int m = multiplicity_[k];
    copy_mass_[k] = d.mass()[k] / m;
    copy_inertia_[k] = d.inertia()[k] / m;
    if (m > 1) {
      bodies.inv_mass[k] *= m;
      bodies.inv_inertia[k] *= m;
    }
  }
  dynamic_walls_.clear();
  wall_copy_mass_.clear();
  if (size_ > 1) {
    for (std::size_t w = 0; w < sim.walls().size(); ++w) {
      const Vec2 im = sim.walls()[w].inverse_mass();
      if (im.x() == 0 && im.y() == 0) continue;
      const Index b = n + static_cast<Index>(w);
      bodies.inv_mass[b] *= size_;
      dynamic_walls_.push_back(b);
      wall_copy_mass_.push_back(sim.walls()[w].mass() / size_);
    }
  }
  // The reference of the deferred gluing: any value common to all ranks; each gluing sets it
  // to the mean (the step's first gluing, before its sweeps, does). Reset every step, so that
  // it never carries state from one step to the next (a restart continues bit-identically).
  wall_ref_.assign(dynamic_walls_.size(), Vec2::Zero());
}

void Decomposition::average_interface(solver::SolverBodies& bodies, double& glue) {
  // The walls' gluing of the sweeps (average_interface_deferred, glue_walls) with a reduction
  // of its own; their gluing error, a global sum, counts as rank 0's share.
  std::vector<double> walls(static_cast<std::size_t>(wall_glue_values()));
  average_interface_deferred(bodies, glue, walls.data());
  if (walls.empty()) return;
  sum(walls.data(), static_cast<int>(walls.size()));
  const double wall_glue = glue_walls(bodies, walls.data());
  if (rank_ == 0) glue += wall_glue;
}

int Decomposition::wall_glue_values() const {
  return static_cast<int>(kWallGlueValues * dynamic_walls_.size());
}

void Decomposition::average_interface_deferred(solver::SolverBodies& bodies, double& glue,
                                               double* walls) {
  average_disks(bodies, glue);
  // Per wall: its velocity (summed, the mean is the same sum over size_ as in
  // average_interface) and its change d from the last glued mean, common to all ranks, with
  // |d|^2: sum_r |v_r - mean|^2 = sum_r |d_r|^2 - |sum_r d_r|^2 / size_ without the
  // cancellation of |v|^2 terms.
  for (std::size_t a = 0; a < dynamic_walls_.size(); ++a) {
    const Vec2 v = bodies.v[dynamic_walls_[a]];
    const Vec2 d = v - wall_ref_[a];
    double* out = walls + kWallGlueValues * a;
    out[0] = v.x();
    out[1] = v.y();
    out[2] = d.x();
    out[3] = d.y();
    out[4] = d.squaredNorm();
  }
}

double Decomposition::glue_walls(solver::SolverBodies& bodies, const double* summed) {
  double glue = 0;
  for (std::size_t a = 0; a < dynamic_walls_.size(); ++a) {
    const double* in = summed + kWallGlueValues * a;
    const Vec2 mean = Vec2(in[0], in[1]) / size_;
    const Vec2 sum_d(in[2], in[3]);
    glue += wall_copy_mass_[a] * std::max(0.0, in[4] - sum_d.squaredNorm() / size_);
    bodies.v[dynamic_walls_[a]] = mean;
    wall_ref_[a] = mean;
  }
  return glue;
}

bool Decomposition::take_speed_max(Real& v_max) {
  if (!speed_max_fresh_) return false;
  speed_max_fresh_ = false;
  v_max = speed_max_;
  return true;
}

void Decomposition::average_disks(solver::SolverBodies& bodies, double& glue) {
  const std::size_t nq = neighbours_.size();
  // Copies -> owners: fixed sizes known from the plan.
  // Buffers sized once per step in build_interface; no allocation per sweep.
  auto& up = up_;
  auto& from_copies = from_copies_;
  auto& req = requests_;
  req.clear();
  for (std::size_t q = 0; q < nq; ++q) {
    if (!from_copies[q].empty()) {
      req.emplace_back();
      MPI_Irecv(from_copies[q].data(), static_cast<int>(from_copies[q].size()), MPI_DOUBLE,
                neighbours_[q], kTagUp, comm_, &req.back());
    }
  }
  for (std::size_t q = 0; q < nq; ++q) {
    up[q].clear();
    for (Index k : copies_to_owner_[q]) {
      up[q].push_back(bodies.v[k].x());
      up[q].push_back(bodies.v[k].y());
      up[q].push_back(bodies.w[k]);
    }
    if (!up[q].empty()) {
      req.emplace_back();
      MPI_Isend(up[q].data(), static_cast<int>(up[q].size()), MPI_DOUBLE, neighbours_[q], kTagUp,
                comm_, &req.back());
    }
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  req.clear();

  // Owners: sum the copies (own first, then neighbours in rank order), average, gluing error.
  const std::vector<Index>& shared = shared_;
  std::vector<Vec2>& sum_v = sum_v_;
  std::vector<Real>& sum_w = sum_w_;
  for (std::size_t a = 0; a < shared.size(); ++a) {
    sum_v[a] = bodies.v[shared[a]];
    sum_w[a] = bodies.w[shared[a]];
  }
  for (std::size_t q = 0; q < nq; ++q)
    for (std::size_t a = 0; a < owned_shared_[q].size(); ++a) {
      const Index s = shared_slot_[q][a];
      sum_v[s] += Vec2(from_copies[q][3 * a], from_copies[q][3 * a + 1]);
      sum_w[s] += from_copies[q][3 * a + 2];
    }
  std::vector<Vec2>& mean_v = mean_v_;
  std::vector<Real>& mean_w = mean_w_;
  for (std::size_t a = 0; a < shared.size(); ++a) {
    const Index k = shared[a];
    const Real m = multiplicity_[k];
    mean_v[a] = sum_v[a] / m;
    mean_w[a] = sum_w[a] / m;
    glue += copy_mass_[k] * (bodies.v[k] - mean_v[a]).squaredNorm() +
            copy_inertia_[k] * (bodies.w[k] - mean_w[a]) * (bodies.w[k] - mean_w[a]);
  }
  for (std::size_t q = 0; q < nq; ++q)
    for (std::size_t a = 0; a < owned_shared_[q].size(); ++a) {
      const Index k = owned_shared_[q][a];
      const Index s = shared_slot_[q][a];
      const Vec2 vc(from_copies[q][3 * a], from_copies[q][3 * a + 1]);
      const Real wc = from_copies[q][3 * a + 2];
      glue += copy_mass_[k] * (vc - mean_v[s]).squaredNorm() +
              copy_inertia_[k] * (wc - mean_w[s]) * (wc - mean_w[s]);
    }
  for (std::size_t a = 0; a < shared.size(); ++a) {
    bodies.v[shared[a]] = mean_v[a];
    bodies.w[shared[a]] = mean_w[a];
  }

  // Owners -> copies: the averages.
  auto& down = down_;
  auto& to_copies = to_copies_;
  for (std::size_t q = 0; q < nq; ++q) {
    if (!to_copies[q].empty()) {
      req.emplace_back();
      MPI_Irecv(to_copies[q].data(), static_cast<int>(to_copies[q].size()), MPI_DOUBLE,
                neighbours_[q], kTagDown, comm_, &req.back());
    }
  }
  for (std::size_t q = 0; q < nq; ++q) {
    down[q].clear();
    for (std::size_t a = 0; a < owned_shared_[q].size(); ++a) {
      const Index s = shared_slot_[q][a];
      down[q].push_back(mean_v[s].x());
      down[q].push_back(mean_v[s].y());
      down[q].push_back(mean_w[s]);
    }
    if (!down[q].empty()) {
      req.emplace_back();
      MPI_Isend(down[q].data(), static_cast<int>(down[q].size()), MPI_DOUBLE, neighbours_[q],
                kTagDown, comm_, &req.back());
    }
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  for (std::size_t q = 0; q < nq; ++q)
    for (std::size_t a = 0; a < copies_to_owner_[q].size(); ++a) {
      const Index k = copies_to_owner_[q][a];
      bodies.v[k] = Vec2(to_copies[q][3 * a], to_copies[q][3 * a + 1]);
      bodies.w[k] = to_copies[q][3 * a + 2];
    }
}

namespace {

/// The reduction of Decomposition::sum_and_max: values[0] holds the count of sums (the same
/// on every rank), the sums follow, then the maxima.
void sum_then_max(void* in, void* inout, int* len, MPI_Datatype*) {
  const double* a = static_cast<const double*>(in);
  double* b = static_cast<double*>(inout);
  const int n_sum = static_cast<int>(a[0]);
  for (int k = 1; k <= n_sum; ++k) b[k] += a[k];
  for (int k = n_sum + 1; k < *len; ++k) b[k] = std::max(b[k], a[k]);
}

}  // namespace

void Decomposition::sum_and_max(std::vector<double>& sums, std::vector<double>& maxima) {
  static MPI_Op op = MPI_OP_NULL;  // created once, kept to the end of the process
  if (op == MPI_OP_NULL) MPI_Op_create(&sum_then_max, /*commute=*/1, &op);
  std::vector<double> all;
  all.reserve(1 + sums.size() + maxima.size());
  all.push_back(static_cast<double>(sums.size()));
  all.insert(all.end(), sums.begin(), sums.end());
  all.insert(all.end(), maxima.begin(), maxima.end());
  MPI_Allreduce(MPI_IN_PLACE, all.data(), static_cast<int>(all.size()), MPI_DOUBLE, op, comm_);
  const auto mid = all.begin() + 1 + static_cast<std::ptrdiff_t>(sums.size());
  std::copy(all.begin() + 1, mid, sums.begin());
  std::copy(mid, all.end(), maxima.begin());
}

void Decomposition::end_step(solver::Simulation& sim, std::vector<double>& sums,
                             std::vector<double>& maxima) {
  ++steps_;
  speed_max_fresh_ = false;  // the velocities have changed: the next begin_step finds it anew
  // One reduction: the simulation's observables and whether a disk jumped past the
  // neighbours (then every rank migrates by the general path).
  maxima.push_back(find_destinations(sim) ? 1.0 : 0.0);
  sum_and_max(sums, maxima);
  const bool far = maxima.back() != 0;
  maxima.pop_back();
  migrate(sim, far, true);
  if (steps_ % settings_.check_every == 0) {
    // Load: 1 + contacts per owned disk, the sweep's cost.
    double load = static_cast<double>(sim.disks().n_local()) + 2.0 * sim.contacts().size();
    last_imbalance_ = imbalance(load, comm_);
    std::ostringstream os;
    os << "step " << sim.step_index() << ": load imbalance " << last_imbalance_;
    if (last_imbalance_ > settings_.imbalance_threshold) {
      repartition(sim, false);
      ++repartitions_;
      os << " > " << settings_.imbalance_threshold << ": repartitioned (" << repartitions_
         << " so far)";
      log::info(os.str());
    } else {
      log::debug(os.str());
    }
  }
}

void Decomposition::begin_step(solver::Simulation& sim) {
  build_ghosts(sim);
}

namespace {

/// The saved decomposition's layout, for checkpoint() and skip_checkpoint() alike.
void io_decomposition(core::Archive& ar, int& size, std::vector<Box>& boxes,
                      std::int64_t& repartitions, std::int64_t& steps, Real& imbalance) {
  ar.tag("decomposition");
  std::uint64_t n = boxes.size();
  ar(size, n);
  ar.expect(n * 4 * sizeof(Real));
  if (ar.loading()) boxes.assign(static_cast<std::size_t>(n), Box{Vec2::Zero(), Vec2::Zero()});
  for (Box& b : boxes) ar(b.lo, b.hi);
  ar(repartitions, steps, imbalance);
}

}  // namespace

void Decomposition::checkpoint(core::Archive& ar) {
  int size = size_;
  std::vector<Box> boxes = partition_.boxes;
  std::int64_t repartitions = repartitions_, steps = steps_;
  Real imbalance = last_imbalance_;
  io_decomposition(ar, size, boxes, repartitions, steps, imbalance);
  if (!ar.loading()) return;
  if (size != size_)
    throw RuntimeError("checkpoint: written by " + std::to_string(size) + " ranks, read by " +
                       std::to_string(size_));
  partition_.boxes = std::move(boxes);
  repartitions_ = repartitions;
  steps_ = steps;
  last_imbalance_ = imbalance;
}

void Decomposition::skip_checkpoint(core::Archive& ar) {
  int size = 0;
  std::vector<Box> boxes;
  std::int64_t repartitions = 0, steps = 0;
  Real imbalance = 0;
  io_decomposition(ar, size, boxes, repartitions, steps, imbalance);
}

void Decomposition::adopt(solver::Simulation& sim) {
  bodies::DiskStore& d = sim.disks();
  d.clear_ghosts();
  std::vector<char> keep(d.n_local());
  for (Index k = 0; k < d.n_local(); ++k) keep[k] = (d.global_id()[k] % size_) == rank_;
  d.keep_owned(keep);
  sim.reattach_contacts();  // the contacts of the kept disks, which migrate moves with them
  repartition(sim, false);
  build_ghosts(sim);
}

std::int64_t Decomposition::n_interface_owned() const {
  return static_cast<std::int64_t>(shared_.size());
}

}  // namespace talus::domain
