// Benchmark of one NLGS sweep on a dense frictional packing, with the machine's limits measured
// in the same run:
//
// - the kernel specialised to the scene's features versus the all-features kernel
//   (NlgsSettings::force_full_kernel), on the same contacts, frictional, with rolling friction
//   and with cohesion; the same kernel in list order (`ListOrder_*`: without the sweep
//   schedule of Nlgs::schedule, which gives the same iterates); and the kernel of commit
//   c5828ac (`Before_*`: key order, divisions by W_nn and W_tt; a copy kept here), so that the
//   before/after ratios are measured side by side, with the residual each reaches in 200
//   sweeps from zero impulses (the same: the reciprocals change only round-off);
// - the cost of the schedule itself (`Schedule`) and how many consecutive updates share a
//   moving body in list order and in the schedule;
// - the specialised kernels on the same contacts in other orders (`Order_*`): interleaved
//   (contact k of the first half, then contact k of the second), a space-filling (Morton)
//   order of the contact points, and shuffled; the talus order is by key (disk i's contacts
//   together);
// - STREAM-like copy and triad over arrays the size of the kernel's working set and over
//   arrays far larger than the caches; a scalar add/multiply throughput and a division
//   throughput loop (the compute roofs of the scalar kernel);
// - per kernel: the bytes moved and the flops of one contact update (the model is stated at
//   bytes_per_update() and flops_per_update() below), as counters; tools/bench_kernel.sh
//   turns them into bandwidth- and compute-bound limits and ratios;
// - two experiments (`Packed_*`, `Simd_*`), not the library's kernels: the bodies packed one
//   cache line each, and SSE2 pairs of independent contacts (see their section below).
//
// Reports contact updates per second (items processed = contacts per sweep).
//
// The packing: 5000 disks, d uniform in [1, 4] m, deposited one by one at the lowest height
// where each touches the floor or the disks already placed (the lowest of a few random
// abscissae), then settled under gravity for 800 steps in a box (floor and two side walls)
// with the Simulation: about 1.7 contacts per disk, 1 active. The contact problem of the
// last step (impulses, end-of-step velocities) is copied and swept repeatedly.
#include <benchmark/benchmark.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "talus/core/log.hpp"
#include "talus/laws/local_solve.hpp"
#include "talus/solver/nlgs.hpp"
#include "talus/solver/simulation.hpp"

namespace {

using talus::Index;
using talus::Real;
using talus::Vec2;
using talus::contacts::ContactSolve;
using talus::solver::KernelFeatures;
using talus::solver::Nlgs;
using talus::solver::NlgsSettings;
using talus::solver::SolverBodies;

constexpr int kDisks = 5000;
constexpr Real kWidth = 500.0;  // m: a shallow pile (about 15 layers) settles in fewer steps
constexpr Real kDt = 2e-3;      // s
constexpr int kSettleSteps = 800;
const Vec2 kGravity(0, -9.81);
/// Bytes of one body the kernel reads (v, w, inverse mass, inverse inertia) and writes (v, w).
constexpr int kBodyBytesRead = 16 + 8 + 16 + 8;
constexpr int kBodyBytesWritten = 16 + 8;

/// Disks deposited one by one: of a few random abscissae, each takes the one where it rests
/// lowest (touching the floor, a side wall or a disk already placed); this fills the pockets
/// of the surface and gives a dense, polydisperse, random packing.
talus::bodies::DiskStore deposit(int n, Real d_min, Real d_max, Real width, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<Real> ud(d_min, d_max), u01(0, 1);
  const Real bin = d_max;
  const int n_bins = static_cast<int>(std::ceil(width / bin));
  std::vector<std::vector<int>> bins(n_bins);
  std::vector<Vec2> x;
  std::vector<Real> rad;
  talus::bodies::DiskStore disks;
  for (int k = 0; k < n; ++k) {
    const Real r = 0.5 * ud(rng);
    Vec2 best(0, 1e300);
    for (int attempt = 0; attempt < 12; ++attempt) {
      const Real xc = r + (width - 2 * r) * u01(rng);
      Real y = r;
      const int b0 = std::max(0, static_cast<int>((xc - r - d_max) / bin));
      const int b1 = std::min(n_bins - 1, static_cast<int>((xc + r + d_max) / bin));
      for (int b = b0; b <= b1; ++b) {
        for (int j : bins[b]) {
          const Real dx = xc - x[j].x(), reach = r + rad[j];
          if (std::abs(dx) < reach) y = std::max(y, x[j].y() + std::sqrt(reach * reach - dx * dx));
        }
      }
      if (y < best.y()) best = Vec2(xc, y);
    }
    best.y() += 1e-3 * r;
    x.push_back(best);
    rad.push_back(r);
    bins[std::min(n_bins - 1, static_cast<int>(best.x() / bin))].push_back(k);
    disks.add(k, best, r, 2600.0, 0);
  }
  return disks;
}

struct Scene {
  std::vector<ContactSolve> contacts;
  std::vector<Real> lever;
  std::vector<Vec2> point;  // contact points (m), for the space-filling order
  SolverBodies bodies;
  Index n_disks = 0;
  std::size_t n_active = 0;
  std::string kernel;
};

Scene build_scene() {
  using talus::bodies::AxisDrive;
  using talus::bodies::Wall;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Wall> walls;
  walls.emplace_back("floor", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(0, 1), 0,
                     AxisDrive{}, AxisDrive{}, 0.0);
  walls.emplace_back("left", Wall::Shape::line, std::vector<Vec2>{Vec2(0, 0)}, Vec2(1, 0), 0,
                     AxisDrive{}, AxisDrive{}, 0.0);
  walls.emplace_back("right", Wall::Shape::line, std::vector<Vec2>{Vec2(kWidth, 0)}, Vec2(-1, 0), 0,
                     AxisDrive{}, AxisDrive{}, 0.0);
  talus::contacts::LawTable laws(1);
  talus::contacts::PairLaw law;
  law.friction = 0.5;
  laws.set(0, 0, law);
  talus::solver::StepSettings s;
  s.dt = kDt;
  s.alert_distance = 0.05;
  s.gravity = kGravity;
  NlgsSettings ns;
  ns.criterion = talus::solver::Criterion::quad;
  ns.tolerance = 1e-3;
  ns.max_sweeps = 1000;
  talus::log::set_level(talus::log::Level::error);  // capped settling steps are fine here
  talus::solver::Simulation sim(deposit(kDisks, 1.0, 4.0, kWidth, 1), std::move(walls),
                                std::move(laws), talus::geometry::PeriodicBox(), s, ns);
  for (int k = 0; k < kSettleSteps; ++k) sim.step();
  talus::log::set_level(talus::log::Level::info);

  Scene sc;
  sc.kernel = sim.kernel_name();
  sc.contacts = sim.contacts().solve();
  for (const auto& ci : sim.contacts().info()) {
    sc.lever.push_back(ci.lever);
    sc.point.push_back(ci.point);
  }
  const auto& d = sim.disks();
  sc.n_disks = d.size();
  const Index nw = static_cast<Index>(sim.walls().size());
  sc.bodies.resize(sc.n_disks + nw);
  for (Index k = 0; k < sc.n_disks; ++k) {
    // End-of-step velocities: the free velocities plus the contribution of the impulses.
    sc.bodies.v[k] = d.velocity()[k];
    sc.bodies.w[k] = d.omega()[k];
    sc.bodies.inv_mass[k] = Vec2::Constant(1 / d.mass()[k]);
    sc.bodies.inv_inertia[k] = 1 / d.inertia()[k];
  }
  for (Index w = 0; w < nw; ++w) {  // fixed walls, after the disks
    sc.bodies.v[sc.n_disks + w] = Vec2::Zero();
    sc.bodies.w[sc.n_disks + w] = 0;
    sc.bodies.inv_mass[sc.n_disks + w] = Vec2::Zero();
    sc.bodies.inv_inertia[sc.n_disks + w] = 0;
  }
  for (const auto& c : sc.contacts) sc.n_active += c.rn > 0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr,
               "bench_kernel: %d disks settled %d steps in %.1f s (last step %d sweeps); "
               "%zu contacts (%.2f per disk), %zu active (%.2f per disk); scene kernel %s\n",
               kDisks, kSettleSteps, secs, sim.last_report().solve.sweeps, sc.contacts.size(),
               double(sc.contacts.size()) / kDisks, sc.n_active, double(sc.n_active) / kDisks,
               sc.kernel.c_str());
  return sc;
}

