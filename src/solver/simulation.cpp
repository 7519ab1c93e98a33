#include "talus/solver/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/detection/cell_list.hpp"
#include "talus/geometry/z_order.hpp"
#include "talus/laws/cement_bond.hpp"
#include "talus/laws/membrane_link.hpp"
#include "talus/laws/registry.hpp"
#include "talus/laws/restitution.hpp"
#include "talus/solver/delassus.hpp"

namespace talus::solver {

using contacts::BondState;
using contacts::ContactInfo;
using contacts::ContactKey;
using contacts::ContactSolve;

namespace {

KernelFeatures features_of(const contacts::LawTable& laws, const std::vector<bodies::Wall>& walls) {
  // The law parts the scene's pair laws use (laws/registry.hpp) and the walls.
  const unsigned used = laws.features();
  KernelFeatures f;
  f.rolling = (used & laws::kRollingRow) != 0;
  f.cohesion = (used & laws::kAdhesion) != 0;
  f.impacts = (used & laws::kImpacts) != 0;
  for (const auto& w : walls) {
    const Vec2 im = w.inverse_mass();
    if (im.x() != im.y()) f.coupled = true;
  }
  return f;
}

/// box.minimum_image(d), the same value without a call to std::round for a difference that is
/// already the nearest image (see detection::minimum_image_x).
/// Built from scalars: writing one lane of the vector and then reading it whole stalled the
/// store forwarding (a fifth of the step outside the solve in the end-of-step overlap loop).
inline Vec2 min_image(const geometry::PeriodicBox& box, const Vec2& d) {
  const Real dx = box.periodic() ? detection::minimum_image_x(d.x(), box.length()) : d.x();
  return Vec2(dx, d.y());
}

/// Position of disk j's image nearest to disk i: x_i - branch.
/// A contact's constants of the step (the law parts' derive, or a link's) into its record.
inline void set_terms(ContactSolve& c, const laws::StepTerms& terms) {
  c.shift_n = terms.shift_n;
  c.shift_t = terms.shift_t;
  c.shift_r = terms.shift_r;
  c.mu = terms.mu;
  c.mu_r_l = terms.mu_r_l;
  c.na = terms.na;
}

struct Geometry {
  Vec2 n;       // unit normal from j to i
  Real gap;     // m
  Vec2 branch;  // x_i - x_j (image), m; for walls x_i - closest point
  Vec2 point;   // contact point, m
};

}  // namespace

Simulation::Simulation(bodies::DiskStore disks, std::vector<bodies::Wall> walls,
                       contacts::LawTable laws, geometry::PeriodicBox box, StepSettings step,
                       NlgsSettings nlgs)
    : disks_(std::move(disks)),
      walls_(std::move(walls)),
      laws_(std::move(laws)),
      box_(box),
      step_settings_(step),
      nlgs_(nlgs, features_of(laws_, walls_)),
      apgd_(apgd_settings(nlgs), features_of(laws_, walls_)) {
  TALUS_REQUIRE(step_settings_.dt > 0, "time step must be > 0");
  TALUS_REQUIRE(step_settings_.theta >= 0.5 && step_settings_.theta <= 1.0,
                "theta must be in [0.5, 1]");
  TALUS_REQUIRE(step_settings_.alert_distance > 0, "alert distance must be > 0");
  for (Index k = 0; k < disks_.n_local(); ++k) box_.wrap(disks_.position()[k]);
  verlet_.set_skin(step_settings_.detection_skin);
}

std::pair<Vec2, Vec2> Simulation::extent() const {
  Vec2 lo = Vec2::Constant(std::numeric_limits<Real>::infinity()), hi = -lo;
  for (Index k = 0; k < disks_.n_local(); ++k) {
    const Real r = disks_.radius()[k];
    lo = lo.cwiseMin(disks_.position()[k] - Vec2(r, r));
    hi = hi.cwiseMax(disks_.position()[k] + Vec2(r, r));
  }
  for (const bodies::Wall& w : walls_)
    for (int s = 0; s < w.n_segments(); ++s) {
      const bodies::Segment seg = w.segment(s);
      lo = lo.cwiseMin(seg.a).cwiseMin(seg.b);
      hi = hi.cwiseMax(seg.a).cwiseMax(seg.b);
    }
  return {lo, hi};
}

void Simulation::start_force_window() {
  for (ContactInfo& c : contacts_.info()) c.window_rn = c.window_rt = c.window_rs = 0;
  window_steps_ = 0;
}

void Simulation::refresh_kernel() {
  nlgs_.set_features(features_of(laws_, walls_));
  apgd_.set_features(features_of(laws_, walls_));
}

void Simulation::set_laws(contacts::LawTable laws) {
  TALUS_REQUIRE(
      laws.n_materials() == laws_.n_materials(),
      "set_laws: " << laws.n_materials() << " materials, the run has " << laws_.n_materials());
  laws_ = std::move(laws);
  refresh_kernel();
}

int Simulation::wall_index(std::string_view name) const {
  for (std::size_t k = 0; k < walls_.size(); ++k)
    if (walls_[k].name() == name) return static_cast<int>(k);
  throw RuntimeError("no wall named '" + std::string(name) + "'");
}

void Simulation::set_wall_drive(int index, int axis, const bodies::AxisDrive& drive) {
  TALUS_REQUIRE(index >= 0 && index < static_cast<int>(walls_.size()), "no wall " << index);
  walls_[static_cast<std::size_t>(index)].set_drive(axis, drive);
  refresh_kernel();
}

std::int64_t Simulation::add_links(const std::vector<std::pair<GlobalId, GlobalId>>& pairs,
                                   Real gap_fraction, Real stretch) {
  TALUS_REQUIRE(stretch >= 0, "membrane link stretch must be >= 0");
  link_gap_fraction_ = std::max(link_gap_fraction_, gap_fraction + stretch);
  if (coupling_) coupling_->begin_step(*this);  // ghosts reach bond_reach, links included
  Real r_max = 0;
  for (Index k = 0; k < disks_.size(); ++k) r_max = std::max(r_max, disks_.radius()[k]);
  if (coupling_) coupling_->max(&r_max, 1);
  min_detection_ = 2 * r_max * gap_fraction * (1 + 1e-9);
  prepare_bodies();
  update_contacts();
  min_detection_ = 0;
  std::vector<ContactKey> keys;
  keys.reserve(pairs.size());
  for (const auto& [a, b] : pairs) keys.push_back(ContactKey{std::min(a, b), std::max(a, b)});
  std::sort(keys.begin(), keys.end());
  std::int64_t linked = 0;
  for (auto& c : contacts_.info()) {
    if (c.wall >= 0 || !std::binary_search(keys.begin(), keys.end(), c.key)) continue;
    c.bond = BondState::link;
    c.bond_data = contacts::Bond{};
    c.bond_data.gap0 = laws::MembraneLink::length(c.gap, stretch, c.lever);
    ++linked;
  }
  has_links_ = true;
  refresh_kernel();
  return linked;
}

std::int64_t Simulation::anchor_to_walls(const std::vector<std::pair<GlobalId, int>>& disk_wall) {
  if (coupling_) coupling_->begin_step(*this);
  prepare_bodies();
  update_contacts();
  std::int64_t anchored = 0;
  for (auto& c : contacts_.info()) {
    if (c.wall < 0) continue;
    for (const auto& [g, w] : disk_wall) {
      if (c.key.a != g || c.wall != w) continue;
      c.bond = BondState::link;
      c.bond_data = contacts::Bond{};
      c.bond_data.gap0 = laws::MembraneLink::length(c.gap);
      ++anchored;
    }
  }
  has_links_ = true;
  refresh_kernel();
  return anchored;
}

std::int64_t Simulation::create_bonds(const std::vector<GlobalId>& excluded) {
  std::vector<GlobalId> skip = excluded;
  std::sort(skip.begin(), skip.end());
  const auto skipped = [&](GlobalId g) { return std::binary_search(skip.begin(), skip.end(), g); };
  if (coupling_) coupling_->begin_step(*this);
  prepare_bodies();
  update_contacts();
  std::int64_t created = 0;
  auto& info = contacts_.info();
  auto& solve = contacts_.solve();
  for (std::size_t k = 0; k < info.size(); ++k) {
    ContactInfo& c = info[k];
    const contacts::PairLaw& law = laws_.at_index(c.law);
    if (c.bond != BondState::none || !laws::CementBond::creates(law, c.gap, c.lever)) continue;
    if (skipped(c.key.a) || (c.wall < 0 && skipped(c.key.b))) continue;
    c.bond = BondState::intact;
    const Index i = solve[k].i;
    c.bond_data = contacts::Bond{};
    c.bond_data.gap0 = c.gap;
    c.bond_data.point_i = rotate(c.point - disks_.position()[i], -disks_.angle()[i]);
    if (c.wall >= 0) {
      c.bond_data.point_j = c.point - walls_[c.wall].displacement();
    } else {
      const Index j = solve[k].j;
      const Vec2 xj = disks_.position()[i] - c.branch;
      c.bond_data.point_j = rotate(c.point - xj, -disks_.angle()[j]);
    }
    ++created;
  }
  return created;
}

Real Simulation::detection_distance_for(Real v_max) const {
  const Real dt = step_settings_.dt;
  const Real reach = 2 * dt * (v_max + dt * step_settings_.gravity.norm());
  return std::max(step_settings_.alert_distance, 1.1 * reach);
}

Real Simulation::bond_reach(Real r_max) const {
  return 2 * r_max * std::max(laws_.bond_reach_fraction(), link_gap_fraction_);
}

void Simulation::update_contacts() {
  const Index n_disks = disks_.size();
  // Disks that move more than the alert distance in one step could cross into contact
  // unseen: widen the detection distance for this step to what the fastest pair can close
  // (candidates that do not close are inactive thanks to the gap prediction).
  // The largest |v| as the root of the largest |v|^2: the same value (the square root is
  // correctly rounded, so monotonic), one root instead of one per disk.
  Real v2_max = 0;
  for (Index k = 0; k < n_disks; ++k) v2_max = std::max(v2_max, v_minus_[k].squaredNorm());
  for (const auto& w : walls_) v2_max = std::max(v2_max, w.velocity().squaredNorm());
  Real v_max = std::sqrt(v2_max);
  // In a parallel run the ghosts' reach, just before, took the same maximum over the ranks.
  if (coupling_ && !coupling_->take_speed_max(v_max)) coupling_->max(&v_max, 1);
  const Real alert = std::max(detection_distance_for(v_max), min_detection_);
  detection_distance_ = alert;
  // The candidates are reused while the same disks (owned, then ghosts) sit at the same local
  // indices and none has moved far enough (VerletPairs checks both): in a parallel run the
  // ghosts are exchanged every step, in the same order while the same disks are in the ghost
  // layer, so the reuse holds between changes of that layer or of the owners. The same pairs.
  verlet_.find_pairs(cells_, disks_, n_disks, box_, alert, pairs_);
  cells_.find_wall_pairs(disks_, n_disks, walls_, box_, alert, wall_pairs_, verlet_.moved());

  // Previous contacts, found by key for the warm start and the bonds. The candidates come in
  // the order of the last step's list but for the contacts that appeared or went, so the
  // contact after the last one found is tried first; a hash table of the keys, built at the
  // first miss, answers the others (the sort and binary searches this replaces were a third
  // of a step's work outside the sweeps). Look-ups only: the result does not depend on the
  // path. The two lists swap their buffers every step, so no step allocates.
  std::swap(prev_contacts_, contacts_);
  contacts_.clear();
  const contacts::ContactList& prev = prev_contacts_;
  bool indexed = false;
  std::size_t next = 0;
  std::vector<char>& matched = prev_matched_;
  matched.assign(prev.size(), 0);
  auto find_prev = [&](const ContactKey& key) -> std::ptrdiff_t {
    if (next < prev.size() && prev.info()[next].key == key)
      return static_cast<std::ptrdiff_t>(next++);
    if (!indexed) {
      prev_index_.build_from(prev.info());
      indexed = true;
    }
    const std::ptrdiff_t k = prev_index_.find(key);
    if (k >= 0) next = static_cast<std::size_t>(k) + 1;
    return k;
  };

  const auto& gid = disks_.global_id();
  const auto& x = disks_.position();
  const auto& r = disks_.radius();
  auto& solve = contacts_.solve();
  auto& info = contacts_.info();
  solve.reserve(pairs_.size() + wall_pairs_.size());
  info.reserve(pairs_.size() + wall_pairs_.size());

  auto add = [&](Index i, Index j_body, Index wall, Index piece, const Geometry& g) {
    // Filled on the stack, then appended: value-initialising the records in place cost more
    // than the copy (a `rep stos` into lines the list has not touched for a step).
    ContactInfo ci;
    ContactSolve cs;
    const Index di = i;
    ci.wall = wall;
    ci.piece = piece;
    ci.gap = g.gap;
    ci.branch = g.branch;
    ci.point = g.point;
    cs.i = di;
    cs.j = j_body;
    cs.n = g.n;
    cs.ri = r[di];
    int mat_j;
    if (wall >= 0) {
      ci.key = ContactKey{gid[di], contacts::wall_key(wall, piece)};
      cs.rj = 0;
      ci.lever = r[di];
      mat_j = walls_[wall].material();
    } else {
      ci.key = ContactKey{gid[di], gid[j_body]};
      cs.rj = r[j_body];
      ci.lever = r[di] + r[j_body];
      mat_j = disks_.material()[j_body];
    }
    ci.law = laws_.index(disks_.material()[di], mat_j);
    const std::ptrdiff_t p = find_prev(ci.key);
    if (p >= 0) {
      matched[p] = 1;
      const ContactSolve& ps = prev.solve()[p];
      cs.rn = ps.rn;
      cs.rt = ps.rt;
      cs.rs = ps.rs;
      ci.bond = prev.info()[p].bond;
      ci.bond_data = prev.info()[p].bond_data;
      ci.window_rn = prev.info()[p].window_rn;
      ci.window_rt = prev.info()[p].window_rt;
      ci.window_rs = prev.info()[p].window_rs;
    }
    info.push_back(ci);
    solve.push_back(cs);
  };

  const Index n_owned = disks_.n_local();
  for (const auto& p : pairs_) {
    // Orient by global id so that the key and the sign conventions do not depend on the rank.
    Index i = p.i, j = p.j;
    Vec2 branch = p.branch;
    if (gid[i] > gid[j]) {
      std::swap(i, j);
      branch = -branch;
    }
    if (i >= n_owned) continue;  // owned by the rank that owns disk i
    const Real dist = branch.norm();
    Geometry g;
    g.n = branch / dist;
    g.gap = dist - r[i] - r[j];
    g.branch = branch;
    g.point = x[i] - branch + (r[j] + 0.5 * g.gap) * g.n;
    add(i, j, -1, 0, g);
  }
  for (const auto& p : wall_pairs_) {
    if (p.disk >= n_owned) continue;
    Geometry g;
    g.n = p.normal;
    g.gap = p.distance - r[p.disk];
    g.branch = x[p.disk] - p.closest;
    g.point = p.closest + 0.5 * g.gap * g.n;
    add(p.disk, n_disks + p.wall, p.wall, p.piece, g);
  }
  // Intact bonds beyond the alert distance stay in the problem until they break. Local
  // indices change when disks migrate, so the bodies are found again from the key.
  std::vector<std::pair<GlobalId, Index>> by_gid;
  auto local_of = [&](GlobalId g) -> Index {
    if (by_gid.empty()) {
      by_gid.reserve(n_disks);
      for (Index k = 0; k < n_disks; ++k) by_gid.emplace_back(gid[k], k);
      std::sort(by_gid.begin(), by_gid.end());
    }
    auto it = std::lower_bound(by_gid.begin(), by_gid.end(), std::pair<GlobalId, Index>{g, -1});
    return (it != by_gid.end() && it->first == g) ? it->second : -1;
  };
  for (std::size_t k = 0; k < prev.size(); ++k) {
    if (matched[k] || !contacts::is_held(prev.info()[k].bond)) continue;
    const ContactInfo& pi = prev.info()[k];
    ContactSolve ps = prev.solve()[k];
    ps.i = local_of(pi.key.a);
    ps.j = pi.wall >= 0 ? n_disks + pi.wall : local_of(pi.key.b);
    if (ps.i < 0 || ps.i >= n_owned || ps.j < 0) {
      // The partner is beyond the ghost layer: separated by far more than the ellipse.
      ++broken_tension_;
      continue;
    }
    Geometry g;
    if (pi.wall >= 0) {
      Real t;
      const Vec2 q = bodies::closest_point(walls_[pi.wall], pi.piece, x[ps.i], box_, t);
      g.branch = x[ps.i] - q;
      const Real dist = g.branch.norm();
      g.n = g.branch / dist;
      g.gap = dist - r[ps.i];
      g.point = q + 0.5 * g.gap * g.n;
      // Keep the old (disk, wall) orientation; j is the wall body.
      add(ps.i, n_disks + pi.wall, pi.wall, pi.piece, g);
    } else {
      const Vec2 branch = min_image(box_, x[ps.i] - x[ps.j]);
      const Real dist = branch.norm();
      g.n = branch / dist;
      g.gap = dist - r[ps.i] - r[ps.j];
      g.branch = branch;
      g.point = x[ps.i] - branch + (r[ps.j] + 0.5 * g.gap) * g.n;
      add(ps.i, ps.j, -1, 0, g);
    }
  }
}

void Simulation::build_local_blocks() {
  const Real dt = step_settings_.dt, theta = step_settings_.theta;
  auto& solve = contacts_.solve();
  auto& info = contacts_.info();
  // Local Delassus blocks, formal-velocity shifts and thresholds (need v at the step start).
  for (std::size_t k = 0; k < solve.size(); ++k) {
    ContactSolve& c = solve[k];
    ContactInfo& ci = info[k];
    const contacts::PairLaw& law = laws_.at_index(ci.law);
    // Velocities at the start of the step (v_minus_ holds them).
    const Vec2 dv = v_minus_[c.i] - v_minus_[c.j];
    const Real un = dv.dot(c.n);
    const Real g_star = ci.gap + (1 - theta) * dt * un;
    laws::StepInput in;
    in.dt = dt;
    in.theta = theta;
    in.lever = ci.lever;
    in.un = un;
    in.g_star = g_star;
    if (ci.bond == BondState::link && laws::MembraneLink::taut(g_star, ci.bond_data.gap0)) {
      // A membrane link nearer its length than contact: the rope of laws/membrane_link.hpp,
      // solved along the turned normal and turned back after the solve (unflip_links).
      c.n = -c.n;
      c.rn = laws::MembraneLink::taut_warm_start(c.rn);
      c.rt = 0;
      c.rs = 0;
      set_delassus_block(c, bodies_.inv_mass[c.i], bodies_.inv_mass[c.j], bodies_.inv_inertia[c.i],
                         bodies_.inv_inertia[c.j]);
      set_terms(c, laws::MembraneLink::taut_terms(in, ci.bond_data.gap0));
      continue;
    }
    const Vec2 t = perp_cw(c.n);
    set_delassus_block(c, bodies_.inv_mass[c.i], bodies_.inv_mass[c.j], bodies_.inv_inertia[c.i],
                       bodies_.inv_inertia[c.j]);
    in.ut = dv.dot(t) + c.ri * w_minus_[c.i] + c.rj * w_minus_[c.j];
    in.ur = w_minus_[c.i] - w_minus_[c.j];
    // A slack membrane link is an ordinary unbonded contact of its law. The gap prediction
    // holds for bonded contacts too: a cement bridge across an open gap pulls (N = -Na while
    // the gap stays open) but pushes only once the gap has closed.
    in.bonded = ci.bond == BondState::intact;
    if (ci.bond == BondState::link) c.rn = laws::MembraneLink::slack_warm_start(c.rn);
    set_terms(c, laws::derive(law, in));
    if (!(c.wnn > 0)) {
      std::ostringstream os;
      os << "contact " << ci.key.a << "-" << ci.key.b
         << " joins two bodies that cannot move (W_nn = 0)";
      throw RuntimeError(os.str());
    }
  }
}

void Simulation::prepare_impacts() {
  // Newton's impact law at the moment of contact (laws::Restitution::impact) for a contact
  // that is open at the start of the step (gap g > 0) with rho_n > 0; a from the free
  // velocities. No adhesion across an open gap.
  const Real dt = step_settings_.dt, theta = step_settings_.theta;
  auto& solve = contacts_.solve();
  const auto& info = contacts_.info();
  for (std::size_t k = 0; k < solve.size(); ++k) {
    ContactSolve& c = solve[k];
    const ContactInfo& ci = info[k];
    c.open_shift = -std::numeric_limits<Real>::infinity();
    const contacts::PairLaw& law = laws_.at_index(ci.law);
    if (!laws::Restitution::impacts(law) || !(ci.gap > 0) || contacts::is_held(ci.bond)) continue;
    const Real u0 = (v_minus_[c.i] - v_minus_[c.j]).dot(c.n);
    const Real a = ((bodies_.v[c.i] - bodies_.v[c.j]).dot(c.n) - u0) / dt;
    const laws::Restitution::Impact impact =
        laws::Restitution::impact(law, ci.gap, u0, a, dt, theta);
    c.shift_n = impact.shift_n;
    c.open_shift = impact.open_shift;
    c.na = 0;
  }
}

void Simulation::prepare_bodies() {
  const Index n_disks = disks_.size();
  const Index n_bodies = n_disks + static_cast<Index>(walls_.size());
  // Start-of-step velocities and inverse masses of all bodies.
  bodies_.resize(n_bodies);
  v_minus_.resize(n_bodies);
  w_minus_.resize(n_bodies);
  for (Index k = 0; k < n_disks; ++k) {
    v_minus_[k] = disks_.velocity()[k];
    w_minus_[k] = disks_.omega()[k];
    bodies_.inv_mass[k] = Vec2::Constant(1.0 / disks_.mass()[k]);
    bodies_.inv_inertia[k] = 1.0 / disks_.inertia()[k];
  }
  for (Index w = 0; w < static_cast<Index>(walls_.size()); ++w) {
    v_minus_[n_disks + w] = walls_[w].velocity();
    w_minus_[n_disks + w] = 0;
    bodies_.inv_mass[n_disks + w] = walls_[w].inverse_mass();
    bodies_.inv_inertia[n_disks + w] = 0;
  }
}

const StepReport& Simulation::step() {
  const Real dt = step_settings_.dt, theta = step_settings_.theta;
  const Real t_mid = time_ + theta * dt, t_end = time_ + dt;

  // Locality: the disks along a Z-order curve at the steps StepSettings::reorder_every says
  // (a function of the step and the state only, so a restarted run reorders where the
  // uninterrupted one did).
  const std::int64_t every = step_settings_.reorder_every;
  if (every == StepSettings::kReorderAuto) {
    if (step_index_ % StepSettings::kReorderAutoEvery == 0) {
      double n = static_cast<double>(disks_.n_local());
      if (coupling_) coupling_->sum(&n, 1);
      if (n >= static_cast<double>(StepSettings::kReorderAutoDisks)) reorder_disks();
    }
  } else if (every > 0 && step_index_ % every == 0) {
    reorder_disks();
  }

  // The force window of the next windowed contact snapshot starts window_length_ steps
  // before it (set_force_windows).
  if (window_length_ > 1 && window_every_ > 0 &&
      (step_index_ + window_length_) % window_every_ == 0)
    start_force_window();
  if (coupling_) coupling_->begin_step(*this);  // refreshes the ghosts: the count changes
  const Index n_disks = disks_.size();
  prepare_bodies();
  update_contacts();
  // In a parallel run: interface bodies get their split masses before W is built.
  if (coupling_) coupling_->build_interface(*this, bodies_);
  build_local_blocks();

  // Free velocities: v_free = v- + dt M^-1 F_ext(t + theta dt).
  const Vec2 g = step_settings_.gravity;
  for (Index k = 0; k < n_disks; ++k) {
    bodies_.v[k] = v_minus_[k] + dt * (g + disks_.external_force()[k] / disks_.mass()[k]);
    bodies_.w[k] = w_minus_[k] + dt * disks_.external_torque()[k] / disks_.inertia()[k];
  }
  for (Index w = 0; w < static_cast<Index>(walls_.size()); ++w) {
    const bodies::Wall& wall = walls_[w];
    Vec2 v =
        v_minus_[n_disks + w] + dt * wall.inverse_mass().cwiseProduct(wall.external_force(t_mid));
    bodies_.v[n_disks + w] = wall.imposed_velocity(t_end, v);
    bodies_.w[n_disks + w] = 0;
  }
  if (nlgs_.features().impacts) prepare_impacts();
  Nlgs::apply_impulses(contacts_.solve(), bodies_);
  if (coupling_) {
    double glue = 0;  // start the sweeps from glued copies
    coupling_->average_interface(bodies_, glue);
  }

  if (problem_hook_) problem_hook_(*this, contacts_, bodies_);
  report_ = StepReport{};
  if (nlgs_.settings().method == Method::apgd) {
    TALUS_REQUIRE(coupling_ == nullptr, "solver.method = \"apgd\" runs on one rank only");
    report_.solve = apgd_.solve(contacts_, bodies_, step_index_ + 1, nlgs_.counters());
  } else {
    report_.solve = nlgs_.solve(contacts_, bodies_, step_index_ + 1, coupling_);
  }
  unflip_links();

  // Wall reactions: what the disks exert on each wall over the step (N/m), each contact
  // counted once on the rank that owns it; summed over the ranks at the end of the step,
  // with the other observables (nothing in between reads them).
  const std::size_t n_reactions = 2 * walls_.size();
  std::vector<double> sums(n_reactions + 8, 0.0);
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const ContactInfo& ci = contacts_.info()[k];
    if (ci.wall < 0) continue;
    const Vec2 f = contact_force(k);
    sums[2 * ci.wall] -= f.x();
    sums[2 * ci.wall + 1] -= f.y();
  }

