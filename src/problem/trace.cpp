#include "talus/problem/trace.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>

#include "talus/core/error.hpp"
#include "talus/core/files.hpp"
#include "talus/core/log.hpp"
#include "talus/problem/ddm.hpp"

namespace talus::problem {

using contacts::ContactSolve;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Real w_norm2(const ContactSolve& c, Real dn, Real dt, Real ds) {
  return c.wnn * dn * dn + 2 * c.wnt * dn * dt + c.wtt * dt * dt + 2 * c.wtr * dt * ds +
         c.wrr * ds * ds;
}

/// The impulses (N, T, S per contact) before an iteration, to measure what it changes.
void snapshot(const std::vector<ContactSolve>& contacts, std::vector<Real>& before) {
  before.resize(3 * contacts.size());
  for (std::size_t q = 0; q < contacts.size(); ++q) {
    before[3 * q] = contacts[q].rn;
    before[3 * q + 1] = contacts[q].rt;
    before[3 * q + 2] = contacts[q].rs;
  }
}

}  // namespace

void Progress::report(const TracePoint& tp) {
  const double t = now();
  if (last_ < 0) last_ = t;
  if (t - last_ < every_) return;
  last_ = t;
  std::ostringstream os;
  os.precision(3);
  os << "solve: iteration " << tp.iteration;
  if (tp.outer > 0) os << " (outer " << tp.outer << ")";
  os << ", " << tp.seconds << " s, residual " << tp.error.residual;
  if (std::isfinite(tp.error.velocity)) os << ", velocity error " << tp.error.velocity;
  log::info(os.str());
}

Solution zero_solution(const ContactProblem& p) {
  Solution z;
  z.rn.assign(p.n_contacts(), 0.0);
  z.rt = z.rn;
  z.rs = z.rn;
  z.v = p.free.v;
  z.w = p.free.w;
  return z;
}

TraceResult trace_nlgs(const ContactProblem& p, const Solution* reference,
                       const NlgsVariant& variant, const TraceSettings& settings,
                       parallel::Comm comm) {
  TraceResult out;
  out.ranks = parallel::size(comm);
  ProblemDdm ddm(p, p.contacts, comm);
  std::vector<ContactSolve>& contacts = ddm.contacts();
  std::vector<std::size_t> ids = ddm.ids();
  if (variant.shuffled && contacts.size() > 1) {
    const int rank = parallel::rank(comm);
    std::vector<std::size_t> perm(contacts.size());
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    std::mt19937_64 rng(variant.seed + 0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(rank));
    std::shuffle(perm.begin(), perm.end(), rng);
    std::vector<ContactSolve> c2(contacts.size());
    std::vector<std::size_t> i2(ids.size());
    for (std::size_t k = 0; k < perm.size(); ++k) {
      c2[k] = contacts[perm[k]];
      i2[k] = ids[perm[k]];
    }
    contacts.swap(c2);
    ids.swap(i2);
  }
  solver::NlgsSettings ns;
  ns.relaxation = variant.relaxation;
  solver::Nlgs nlgs(ns, p.features);
  solver::SolverBodies& bodies = ddm.bodies();
  std::vector<std::uint32_t> order;
  nlgs.schedule(contacts, bodies, order);
  solver::Coupling* coupling = out.ranks > 1 ? &ddm : nullptr;
  Sampler sample(settings.sample_growth);
  Progress progress;
  const Solution zero = zero_solution(p);
  const bool many = out.ranks > 1;
  double seconds = 0;
  double sum_prev = 0;
  for (const auto& c : contacts) sum_prev += c.rn;
  std::vector<Real> before;
  const Real nan = std::numeric_limits<Real>::quiet_NaN();
  for (std::int64_t it = 1; it <= settings.max_iterations; ++it) {
    const bool take = sample(it) || it == settings.max_iterations;
    if (take) snapshot(contacts, before);
    const double t0 = now();
    const Real sum_n = nlgs.sweep(contacts, bodies, order);
    double glue = 0;
    if (coupling) coupling->average_interface(bodies, glue);
    double dt = now() - t0;
    // The velocities from the impulses again, before they are measured (the residual is
    // then that of the impulses, what is saved) and every rebuild_every sweeps: the sweeps
    // go on without the round-off their incremental updates have accumulated
    // (ProblemDdm::rebuild_bodies; collective: every rank at the same sweep).
    if (take || (settings.rebuild_every > 0 && it % settings.rebuild_every == 0)) {
      const double t1 = now();
      ddm.rebuild_bodies();
      dt += now() - t1;
    }
    seconds += dt;  // a rank's own time between samples; synchronised below
    if (!take) {
      sum_prev = sum_n;
      continue;
    }
    double sec = seconds;
    if (many) parallel::max_in_place(&sec, 1, comm);
    // Measures: criteria of this sweep, then errors of the iterate.
    double g[6] = {sum_prev, sum_n, 0, 0, glue, 0};
    for (std::size_t q = 0; q < contacts.size(); ++q) {
      const ContactSolve& c = contacts[q];
      g[2] += w_norm2(c, c.rn - before[3 * q], c.rt - before[3 * q + 1], c.rs - before[3 * q + 2]);
      g[3] += w_norm2(c, c.rn, c.rt, c.rs);
    }
    if (many) parallel::sum_in_place(g, 5, comm);
    TracePoint tp;
    tp.iteration = it;
    tp.seconds = sec;
    tp.sum_n = g[1] != 0 ? std::abs(g[1] - g[0]) / std::abs(g[1]) : 0.0;
    tp.quad = g[3] > 0 ? std::sqrt(g[2] / g[3]) : std::sqrt(g[2]);
    tp.gluing = g[3] > 0 ? std::sqrt(g[4] / g[3]) : std::sqrt(g[4]);
    double s[6];
    error_sums(p, contacts, ids, bodies, ddm.counted_bodies(), reference ? *reference : zero, s);
    if (many) parallel::sum_in_place(s, 6, comm);
    tp.error = errors_from_sums(s);
    if (!reference) tp.error.impulse = tp.error.velocity = nan;
    out.points.push_back(tp);
    progress.report(tp);
    sum_prev = sum_n;
    // Synchronise the clocks' start of the next segment.
    seconds = sec;
    if (tp.error.residual < settings.tolerance && tp.gluing < settings.tolerance) {
      out.converged = true;
      break;
    }
    if (sec > settings.max_seconds) break;
  }
  const std::vector<ContactSolve> all = ddm.gather_contacts(p);
  out.solution = solution_of(all, start_bodies(p, all));
  out.solution.method = variant.name;
  out.solution.residual = out.points.empty() ? 0 : out.points.back().error.residual;
  out.solution.iterations = out.points.empty() ? 0 : out.points.back().iteration;
  return out;
}