const Scene& scene() {
  static const Scene sc = build_scene();
  return sc;
}

// ---- The kernel before the interleaved order and the reciprocals (reference for the ratio) ----
// A copy of the specialised sweep loop of commit c5828ac: contacts in key order, the local
// solve of laws::solve_local (divisions by W_nn and W_tt). Only the non-coupled variants.
namespace before {

using talus::laws::LocalImpulse;
using talus::laws::LocalProblem;

template <bool Rolling, bool Cohesion>
Real sweep(std::vector<ContactSolve>& contacts, SolverBodies& bodies) {
  Real sum_n = 0;
  Vec2* __restrict v = bodies.v.data();
  Real* __restrict w = bodies.w.data();
  const Vec2* __restrict im = bodies.inv_mass.data();
  const Real* __restrict ii = bodies.inv_inertia.data();
  for (ContactSolve& c : contacts) {
    const Index i = c.i, j = c.j;
    const Vec2 t = talus::perp_cw(c.n);
    const Vec2 dv = v[i] - v[j];
    LocalProblem p;
    p.wnn = c.wnn;
    p.wtt = c.wtt;
    p.un = dv.dot(c.n) - c.wnn * c.rn + c.shift_n;
    p.ut = dv.dot(t) + c.ri * w[i] + c.rj * w[j] - c.wtt * c.rt + c.shift_t;
    if constexpr (Rolling) {
      p.wtr = c.wtr;
      p.wrr = c.wrr;
      p.ut -= c.wtr * c.rs;
      p.ur = w[i] - w[j] - c.wtr * c.rt - c.wrr * c.rs + c.shift_r;
      p.mu_r_l = c.mu_r_l;
    }
    p.mu = c.mu;
    if constexpr (Cohesion) p.na = c.na;
    const LocalImpulse r = talus::laws::solve_local<Rolling, false>(p);
    const Real dn = r.n - c.rn, dt = r.t - c.rt;
    const Real ds = Rolling ? r.s - c.rs : 0.0;
    const Vec2 f = dn * c.n + dt * t;
    v[i] += im[i].cwiseProduct(f);
    v[j] -= im[j].cwiseProduct(f);
    if constexpr (Rolling) {
      w[i] += ii[i] * (c.ri * dt + ds);
      w[j] += ii[j] * (c.rj * dt - ds);
    } else {
      w[i] += ii[i] * (c.ri * dt);
      w[j] += ii[j] * (c.rj * dt);
    }
    c.rn = r.n;
    c.rt = r.t;
    if constexpr (Rolling) c.rs = r.s;
    sum_n += r.n;
  }
  return sum_n;
}

}  // namespace before