  integrate();
  rupture_bonds();
  time_ = t_end;
  ++step_index_;
  ++window_steps_;

  // Observables of the step.
  report_.step = step_index_;
  report_.time = time_;
  report_.n_contacts = static_cast<std::int64_t>(contacts_.size());
  report_.kinetic_energy = disks_.kinetic_energy();
  Real wall_energy = 0;
  for (const auto& w : walls_) {
    const Vec2 im = w.inverse_mass();
    for (int a = 0; a < 2; ++a)
      if (im[a] > 0) wall_energy += 0.5 * w.mass() * w.velocity()[a] * w.velocity()[a];
  }
  Real max_pen = 0;
  for (std::size_t k = 0; k < contacts_.size(); ++k) {
    const ContactSolve& c = contacts_.solve()[k];
    ContactInfo& ci = contacts_.info()[k];
    if (c.rn != 0 || c.rt != 0 || c.rs != 0) ++report_.n_active;
    ci.window_rn += c.rn;
    ci.window_rt += c.rt;
    ci.window_rs += c.rs;
    switch (ci.bond) {
      case BondState::intact:
        ++report_.bonds_intact;
        break;
      case BondState::link:
        ++report_.links;
        break;
      default:
        break;
    }
    // End-of-step gap from the new positions.
    Real gap;
    if (ci.wall >= 0) {
      const bodies::Wall& w = walls_[ci.wall];
      const Vec2 xi = disks_.position()[c.i];
      Real t;
      const Vec2 d = xi - bodies::closest_point(w, ci.piece, xi, box_, t);
      // A line is one-sided: the signed distance along its normal.
      gap = (w.shape() == bodies::Wall::Shape::line ? d.dot(w.line_normal()) : d.norm()) - c.ri;
    } else {
      // Only an overlap can raise the maximum, which starts at 0: the root is taken for the
      // pairs nearer than their radii' sum (with a margin over the squares' rounding), the
      // others' gap is positive. The same maximum, a root for about half the contacts.
      const Real d2 =
          min_image(box_, disks_.position()[c.i] - disks_.position()[c.j]).squaredNorm();
      const Real reach = c.ri + c.rj;
      if (!(d2 < reach * reach * (1 + 1e-12))) continue;
      gap = std::sqrt(d2) - c.ri - c.rj;
    }
    max_pen = std::max(max_pen, -gap);
  }
  report_.max_penetration = max_pen;
  report_.bonds_broken_tension = broken_tension_;
  report_.bonds_broken_sliding = broken_sliding_;
  report_.bonds_broken_rolling = broken_rolling_;
  check_finite();
  if (coupling_) {
    // Global observables: sums over the ranks (each contact and disk counted once), in the
    // coupling's end-of-step reduction.
    double* o = sums.data() + n_reactions;
    o[0] = static_cast<double>(report_.n_contacts);
    o[1] = static_cast<double>(report_.n_active);
    o[2] = report_.kinetic_energy;
    o[3] = static_cast<double>(report_.bonds_intact);
    o[4] = static_cast<double>(report_.bonds_broken_tension);
    o[5] = static_cast<double>(report_.bonds_broken_sliding);
    o[6] = static_cast<double>(report_.bonds_broken_rolling);
    o[7] = static_cast<double>(report_.links);
    std::vector<double> maxima{report_.max_penetration};
    coupling_->end_step(*this, sums, maxima);
    o = sums.data() + n_reactions;
    report_.max_penetration = maxima[0];
    report_.n_contacts = static_cast<std::int64_t>(o[0]);
    report_.n_active = static_cast<std::int64_t>(o[1]);
    report_.kinetic_energy = o[2];
    report_.bonds_intact = static_cast<std::int64_t>(o[3]);
    report_.bonds_broken_tension = static_cast<std::int64_t>(o[4]);
    report_.bonds_broken_sliding = static_cast<std::int64_t>(o[5]);
    report_.bonds_broken_rolling = static_cast<std::int64_t>(o[6]);
    report_.links = static_cast<std::int64_t>(o[7]);
  }
  for (std::size_t w = 0; w < walls_.size(); ++w)
    walls_[w].reaction() = Vec2(sums[2 * w], sums[2 * w + 1]);
  report_.kinetic_energy += wall_energy;  // walls are on every rank: counted once
  return report_;
}

