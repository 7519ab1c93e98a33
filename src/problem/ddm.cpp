#include "talus/problem/ddm.hpp"

#include "talus/core/error.hpp"
#include "talus/domain/partition.hpp"

namespace talus::problem {

using contacts::ContactSolve;

ProblemDdm::ProblemDdm(const ContactProblem& p, const std::vector<ContactSolve>& warm,
                       parallel::Comm comm)
    : comm_(comm) {
  rank_ = parallel::rank(comm_);
  size_ = parallel::size(comm_);
  TALUS_REQUIRE(warm.size() == p.n_contacts(), "ProblemDdm: one warm start per contact");
  const auto n = static_cast<std::size_t>(p.n_disks);
  const std::size_t nb = p.n_bodies();
  // Partition the disks as a run does: each rank passes a share (round robin).
  std::vector<Real> load(n, 1.0);
  for (const ContactSolve& c : p.contacts) {
    load[static_cast<std::size_t>(c.i)] += 1;
    if (static_cast<std::size_t>(c.j) < n) load[static_cast<std::size_t>(c.j)] += 1;
  }
  std::vector<Vec2> pts;
  std::vector<Real> wts;
  for (std::size_t k = static_cast<std::size_t>(rank_); k < n;
       k += static_cast<std::size_t>(size_)) {
    pts.push_back(p.position[k]);
    wts.push_back(load[k]);
  }
  const domain::Partition part = domain::recursive_bisection(pts, wts, comm_);
  touched_.assign(nb, 0);
  for (std::size_t k = 0; k < p.n_contacts(); ++k) {
    const ContactSolve& c = p.contacts[k];
    if (part.owner_of(p.position[static_cast<std::size_t>(c.i)]) != rank_) continue;
    ids_.push_back(k);
    contacts_.push_back(warm[k]);
    touched_[static_cast<std::size_t>(c.i)] = 1;
    touched_[static_cast<std::size_t>(c.j)] = 1;
  }
  // Multiplicities and the rank that counts each body (the lowest touching one).
  multiplicity_.assign(nb, 0);
  std::vector<int> first(nb, size_);
  for (std::size_t b = 0; b < nb; ++b) {
    multiplicity_[b] = touched_[b];
    if (touched_[b]) first[b] = rank_;
  }
  parallel::sum_in_place(multiplicity_.data(), static_cast<int>(nb), comm_);
  parallel::min_in_place(first.data(), static_cast<int>(nb), comm_);
  counted_.assign(nb, 0);
  for (std::size_t b = 0; b < nb; ++b)
    counted_[b] = static_cast<char>(first[b] == rank_ || (first[b] == size_ && rank_ == 0));
  bodies_ = p.free;
  for (std::size_t b = 0; b < nb; ++b) {
    if (multiplicity_[b] < 2) continue;
    interface_.push_back(static_cast<Index>(b));
    bodies_.inv_mass[b] *= multiplicity_[b];
    bodies_.inv_inertia[b] *= multiplicity_[b];
  }
  for (ContactSolve& c : contacts_)
    solver::set_delassus_block(c, bodies_.inv_mass[c.i], bodies_.inv_mass[c.j],
                               bodies_.inv_inertia[c.i], bodies_.inv_inertia[c.j]);
  buffer_.resize(3 * interface_.size());
  free_v_ = p.free.v;
  free_w_ = p.free.w;
  // Start velocities: each copy gets its contacts' share, then the copies are glued.
  rebuild_bodies();
}

void ProblemDdm::rebuild_bodies() {
  bodies_.v = free_v_;
  bodies_.w = free_w_;
  solver::Nlgs::apply_impulses(contacts_, bodies_);
  double glue = 0;
  average_interface(bodies_, glue);
}

std::vector<ContactSolve> ProblemDdm::gather_contacts(const ContactProblem& p) {
  std::vector<double> r(3 * p.n_contacts(), 0.0);
  for (std::size_t q = 0; q < ids_.size(); ++q) {
    r[3 * ids_[q]] = contacts_[q].rn;
    r[3 * ids_[q] + 1] = contacts_[q].rt;
    r[3 * ids_[q] + 2] = contacts_[q].rs;
  }
  parallel::sum_in_place(r.data(), static_cast<int>(r.size()), comm_);
  std::vector<ContactSolve> out = p.contacts;
  for (std::size_t k = 0; k < out.size(); ++k) {
    out[k].rn = r[3 * k];
    out[k].rt = r[3 * k + 1];
    out[k].rs = r[3 * k + 2];
  }
  return out;
}

void ProblemDdm::sum(double* values, int n) {
  parallel::sum_in_place(values, n, comm_);
}

void ProblemDdm::max(double* values, int n) {
  parallel::max_in_place(values, n, comm_);
}

void ProblemDdm::gather(std::vector<GlobalId>& ids) {
  parallel::all_gather(ids, comm_);
}

void ProblemDdm::begin_step(solver::Simulation&) {
  throw RuntimeError("ProblemDdm couples the sweeps of a saved problem, not a time step");
}
void ProblemDdm::build_interface(const solver::Simulation&, solver::SolverBodies&) {
  throw RuntimeError("ProblemDdm couples the sweeps of a saved problem, not a time step");
}
void ProblemDdm::end_step(solver::Simulation&, std::vector<double>&, std::vector<double>&) {
  throw RuntimeError("ProblemDdm couples the sweeps of a saved problem, not a time step");
}

void ProblemDdm::average_interface(solver::SolverBodies& bodies, double& glue) {
  if (size_ == 1) return;
  for (std::size_t a = 0; a < interface_.size(); ++a) {
    const auto b = static_cast<std::size_t>(interface_[a]);
    const bool mine = touched_[b] != 0;
    buffer_[3 * a] = mine ? bodies.v[b].x() : 0.0;
    buffer_[3 * a + 1] = mine ? bodies.v[b].y() : 0.0;
    buffer_[3 * a + 2] = mine ? bodies.w[b] : 0.0;
  }
  parallel::sum_in_place(buffer_.data(), static_cast<int>(buffer_.size()), comm_);
  for (std::size_t a = 0; a < interface_.size(); ++a) {
    const auto b = static_cast<std::size_t>(interface_[a]);
    if (!touched_[b]) continue;
    const Real m = multiplicity_[b];
    const Vec2 mean(buffer_[3 * a] / m, buffer_[3 * a + 1] / m);
    const Real wmean = buffer_[3 * a + 2] / m;
    // Copy masses: the split ones (1 / split inverse mass), per moving axis.
    for (int ax = 0; ax < 2; ++ax)
      if (bodies.inv_mass[b][ax] > 0) {
        const Real d = bodies.v[b][ax] - mean[ax];
        glue += d * d / bodies.inv_mass[b][ax];
      }
    if (bodies.inv_inertia[b] > 0) {
      const Real d = bodies.w[b] - wmean;
      glue += d * d / bodies.inv_inertia[b];
    }
    bodies.v[b] = mean;
    bodies.w[b] = wmean;
  }
}

}  // namespace talus::problem