// ---- Experiments: what bounds the kernel (docs/performance.md, "Two experiments") -----------
// Not the library's kernels: the specialised frictional (and rolling) update with the bodies
// packed one 64-byte line each (velocity, spin, inverse mass, inverse inertia), and the same
// with two independent neighbours of the schedule updated together in the two lanes of SSE2
// registers. Same arithmetic, same order: the `agrees_with_specialised` counter checks that
// they give the library kernel's iterates bit for bit.
namespace packed {
struct alignas(64) Body {
  double vx, vy, w, pad0, imx, imy, ii, pad1;
};
/// One contact update: the library's specialised update with packed bodies.
template <bool Rolling>
inline Real update(ContactSolve& c, Body* __restrict b) {
  Body& bi = b[c.i];
  Body& bj = b[c.j];
  const Real tx = c.n.y(), ty = -c.n.x();
  const Real dvx = bi.vx - bj.vx, dvy = bi.vy - bj.vy;
  const Real un = (dvx * c.n.x() + dvy * c.n.y()) + c.shift_n;
  const Real ut = (dvx * tx + dvy * ty) + c.ri * bi.w + c.rj * bj.w + c.shift_t;
  const Real rn = std::max(0.0, c.rn - un * c.inv_wnn);
  Real rt, rs = 0;
  if constexpr (Rolling) {
    const Real ur = bi.w - bj.w + c.shift_r;
    talus::laws::box_qp_2x2_reciprocal(
        c.wtt, c.wtr, c.inv_wtt, c.inv_wrr, c.inv_det_tr, ut - c.wtt * c.rt - c.wtr * c.rs,
        ur - c.wtr * c.rt - c.wrr * c.rs, c.mu * rn, c.mu_r_l * rn, rt, rs);
  } else {
    const Real bound = c.mu * rn;
    rt = std::clamp(c.rt - ut * c.inv_wtt, -bound, bound);
  }
  const Real dn = rn - c.rn, dt = rt - c.rt;
  const Real fx = dn * c.n.x() + dt * tx, fy = dn * c.n.y() + dt * ty;
  bi.vx += bi.imx * fx;
  bi.vy += bi.imy * fy;
  bj.vx -= bj.imx * fx;
  bj.vy -= bj.imy * fy;
  if constexpr (Rolling) {
    const Real ds = rs - c.rs;
    bi.w += bi.ii * (c.ri * dt + ds);
    bj.w += bj.ii * (c.rj * dt - ds);
    c.rs = rs;
  } else {
    bi.w += bi.ii * (c.ri * dt);
    bj.w += bj.ii * (c.rj * dt);
  }
  c.rn = rn;
  c.rt = rt;
  return rn;
}
template <bool Rolling>
Real sweep(std::vector<ContactSolve>& contacts, Body* __restrict b, const std::uint32_t* order) {
  Real sum_n = 0;
  ContactSolve* const cs = contacts.data();
  for (std::size_t k = 0; k < contacts.size(); ++k) sum_n += update<Rolling>(cs[order[k]], b);
  return sum_n;
}
}  // namespace packed

// SSE2 pairs: contacts order[k] and order[k + 1] together when they share no moving body.
#if defined(__SSE2__)
namespace simd {
using packed::Body;
inline __m128d ld(const double* p) {
  return _mm_loadu_pd(p);
}
Real sweep(std::vector<ContactSolve>& contacts, Body* __restrict b, const std::uint32_t* order,
           const std::uint8_t* pair_ok) {
  Real sum_n = 0;
  __m128d sum2 = _mm_setzero_pd();
  ContactSolve* const cs = contacts.data();
  const std::size_t n = contacts.size();
  const __m128d zero = _mm_setzero_pd();
  const __m128d sign = _mm_set1_pd(-0.0);
  std::size_t k = 0;
  while (k < n) {
    if (k + 1 < n && pair_ok[k]) {
      ContactSolve& A = cs[order[k]];
      ContactSolve& B = cs[order[k + 1]];
      Body& ai = b[A.i];
      Body& aj = b[A.j];
      Body& bi = b[B.i];
      Body& bj = b[B.j];
      const __m128d na_ = ld(A.n.data()), nb_ = ld(B.n.data());
      const __m128d nx = _mm_unpacklo_pd(na_, nb_), ny = _mm_unpackhi_pd(na_, nb_);
      const __m128d tx = ny, ty = _mm_xor_pd(nx, sign);
      const __m128d vai = ld(&ai.vx), vbi = ld(&bi.vx), vaj = ld(&aj.vx), vbj = ld(&bj.vx);
      const __m128d vix = _mm_unpacklo_pd(vai, vbi), viy = _mm_unpackhi_pd(vai, vbi);
      const __m128d vjx = _mm_unpacklo_pd(vaj, vbj), vjy = _mm_unpackhi_pd(vaj, vbj);
      const __m128d wi = _mm_loadh_pd(_mm_load_sd(&ai.w), &bi.w);
      const __m128d wj = _mm_loadh_pd(_mm_load_sd(&aj.w), &bj.w);
      const __m128d ra = ld(&A.ri), rb = ld(&B.ri);
      const __m128d ri = _mm_unpacklo_pd(ra, rb), rj = _mm_unpackhi_pd(ra, rb);
      const __m128d sa = ld(&A.shift_n), sb = ld(&B.shift_n);
      const __m128d shn = _mm_unpacklo_pd(sa, sb), sht = _mm_unpackhi_pd(sa, sb);
      const __m128d ia = ld(&A.inv_wnn), ib = ld(&B.inv_wnn);
      const __m128d iwn = _mm_unpacklo_pd(ia, ib), iwt = _mm_unpackhi_pd(ia, ib);
      const __m128d mu = _mm_loadh_pd(_mm_load_sd(&A.mu), &B.mu);
      const __m128d pa = ld(&A.rn), pb = ld(&B.rn);
      const __m128d rn0 = _mm_unpacklo_pd(pa, pb), rt0 = _mm_unpackhi_pd(pa, pb);
      const __m128d dvx = _mm_sub_pd(vix, vjx), dvy = _mm_sub_pd(viy, vjy);
      const __m128d un = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dvx, nx), _mm_mul_pd(dvy, ny)), shn);
      const __m128d ut = _mm_add_pd(
          _mm_add_pd(
              _mm_add_pd(_mm_add_pd(_mm_mul_pd(dvx, tx), _mm_mul_pd(dvy, ty)), _mm_mul_pd(ri, wi)),
              _mm_mul_pd(rj, wj)),
          sht);
      const __m128d rn = _mm_max_pd(zero, _mm_sub_pd(rn0, _mm_mul_pd(un, iwn)));
      const __m128d bound = _mm_mul_pd(mu, rn);
      const __m128d rt = _mm_min_pd(
          _mm_max_pd(_mm_sub_pd(rt0, _mm_mul_pd(ut, iwt)), _mm_xor_pd(bound, sign)), bound);
      const __m128d dn = _mm_sub_pd(rn, rn0), dt = _mm_sub_pd(rt, rt0);
      const __m128d fx = _mm_add_pd(_mm_mul_pd(dn, nx), _mm_mul_pd(dt, tx));
      const __m128d fy = _mm_add_pd(_mm_mul_pd(dn, ny), _mm_mul_pd(dt, ty));
      const __m128d f_a = _mm_unpacklo_pd(fx, fy), f_b = _mm_unpackhi_pd(fx, fy);
      _mm_storeu_pd(&ai.vx, _mm_add_pd(vai, _mm_mul_pd(ld(&ai.imx), f_a)));
      _mm_storeu_pd(&bi.vx, _mm_add_pd(vbi, _mm_mul_pd(ld(&bi.imx), f_b)));
      _mm_storeu_pd(&aj.vx, _mm_sub_pd(vaj, _mm_mul_pd(ld(&aj.imx), f_a)));
      _mm_storeu_pd(&bj.vx, _mm_sub_pd(vbj, _mm_mul_pd(ld(&bj.imx), f_b)));
      const __m128d iii = _mm_loadh_pd(_mm_load_sd(&ai.ii), &bi.ii);
      const __m128d iij = _mm_loadh_pd(_mm_load_sd(&aj.ii), &bj.ii);
      const __m128d wi2 = _mm_add_pd(wi, _mm_mul_pd(iii, _mm_mul_pd(ri, dt)));
      const __m128d wj2 = _mm_add_pd(wj, _mm_mul_pd(iij, _mm_mul_pd(rj, dt)));
      _mm_storel_pd(&ai.w, wi2);
      _mm_storeh_pd(&bi.w, wi2);
      _mm_storel_pd(&aj.w, wj2);
      _mm_storeh_pd(&bj.w, wj2);
      _mm_storeu_pd(&A.rn, _mm_unpacklo_pd(rn, rt));
      _mm_storeu_pd(&B.rn, _mm_unpackhi_pd(rn, rt));
      sum2 = _mm_add_pd(sum2, rn);
      k += 2;
    } else {
      sum_n += packed::update<false>(cs[order[k]], b);
      k += 1;
    }
  }
  double s2[2];
  _mm_storeu_pd(s2, sum2);
  return sum_n + s2[0] + s2[1];
}
}  // namespace simd
#endif