void Simulation::integrate() {
  const Real dt = step_settings_.dt, theta = step_settings_.theta;
  const Index n_disks = disks_.size();
  // Ghosts too: the copies of interface disks hold the glued velocity, so their end-of-step
  // positions equal their owners' and the bond tests see them; the others are refreshed.
  for (Index k = 0; k < disks_.size(); ++k) {
    Vec2& x = disks_.position()[k];
    x += dt * ((1 - theta) * v_minus_[k] + theta * bodies_.v[k]);
    box_.wrap(x);
    disks_.angle()[k] += dt * ((1 - theta) * w_minus_[k] + theta * bodies_.w[k]);
    disks_.velocity()[k] = bodies_.v[k];
    disks_.omega()[k] = bodies_.w[k];
  }
  for (Index w = 0; w < static_cast<Index>(walls_.size()); ++w) {
    bodies::Wall& wall = walls_[w];
    wall.displacement() +=
        dt * ((1 - theta) * v_minus_[n_disks + w] + theta * bodies_.v[n_disks + w]);
    wall.velocity() = bodies_.v[n_disks + w];
  }
}

void Simulation::unflip_links() {
  // Taut membrane links were solved along the reversed normal: back to the contact's own
  // normal, where their impulse is a tension (r_n < 0), for the outputs and the warm start.
  // A link joins two disks, whose normal is the branch's direction (update_contacts), so a
  // turned normal is one against the branch.
  if (!has_links_) return;
  auto& solve = contacts_.solve();
  const auto& info = contacts_.info();
  for (std::size_t k = 0; k < solve.size(); ++k) {
    if (info[k].bond != BondState::link || !(solve[k].n.dot(info[k].branch) < 0)) continue;
    solve[k].n = -solve[k].n;
    solve[k].rn = -solve[k].rn;
  }
}