TraceResult trace_apgd(const ContactProblem& p, const Solution* reference,
                       const solver::ApgdSettings& apgd, const TraceSettings& settings,
                       parallel::Comm comm) {
  TraceResult out;
  out.ranks = parallel::size(comm);
  if (out.ranks > 1)
    throw InputError("--method apgd runs on one rank only (this solve has " +
                     std::to_string(out.ranks) + "): run it without mpiexec -n");
  std::vector<ContactSolve> contacts = p.contacts;
  solver::SolverBodies bodies;
  solver::Apgd solver(apgd, p.features);
  solver.start(contacts, p.free, bodies);
  Sampler sample(settings.sample_growth);
  Progress progress;
  const Solution zero = zero_solution(p);
  const Real nan = std::numeric_limits<Real>::quiet_NaN();
  double seconds = 0;
  std::vector<Real> before;
  for (std::int64_t it = 1; it <= settings.max_iterations; ++it) {
    const bool take = sample(it) || it == settings.max_iterations;
    if (take) snapshot(contacts, before);
    const double t0 = now();
    solver.iterate(contacts, bodies);  // the velocities are rebuilt from the impulses each time
    seconds += now() - t0;
    if (!take) continue;
    // The criteria of this iteration's change, as trace_nlgs's of a sweep.
    double sum_prev = 0, sum_n = 0, dwd = 0, rwr = 0;
    for (std::size_t q = 0; q < contacts.size(); ++q) {
      const ContactSolve& c = contacts[q];
      sum_prev += before[3 * q];
      sum_n += c.rn;
      dwd += w_norm2(c, c.rn - before[3 * q], c.rt - before[3 * q + 1], c.rs - before[3 * q + 2]);
      rwr += w_norm2(c, c.rn, c.rt, c.rs);
    }
    TracePoint tp;
    tp.iteration = it;
    tp.outer = solver.restarts();
    tp.seconds = seconds;
    tp.sum_n = sum_n != 0 ? std::abs(sum_n - sum_prev) / std::abs(sum_n) : 0.0;
    tp.quad = rwr > 0 ? std::sqrt(dwd / rwr) : std::sqrt(dwd);
    tp.error = errors(p, contacts, bodies, reference ? *reference : zero);
    if (!reference) tp.error.impulse = tp.error.velocity = nan;
    out.points.push_back(tp);
    progress.report(tp);
    if (tp.error.residual < settings.tolerance) {
      out.converged = true;
      break;
    }
    if (seconds > settings.max_seconds) break;
  }
  out.solution = solution_of(contacts, bodies);
  out.solution.method = "apgd";
  out.solution.residual = out.points.empty() ? 0 : out.points.back().error.residual;
  out.solution.iterations = out.points.empty() ? 0 : out.points.back().iteration;
  std::ostringstream os;
  os << solver.restarts() << " restarts, " << solver.backtracks()
     << " step halvings, last Lipschitz estimate " << solver.lipschitz();
  out.note = os.str();
  return out;
}

void write_trace_csv(const std::string& path, const std::string& label, int ranks,
                     const std::string& problem, const std::vector<TracePoint>& points) {
  std::ostringstream f;
  {
    f << "problem,method,ranks,iteration,outer,seconds,impulse_error,velocity_error,residual,"
         "sum_n,quad,gluing\n";
    f.precision(9);
    for (const TracePoint& t : points)
      f << problem << ',' << label << ',' << ranks << ',' << t.iteration << ',' << t.outer << ','
        << t.seconds << ',' << t.error.impulse << ',' << t.error.velocity << ',' << t.error.residual
        << ',' << t.sum_n << ',' << t.quad << ',' << t.gluing << '\n';
  }
  core::write_text_atomically(path, f.str());
}

}  // namespace talus::problem