// ---- Models of one contact update -------------------------------------------------------------

enum class Variant { frictional, rolling, cohesion };
enum class Kernel { specialised, full, before, list_order, packed, simd };

/// The kernel's working set (B): the contact records and the four body arrays.
std::size_t working_set_bytes(const Scene& sc) {
  return sc.contacts.size() * sizeof(ContactSolve) + sc.bodies.size() * kBodyBytesRead;
}

/// The bytes of a contact record a kernel without the rolling row reads: the first two of its
/// three cache lines (contact_list.hpp lays ContactSolve out so).
constexpr double kRecordBytesWithoutRolling = 128;

/// Bytes moved per contact update (B), the compulsory traffic of one sweep when the working
/// set does not stay in the cache between sweeps: the cache lines of a contact record the
/// kernel touches are read (with the rolling row all three, sizeof(ContactSolve) = 192 B;
/// without it the first two, 128 B) and its impulses written (N, T: 16 B; S too with
/// rolling friction: 24 B); every body is read once (v 16, w 8,
/// inverse mass 16, inverse inertia 8: 48 B) and written once (v, w: 24 B) per sweep, that is
/// 72 B x bodies / contacts per update (its later accesses in the sweep hit the cache: the
/// 5003 bodies take 240 KB, the L2 holds 1 MB).
double bytes_per_update(const Scene& sc, bool rolling) {
  const double contact = rolling ? sizeof(ContactSolve) + 24.0 : kRecordBytesWithoutRolling + 16;
  const double body = kBodyBytesRead + kBodyBytesWritten;
  return contact + body * double(sc.bodies.size()) / double(sc.contacts.size());
}

/// Which exit of the 2x2 box QP (laws::box_qp_2x2) a contact's last local solve took, from
/// its impulses: 0 point box, 1 free, 2-3 x0 at -c0 / +c0, 4-5 x1 at -c1 / +c1, 6-9 corners
/// (--, -+, +-, ++). The tests tried before the exit: free 1, then 2 + 2 one-bound, 4 corners.
int box_exit(const ContactSolve& c) {
  const Real nn = c.rn + c.na, c0 = c.mu * nn, c1 = c.mu_r_l * nn;
  if (c0 == 0 && c1 == 0) return 0;
  const bool t_in = std::abs(c.rt) < c0, s_in = std::abs(c.rs) < c1;
  if (t_in && s_in) return 1;
  if (!t_in && s_in) return c.rt < 0 ? 2 : 3;
  if (t_in && !s_in) return c.rs < 0 ? 4 : 5;
  return 6 + (c.rt < 0 ? 0 : 2) + (c.rs < 0 ? 0 : 1);
}