void Simulation::rupture_bonds() {
  const Real dt = step_settings_.dt;
  auto& info = contacts_.info();
  const auto& solve = contacts_.solve();
  const auto& x = disks_.position();
  const auto& angle = disks_.angle();
  for (std::size_t k = 0; k < info.size(); ++k) {
    ContactInfo& ci = info[k];
    if (ci.bond != BondState::intact) continue;
    const ContactSolve& c = solve[k];
    const Vec2 t = perp_cw(c.n);
    // The bond's motion: relative velocities at the step's end, the recorded material points'
    // separation now.
    const Vec2 dv = bodies_.v[c.i] - bodies_.v[c.j];
    const Vec2 pi = x[c.i] + rotate(ci.bond_data.point_i, angle[c.i]);
    Vec2 pj;
    if (ci.wall >= 0) {
      pj = ci.bond_data.point_j + walls_[ci.wall].displacement();
      pj = pi - min_image(box_, pi - pj);
    } else {
      const Vec2 xj = x[c.i] - min_image(box_, x[c.i] - x[c.j]);
      pj = xj + rotate(ci.bond_data.point_j, angle[c.j]);
    }
    const Vec2 d = pi - pj;
    laws::BondMotion motion;
    motion.dt = dt;
    motion.slide_rate = dv.dot(t) + c.ri * bodies_.w[c.i] + c.rj * bodies_.w[c.j];
    motion.spin_rate = bodies_.w[c.i] - bodies_.w[c.j];
    motion.d_n = d.dot(c.n);
    motion.d_t = d.dot(t);
    motion.lever = ci.lever;
    const auto opening = [&] {
      // Walls only translate: centre-to-wall-point distance along n, minus its initial value.
      if (ci.wall >= 0)
        return min_image(box_, x[c.i] - pj).dot(c.n) - (c.ri + 0.5 * ci.bond_data.gap0);
      return min_image(box_, x[c.i] - x[c.j]).norm() - c.ri - c.rj - ci.bond_data.gap0;
    };
    const std::optional<laws::RuptureMode> broke =
        laws::CementBond::end_of_step(laws_.at_index(ci.law), motion, ci.bond_data, opening);
    if (!broke) continue;
    switch (*broke) {
      case laws::RuptureMode::tension:
        ci.bond = BondState::broken_tension;
        ++broken_tension_;
        break;
      case laws::RuptureMode::sliding:
        ci.bond = BondState::broken_sliding;
        ++broken_sliding_;
        break;
      case laws::RuptureMode::rolling:
        ci.bond = BondState::broken_rolling;
        ++broken_rolling_;
        break;
    }
  }
}

Vec2 Simulation::contact_force(std::size_t k) const {
  const ContactSolve& c = contacts_.solve()[k];
  return (c.rn * c.n + c.rt * perp_cw(c.n)) / step_settings_.dt;
}

void Simulation::check_finite() const {
  const bool periodic = box_.periodic();
  for (Index k = 0; k < disks_.n_local(); ++k) {
    const Vec2& x = disks_.position()[k];
    const Vec2& v = disks_.velocity()[k];
    const Real w = disks_.omega()[k];
    if (!x.allFinite() || !v.allFinite() || !std::isfinite(w)) {
      std::ostringstream os;
      os << "step " << step_index_ << ": disk " << disks_.global_id()[k]
         << " has a non-finite position or velocity (NaN or Inf); the run is stopped";
      throw RuntimeError(os.str());
    }
    const Real energy =
        0.5 * disks_.mass()[k] * v.squaredNorm() + 0.5 * disks_.inertia()[k] * w * w;
    if (!std::isfinite(energy)) {
      std::ostringstream os;
      os << "step " << step_index_ << ": disk " << disks_.global_id()[k]
         << " has a non-finite kinetic energy (speed " << v.norm() << " m/s, spin " << w
         << " rad/s); the run is stopped";
      throw RuntimeError(os.str());
    }
    if (lost_check_ && ((!periodic && (x.x() < lost_lo_.x() || x.x() > lost_hi_.x())) ||
                        x.y() < lost_lo_.y() || x.y() > lost_hi_.y())) {
      std::ostringstream os;
      os << "step " << step_index_ << ": disk " << disks_.global_id()[k] << " is lost: its centre ("
         << x.x() << ", " << x.y() << ") m left the region [" << lost_lo_.x() << ", "
         << lost_hi_.x() << "] x [" << lost_lo_.y() << ", " << lost_hi_.y()
         << "] m (the scene's extent at the start, enlarged by its size on every side), at "
         << v.norm()
         << " m/s: a time step too large for the speeds, or a disk through a wall? "
            "(solver.lost_disks = \"ignore\" lets it go); the run is stopped";
      throw RuntimeError(os.str());
    }
  }
  for (const auto& w : walls_)
    if (!w.displacement().allFinite() || !w.velocity().allFinite())
      throw RuntimeError("step " + std::to_string(step_index_) + ": wall " + w.name() +
                         " has a non-finite position or velocity");
}