/// Floating-point operations (add, subtract, multiply, divide; min/max and sign flips not
/// counted) of one update, counted from the source of the sweep kernel and laws::solve_local,
/// after the compiler's removal of products by the compile-time zeros (W_nt = 0, Na = 0 in
/// a specialised kernel; x + 0.0 is kept, IEEE). `divisions` gets the divisions among them.
///
/// Specialised frictional (incremental rows with the stored reciprocals, nlgs.cpp):
///   dv = v_i - v_j 2; u_n = dv.n + s_n 4; u_t = dv.t + r_i w_i + r_j w_j + s_t 8;
///   N = max(-Na, N - u_n / W_nn) 2 (a product by 1 / W_nn); bound mu N 1; T = clamp(T - u_t /
///   W_tt, +-bound) 2; dN, dT 2; f = dN n + dT t 6; v_i, v_j += M^-1 f 8; w_i, w_j += I^-1 r dT
///   6; sum N 1: 42 flops, no division, 3 min/max; with cohesion N + Na 1 more (43).
/// Specialised with rolling: dv, u_n, u_t, N as above 16; the QP's b0 = u_t - W_tt T - W_tr S
///   4, u_r = w_i - w_j + s_r 2, b1 = u_r - W_tr T - W_rr S 4, bounds 2; dN, dT, dS 3; f 6;
///   v_i, v_j 8; w_i, w_j += I^-1 (r dT +- dS) 8; sum N 1: 54 flops, plus the 2x2 box QP
///   by elimination with the stored reciprocals (laws::box_qp_2x2_reciprocal, the same work
///   for every contact): free x1 4, x0 from the clamped x1 3, x1 from x0 3: 64 flops, no division.
/// laws::box_qp_2x2 (the full and the before kernels): point box 0; free test 11 (2
///   divisions); each one-bound candidate tried 9 (1 division); each corner tried 12.
/// The kernel of c5828ac (the Before_ rows): the rows in free velocities, divided by
///   W_nn and W_tt: frictional 48 flops and 2 divisions, rolling 59 and 1 + the QP.
/// Full kernel (unchanged: the local problem in free velocities, divisions by W_nn, the W_nt
///   terms, the fixed-point test of one pass): 73 flops and 1 division + the QP.
/// Averaged over the scene's contacts with their current impulses.
double flops_per_update(const std::vector<ContactSolve>& contacts, bool rolling_row, bool full,
                        bool cohesion, bool before, double& divisions) {
  if (!rolling_row && !full) {
    divisions = before ? 2 : 0;
    return before ? 48 : cohesion ? 43 : 42;
  }
  if (!full && !before) {  // the specialised rolling kernel: no exits
    divisions = 0;
    return 64;
  }
  // One-bound candidates and corners tried before each exit of box_exit().
  static const int kOnes[10] = {0, 0, 1, 2, 3, 4, 4, 4, 4, 4};
  static const int kCorners[10] = {0, 0, 0, 0, 0, 0, 1, 2, 3, 4};
  double flops = 0, divs = 0;
  for (const ContactSolve& c : contacts) {
    const int e = box_exit(c);
    double f = full ? 73.0 : 59.0, d = 1;
    if (e >= 1) {
      f += 11 + 9.0 * kOnes[e] + 12.0 * kCorners[e];
      d += 2 + kOnes[e];
    }
    flops += f;
    divs += d;
  }
  divisions = divs / double(contacts.size());
  return flops / double(contacts.size());
}

/// Contacts and bodies for a variant: rolling friction mu_r l = 0.1 l on every contact, or
/// bond-like adhesion Na = l sigma_a dt, sigma_a = 1e4 N/m^2, on the active contacts.
void set_up(Variant variant, std::vector<ContactSolve>& contacts, KernelFeatures& f) {
  const Scene& sc = scene();
  contacts = sc.contacts;
  f = KernelFeatures{};
  if (variant == Variant::rolling) {
    f.rolling = true;
    for (std::size_t k = 0; k < contacts.size(); ++k) contacts[k].mu_r_l = 0.1 * sc.lever[k];
  } else if (variant == Variant::cohesion) {
    f.cohesion = true;
    for (std::size_t k = 0; k < contacts.size(); ++k)
      if (contacts[k].rn > 0) contacts[k].na = sc.lever[k] * 1e4 * kDt;
  }
}

Real sweep_before(Variant variant, std::vector<ContactSolve>& contacts, SolverBodies& bodies) {
  switch (variant) {
    case Variant::rolling:
      return before::sweep<true, false>(contacts, bodies);
    case Variant::cohesion:
      return before::sweep<false, true>(contacts, bodies);
    default:
      return before::sweep<false, false>(contacts, bodies);
  }
}

/// The contact-law residual (Nlgs::residual) after `sweeps` sweeps from a cold start (zero
/// impulses, the free velocities) with the current kernel or the one before the change: the
/// two orders give other iterates, so what is compared is how far each gets per sweep.
double residual_after(Variant variant, int sweeps, bool before_kernel) {
  const Scene& sc = scene();
  std::vector<ContactSolve> contacts;
  KernelFeatures f;
  set_up(variant, contacts, f);
  SolverBodies bodies = sc.bodies;
  for (ContactSolve& c : contacts) {  // remove the impulses from the velocities
    c.rn = -c.rn;
    c.rt = -c.rt;
    c.rs = -c.rs;
  }
  Nlgs::apply_impulses(contacts, bodies);
  for (ContactSolve& c : contacts) c.rn = c.rt = c.rs = 0;
  Nlgs nlgs(NlgsSettings{}, f);
  std::vector<std::uint32_t> order;
  nlgs.schedule(contacts, bodies, order);
  for (int k = 0; k < sweeps; ++k) {
    if (before_kernel)
      sweep_before(variant, contacts, bodies);
    else
      nlgs.sweep(contacts, bodies, order);
  }
  return Nlgs::residual(contacts, bodies, f.rolling);
}

/// 1 when `sweeps` sweeps in the schedule's order and in list order, from the same start,
/// end with equal impulses and velocities (the schedule only swaps independent updates).
double same_as_list_order(Variant variant, int sweeps) {
  const Scene& sc = scene();
  std::vector<ContactSolve> a, b;
  KernelFeatures f;
  set_up(variant, a, f);
  b = a;
  SolverBodies ba = sc.bodies, bb = sc.bodies;
  Nlgs nlgs(NlgsSettings{}, f);
  std::vector<std::uint32_t> order;
  nlgs.schedule(a, ba, order);
  for (int k = 0; k < sweeps; ++k) {
    nlgs.sweep(a, ba, order);
    nlgs.sweep(b, bb);  // list order
  }
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].rn != b[k].rn || a[k].rt != b[k].rt || a[k].rs != b[k].rs) return 0;
  for (std::size_t k = 0; k < ba.size(); ++k)
    if (ba.v[k] != bb.v[k] || ba.w[k] != bb.w[k]) return 0;
  return 1;
}

/// The experimental kernels' data: the bodies packed one cache line each, and which
/// neighbours of the schedule share no moving body (SSE2 pairs).
struct Experiment {
  std::vector<packed::Body> pb;
  std::vector<std::uint8_t> pair_ok;
  const std::vector<std::uint32_t>& order;
  std::size_t independent = 0;
  Experiment(const std::vector<ContactSolve>& contacts, const SolverBodies& bodies,
             const std::vector<std::uint32_t>& ord)
      : pb(bodies.size()), pair_ok(ord.size(), 0), order(ord) {
    for (std::size_t q = 0; q < pb.size(); ++q)
      pb[q] = {bodies.v[q].x(),        bodies.v[q].y(),        bodies.w[q],           0,
               bodies.inv_mass[q].x(), bodies.inv_mass[q].y(), bodies.inv_inertia[q], 0};
    auto moving = [&](Index q) {
      const auto u = static_cast<std::size_t>(q);
      return bodies.inv_mass[u].x() != 0 || bodies.inv_mass[u].y() != 0 ||
             bodies.inv_inertia[u] != 0;
    };
    auto shares = [&](const ContactSolve& a, const ContactSolve& b) {
      auto same = [&](Index x, Index y) { return x == y && moving(x); };
      return same(a.i, b.i) || same(a.i, b.j) || same(a.j, b.i) || same(a.j, b.j);
    };
    for (std::size_t q = 0; q + 1 < order.size(); ++q)
      if (!shares(contacts[order[q]], contacts[order[q + 1]])) {
        pair_ok[q] = 1;
        ++independent;
      }
  }
  Real sweep(Kernel kernel, Variant variant, std::vector<ContactSolve>& contacts) {
#if defined(__SSE2__)
    if (kernel == Kernel::simd)
      return simd::sweep(contacts, pb.data(), order.data(), pair_ok.data());
#endif
    return variant == Variant::rolling ? packed::sweep<true>(contacts, pb.data(), order.data())
                                       : packed::sweep<false>(contacts, pb.data(), order.data());
  }
};

/// 1 when `sweeps` sweeps of an experimental kernel and of the library's specialised one,
/// from the same start in the same order, end with equal impulses and velocities.
double experiment_agrees(Variant variant, Kernel kernel, int sweeps) {
  const Scene& sc = scene();
  std::vector<ContactSolve> a, b;
  KernelFeatures f;
  set_up(variant, a, f);
  b = a;
  SolverBodies ba = sc.bodies;
  Nlgs nlgs(NlgsSettings{}, f);
  std::vector<std::uint32_t> order;
  nlgs.schedule(a, ba, order);
  Experiment ex(b, ba, order);
  for (int k = 0; k < sweeps; ++k) {
    nlgs.sweep(a, ba, order);
    ex.sweep(kernel, variant, b);
  }
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].rn != b[k].rn || a[k].rt != b[k].rt || a[k].rs != b[k].rs) return 0;
  for (std::size_t k = 0; k < ba.size(); ++k)
    if (ba.v[k].x() != ex.pb[k].vx || ba.v[k].y() != ex.pb[k].vy || ba.w[k] != ex.pb[k].w) return 0;
  return 1;
}

/// One sweep per iteration with the kernel for the variant's features (or the full one, or
/// the one before the change).
void run_sweeps(benchmark::State& state, Variant variant, Kernel kernel) {
  const Scene& sc = scene();
  std::vector<ContactSolve> contacts;
  KernelFeatures f;
  set_up(variant, contacts, f);
  SolverBodies bodies = sc.bodies;
  NlgsSettings s;
  s.force_full_kernel = kernel == Kernel::full;
  Nlgs nlgs(s, f);
  std::vector<std::uint32_t> order;
  nlgs.schedule(contacts, bodies, order);
  Experiment ex(contacts, bodies, order);
  auto one = [&] {
    if (kernel == Kernel::simd || kernel == Kernel::packed)
      return ex.sweep(kernel, variant, contacts);
    if (kernel == Kernel::before) return sweep_before(variant, contacts, bodies);
    if (kernel == Kernel::list_order) return nlgs.sweep(contacts, bodies);
    return nlgs.sweep(contacts, bodies, order);
  };
  for (int k = 0; k < 20; ++k) one();  // settle into this law
  for (auto _ : state) {
    benchmark::DoNotOptimize(one());
    benchmark::ClobberMemory();
  }
  const auto n = static_cast<double>(contacts.size());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(contacts.size()));
  state.counters["contacts"] = n;
  state.counters["updates_per_s"] =
      benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  const bool rolling_row = variant == Variant::rolling || kernel == Kernel::full;
  double divisions = 0;
  state.counters["bytes_per_update"] = bytes_per_update(sc, rolling_row);
  state.counters["flops_per_update"] =
      flops_per_update(contacts, rolling_row, kernel == Kernel::full, variant == Variant::cohesion,
                       kernel == Kernel::before, divisions);
  state.counters["divisions_per_update"] = divisions;
  state.counters["working_set_bytes"] = static_cast<double>(working_set_bytes(sc));
  if (kernel == Kernel::specialised || kernel == Kernel::before)
    state.counters["residual_200_cold"] = residual_after(variant, 200, kernel == Kernel::before);
  if (kernel == Kernel::specialised)
    state.counters["same_as_list_order"] = same_as_list_order(variant, 50);
  if (kernel == Kernel::packed || kernel == Kernel::simd) {
    state.counters["agrees_with_specialised"] = experiment_agrees(variant, kernel, 50);
    state.counters["independent_neighbours"] =
        static_cast<double>(ex.independent) / static_cast<double>(contacts.size());
  }
  state.SetLabel(kernel == Kernel::before       ? "before:" + nlgs.kernel_name()
                 : kernel == Kernel::list_order ? "list order:" + nlgs.kernel_name()
                 : kernel == Kernel::packed     ? "packed bodies:" + nlgs.kernel_name()
                 : kernel == Kernel::simd       ? "sse2 pairs, packed bodies:" + nlgs.kernel_name()
                                                : nlgs.kernel_name());
}