namespace {

/// The sections of a simulation's saved state, in order: what checkpoint() saves and loads
/// with the members and merge_checkpoint() reads into another rank's copies. One list, so
/// that the two never disagree on the layout.
struct StateRefs {
  std::vector<bodies::Wall>& walls;
  bodies::DiskStore& disks;
  contacts::ContactList& contacts;
  Nlgs& nlgs;
  Real& detection_distance;
  std::int64_t& step_index;
  Real& time;
  std::int64_t &broken_tension, &broken_sliding, &broken_rolling;
  bool& has_links;
  Real& link_gap_fraction;
  std::int64_t& window_steps;
  StepReport& report;
  bodies::DiskStore& removed;
};

void io_state(core::Archive& ar, StateRefs& x) {
  ar.tag("simulation");
  std::uint64_t n_walls = x.walls.size();
  ar(n_walls);
  if (n_walls != x.walls.size())
    throw RuntimeError("checkpoint: it holds " + std::to_string(n_walls) +
                       " walls, the scene has " + std::to_string(x.walls.size()));
  for (bodies::Wall& w : x.walls) ar(w);
  ar(x.disks, x.contacts, x.nlgs);
  ar(x.detection_distance, x.step_index, x.time, x.broken_tension, x.broken_sliding,
     x.broken_rolling, x.has_links, x.link_gap_fraction, x.window_steps);
  // The last step's report: protocols and the driver read it between steps.
  StepReport& r = x.report;
  SolveReport& s = r.solve;
  ar(r.step, r.time, r.n_contacts, r.n_active, r.kinetic_energy, r.bonds_intact, r.links,
     r.bonds_broken_tension, r.bonds_broken_sliding, r.bonds_broken_rolling, r.max_penetration);
  ar(s.sweeps, s.converged, s.crit_sum_n, s.crit_quad, s.residual, s.gluing, s.not_converged_steps,
     s.guard_extended_steps);
  ar.tag("removed disks");
  ar(x.removed);
}

}  // namespace