enum class Order { interleaved, morton, shuffled };

/// Morton (Z-order) key of a point in [lo, hi]: 16 bits per axis, interleaved.
std::uint32_t morton(const Vec2& x, const Vec2& lo, const Vec2& hi) {
  auto spread = [](std::uint32_t v) {
    v &= 0xFFFF;
    v = (v | (v << 8)) & 0x00FF00FF;
    v = (v | (v << 4)) & 0x0F0F0F0F;
    v = (v | (v << 2)) & 0x33333333;
    v = (v | (v << 1)) & 0x55555555;
    return v;
  };
  const Vec2 u = (x - lo).cwiseQuotient(hi - lo) * 65535.0;
  return spread(static_cast<std::uint32_t>(u.x())) |
         (spread(static_cast<std::uint32_t>(u.y())) << 1);
}

/// The specialised kernel on the same contacts in another order (GS in another order: the
/// iterates differ, so this measures the throughput of the order, not its convergence).
void run_ordered(benchmark::State& state, Variant variant, Order order) {
  const Scene& sc = scene();
  std::vector<ContactSolve> keyed;
  KernelFeatures f;
  set_up(variant, keyed, f);
  std::vector<std::size_t> perm(keyed.size());
  for (std::size_t k = 0; k < perm.size(); ++k) perm[k] = k;
  if (order == Order::interleaved) {
    const std::size_t half = (perm.size() + 1) / 2;
    perm.clear();
    for (std::size_t k = 0; k < half; ++k) {
      perm.push_back(k);
      if (k + half < keyed.size()) perm.push_back(k + half);
    }
  } else if (order == Order::morton) {
    Vec2 lo = sc.point[0], hi = sc.point[0];
    for (const Vec2& p : sc.point) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    std::vector<std::uint32_t> code(perm.size());
    for (std::size_t k = 0; k < perm.size(); ++k) code[k] = morton(sc.point[k], lo, hi);
    std::stable_sort(perm.begin(), perm.end(),
                     [&](std::size_t a, std::size_t b) { return code[a] < code[b]; });
  } else {
    std::mt19937_64 rng(7);
    std::shuffle(perm.begin(), perm.end(), rng);
  }
  std::vector<ContactSolve> contacts(keyed.size());
  for (std::size_t k = 0; k < perm.size(); ++k) contacts[k] = keyed[perm[k]];
  SolverBodies bodies = sc.bodies;
  Nlgs nlgs(NlgsSettings{}, f);
  std::vector<std::uint32_t> schedule;
  nlgs.schedule(contacts, bodies, schedule);
  for (int k = 0; k < 20; ++k) nlgs.sweep(contacts, bodies, schedule);
  for (auto _ : state) {
    benchmark::DoNotOptimize(nlgs.sweep(contacts, bodies, schedule));
    benchmark::ClobberMemory();
  }
  const auto n = static_cast<double>(contacts.size());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(contacts.size()));
  state.counters["contacts"] = n;
  state.counters["updates_per_s"] =
      benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(nlgs.kernel_name());
}

// ---- Machine limits -----------------------------------------------------------------------------

/// STREAM copy b = a (16 B per element) or triad a = b + s c (24 B per element) over
/// `bytes` of arrays in all; bytes counted as STREAM does (no write-allocate traffic).
void run_stream(benchmark::State& state, bool triad, std::size_t bytes) {
  const std::size_t n = bytes / (triad ? 24 : 16);
  std::unique_ptr<double[]> a(new double[n]), b(new double[n]), c(new double[triad ? n : 1]);
  for (std::size_t k = 0; k < n; ++k) {  // first touch
    a[k] = 1.0;
    b[k] = 2.0;
    if (triad) c[k] = 0.5;
  }
  double* __restrict pa = a.get();
  double* __restrict pb = b.get();
  const double* __restrict pc = c.get();
  const double s = 3.0;
  for (auto _ : state) {
    if (triad) {
      for (std::size_t k = 0; k < n; ++k) pa[k] = pb[k] + s * pc[k];
    } else {
      for (std::size_t k = 0; k < n; ++k) pb[k] = pa[k];
    }
    benchmark::ClobberMemory();
  }
  const double moved = static_cast<double>(n) * (triad ? 24 : 16);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * moved));
  state.counters["array_bytes"] = static_cast<double>(bytes);
  state.counters["bandwidth_GBps"] =
      benchmark::Counter(moved / 1e9, benchmark::Counter::kIsIterationInvariantRate);
}

/// The cost of Nlgs::schedule (once per solve, before the sweeps) on the benchmark's list, and
/// the fraction of its contacts that follow one sharing a moving body, in list order and in
/// the schedule's order.
void BM_Schedule(benchmark::State& state) {
  const Scene& sc = scene();
  Nlgs nlgs(NlgsSettings{}, KernelFeatures{});
  std::vector<std::uint32_t> order;
  for (auto _ : state) {
    nlgs.schedule(sc.contacts, sc.bodies, order);
    benchmark::ClobberMemory();
  }
  auto moving = [&](Index b) {
    return sc.bodies.inv_mass[b] != Vec2::Zero() || sc.bodies.inv_inertia[b] != 0;
  };
  auto chained = [&](const ContactSolve& a, const ContactSolve& b) {
    for (Index x : {a.i, a.j})
      for (Index y : {b.i, b.j})
        if (x == y && moving(x)) return true;
    return false;
  };
  double in_list = 0, in_schedule = 0;
  for (std::size_t k = 1; k < order.size(); ++k) {
    in_list += chained(sc.contacts[k - 1], sc.contacts[k]);
    in_schedule += chained(sc.contacts[order[k - 1]], sc.contacts[order[k]]);
  }
  const auto n = static_cast<double>(sc.contacts.size());
  state.counters["contacts"] = n;
  state.counters["chained_in_list_order"] = in_list / (n - 1);
  state.counters["chained_in_schedule"] = in_schedule / (n - 1);
}