void Simulation::checkpoint(core::Archive& ar) {
  TALUS_REQUIRE(ar.loading() || disks_.size() == disks_.n_local(),
                "checkpoint: ghosts present between steps");
  StateRefs x{walls_,
              disks_,
              contacts_,
              nlgs_,
              detection_distance_,
              step_index_,
              time_,
              broken_tension_,
              broken_sliding_,
              broken_rolling_,
              has_links_,
              link_gap_fraction_,
              window_steps_,
              report_,
              removed_};
  io_state(ar, x);
  if (ar.loading()) {
    verlet_.invalidate();
    refresh_kernel();
  }
}

void Simulation::merge_checkpoint(core::Archive& ar) {
  TALUS_REQUIRE(ar.loading(), "merge_checkpoint loads");
  // Another rank's copies; its walls, counters and report are every rank's alike.
  std::vector<bodies::Wall> walls = walls_;
  bodies::DiskStore disks;
  contacts::ContactList contacts;
  Nlgs nlgs = nlgs_;
  Real detection = 0, time = 0, gap_fraction = 0;
  std::int64_t step = 0, tension = 0, sliding = 0, rolling = 0, window = 0;
  bool links = false;
  StepReport report;
  bodies::DiskStore removed;
  StateRefs x{walls,   disks,   contacts, nlgs,         detection, step,   time,   tension,
              sliding, rolling, links,    gap_fraction, window,    report, removed};
  io_state(ar, x);
  if (step != step_index_)
    throw RuntimeError("checkpoint: its ranks' states are of different steps (" +
                       std::to_string(step) + ", " + std::to_string(step_index_) + ")");
  disks_.clear_ghosts();
  for (Index k = 0; k < disks.n_local(); ++k) disks_.add_owned(disks.record(k));
  for (Index k = 0; k < removed.n_local(); ++k) removed_.add_owned(removed.record(k));
  contacts_.solve().insert(contacts_.solve().end(), contacts.solve().begin(),
                           contacts.solve().end());
  contacts_.info().insert(contacts_.info().end(), contacts.info().begin(), contacts.info().end());
  broken_tension_ += tension;
  broken_sliding_ += sliding;
  broken_rolling_ += rolling;
}

std::int64_t Simulation::remove_disks(const std::vector<GlobalId>& ids) {
  TALUS_REQUIRE(disks_.size() == disks_.n_local(), "remove_disks: ghosts present between steps");
  std::vector<GlobalId> all = ids;
  if (coupling_) coupling_->gather(all);
  if (all.empty()) return 0;
  std::sort(all.begin(), all.end());
  const auto removed = [&](GlobalId g) { return std::binary_search(all.begin(), all.end(), g); };
  std::vector<char> keep(static_cast<std::size_t>(disks_.n_local()), 1);
  for (Index k = 0; k < disks_.n_local(); ++k)
    if (removed(disks_.global_id()[k])) {
      keep[static_cast<std::size_t>(k)] = 0;
      bodies::DiskRecord r = disks_.record(k);
      r.velocity = Vec2::Zero();
      r.omega = 0;
      r.external_force = Vec2::Zero();
      r.external_torque = 0;
      removed_.add_owned(r);
    }
  disks_.keep_owned(keep);
  contacts::ContactList kept;
  for (std::size_t c = 0; c < contacts_.size(); ++c) {
    const ContactInfo& ci = contacts_.info()[c];
    if (removed(ci.key.a) || (ci.wall < 0 && removed(ci.key.b))) continue;
    kept.solve().push_back(contacts_.solve()[c]);
    kept.info().push_back(ci);
  }
  contacts_ = std::move(kept);
  reattach_contacts();
  return static_cast<std::int64_t>(all.size());
}

void Simulation::finish_merge(bool keep_counts) {
  disks_.sort_owned();
  reattach_contacts();
  if (!keep_counts) broken_tension_ = broken_sliding_ = broken_rolling_ = 0;
}

void Simulation::reorder_disks() {
  disks_.clear_ghosts();  // rebuilt by the step (a parallel run's first step finds some)
  Real r_max = disks_.max_radius();
  if (coupling_) coupling_->max(&r_max, 1);
  if (!(r_max > 0)) return;  // no disk anywhere
  std::vector<Real> keys(static_cast<std::size_t>(disks_.n_local()));
  for (Index k = 0; k < disks_.n_local(); ++k)
    keys[static_cast<std::size_t>(k)] = geometry::z_order_key(disks_.position()[k], 2 * r_max);
  disks_.reorder_owned(keys);
  reattach_contacts();
  ++reorders_;
}

void Simulation::reattach_contacts() {
  verlet_.invalidate();
  disks_.clear_ghosts();
  const auto& gid = disks_.global_id();
  std::vector<std::pair<GlobalId, Index>> by_gid;
  by_gid.reserve(static_cast<std::size_t>(disks_.n_local()));
  for (Index k = 0; k < disks_.n_local(); ++k) by_gid.emplace_back(gid[k], k);
  std::sort(by_gid.begin(), by_gid.end());
  contacts::ContactList kept;
  for (std::size_t c = 0; c < contacts_.size(); ++c) {
    const GlobalId a = contacts_.info()[c].key.a;
    auto it = std::lower_bound(by_gid.begin(), by_gid.end(), std::pair<GlobalId, Index>{a, -1});
    if (it == by_gid.end() || it->first != a) continue;
    ContactSolve s = contacts_.solve()[c];
    s.i = it->second;
    s.j = -1;
    kept.solve().push_back(s);
    kept.info().push_back(contacts_.info()[c]);
  }
  contacts_ = std::move(kept);
}

}  // namespace talus::solver