/// Scalar add + multiply throughput: 8 independent chains x = x * a + b (2 flops each), the
/// roof of a scalar kernel without FMA (the default x86-64 target has none).
void BM_Peak_ScalarFlops(benchmark::State& state) {
  double x[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  const double a = 0.999999, b = 1e-7;
  constexpr int kInner = 4096;
  for (auto _ : state) {
    for (int k = 0; k < kInner; ++k)
      for (double& v : x) v = v * a + b;
    benchmark::DoNotOptimize(x);
  }
  state.counters["flops_per_s"] =
      benchmark::Counter(16.0 * kInner, benchmark::Counter::kIsIterationInvariantRate);
}

/// Scalar division throughput: 8 independent chains x = a / x.
void BM_Peak_ScalarDivisions(benchmark::State& state) {
  double x[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  const double a = 1.0000001;
  constexpr int kInner = 1024;
  for (auto _ : state) {
    for (int k = 0; k < kInner; ++k)
      for (double& v : x) v = a / v;
    benchmark::DoNotOptimize(x);
  }
  state.counters["divisions_per_s"] =
      benchmark::Counter(8.0 * kInner, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  const Scene& sc = scene();  // settles now, so that the sizes are known
  const std::size_t ws = working_set_bytes(sc);
  std::fprintf(
      stderr, "bench_kernel: working set %.2f MB (%zu contacts x %zu B + %zu bodies x %d B)\n",
      ws / 1e6, sc.contacts.size(), sizeof(ContactSolve), sc.bodies.size(), kBodyBytesRead);
  const struct {
    const char* name;
    Variant variant;
    Kernel kernel;
  } kernels[] = {
    {"BM_Sweep_Specialised_Frictional", Variant::frictional, Kernel::specialised},
    {"BM_Sweep_Full_Frictional", Variant::frictional, Kernel::full},
    {"BM_Sweep_Before_Frictional", Variant::frictional, Kernel::before},
    {"BM_Sweep_ListOrder_Frictional", Variant::frictional, Kernel::list_order},
    {"BM_Sweep_Packed_Frictional", Variant::frictional, Kernel::packed},
    {"BM_Sweep_Packed_Rolling", Variant::rolling, Kernel::packed},
#if defined(__SSE2__)
    {"BM_Sweep_Simd_Frictional", Variant::frictional, Kernel::simd},
#endif
    {"BM_Sweep_Specialised_Rolling", Variant::rolling, Kernel::specialised},
    {"BM_Sweep_Full_Rolling", Variant::rolling, Kernel::full},
    {"BM_Sweep_Before_Rolling", Variant::rolling, Kernel::before},
    {"BM_Sweep_ListOrder_Rolling", Variant::rolling, Kernel::list_order},
    {"BM_Sweep_Specialised_Cohesion", Variant::cohesion, Kernel::specialised},
    {"BM_Sweep_Full_Cohesion", Variant::cohesion, Kernel::full},
    {"BM_Sweep_Before_Cohesion", Variant::cohesion, Kernel::before},
    {"BM_Sweep_ListOrder_Cohesion", Variant::cohesion, Kernel::list_order}
  };
  for (const auto& k : kernels) {
    const Variant variant = k.variant;
    const Kernel kernel = k.kernel;
    benchmark::RegisterBenchmark(k.name, [variant, kernel](benchmark::State& s) {
      run_sweeps(s, variant, kernel);
    })->Unit(benchmark::kMicrosecond);
  }
  const struct {
    const char* name;
    Variant variant;
    Order order;
  } orders[] = {{"BM_Order_Interleaved_Frictional", Variant::frictional, Order::interleaved},
                {"BM_Order_Morton_Frictional", Variant::frictional, Order::morton},
                {"BM_Order_Shuffled_Frictional", Variant::frictional, Order::shuffled},
                {"BM_Order_Interleaved_Rolling", Variant::rolling, Order::interleaved},
                {"BM_Order_Morton_Rolling", Variant::rolling, Order::morton},
                {"BM_Order_Shuffled_Rolling", Variant::rolling, Order::shuffled}};
  for (const auto& o : orders) {
    const Variant variant = o.variant;
    const Order order = o.order;
    benchmark::RegisterBenchmark(o.name, [variant, order](benchmark::State& s) {
      run_ordered(s, variant, order);
    })->Unit(benchmark::kMicrosecond);
  }
  // Arrays the size of the kernel's working set, 16 MB (the L3 of one core complex), 2 GB
  // (beyond every cache, the 512 MB the VM reports as L3 included).
  const struct {
    const char* name;
    std::size_t bytes;
  } sizes[] = {{"working_set", ws}, {"16MB", std::size_t{16} << 20}, {"2GB", std::size_t{2} << 30}};
  for (const auto& z : sizes) {
    const std::size_t bytes = z.bytes;
    benchmark::RegisterBenchmark((std::string("BM_Stream_Copy/") + z.name).c_str(),
                                 [bytes](benchmark::State& s) { run_stream(s, false, bytes); })
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark((std::string("BM_Stream_Triad/") + z.name).c_str(),
                                 [bytes](benchmark::State& s) { run_stream(s, true, bytes); })
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::RegisterBenchmark("BM_Schedule", BM_Schedule)->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_Peak_ScalarFlops", BM_Peak_ScalarFlops);
  benchmark::RegisterBenchmark("BM_Peak_ScalarDivisions", BM_Peak_ScalarDivisions);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
