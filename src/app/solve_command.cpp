#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/problem/problem_file.hpp"
#include "talus/problem/trace.hpp"
#ifdef TALUS_HAVE_PETSC
#include "talus/parallel/environment.hpp"
#include "talus/problem/petsc_tao.hpp"
#endif

namespace talus::app {

namespace {

struct SolveOptions {
  std::string problem, method = "nlgs", reference, trace, label, solution, tao_type = "tron",
                       petsc_options, tresca;
  problem::TraceSettings trace_settings;
  Real omega = 1.3;
  Real tao_box = 1e3;
  std::string tao_scaling = "jacobi";
  std::uint64_t seed = 1;
  bool overwrite = false;
  /// warm: the saved warm start; cold: zero impulses; else a solution file's impulses
  std::string start = "warm";
  bool frictionless = false;  ///< solve the problem with mu_s = mu_r = 0
  int shift_every = 1;        ///< apgd: the De Saxce shift's period
  bool no_restart = false;    ///< apgd: no gradient restart
};

int usage(const std::string& m, int rank) {
  return rank == 0 ? usage_error(m, "solve") : 2;
}

int solve(SolveOptions o, parallel::Comm comm);

}  // namespace

void add_solve_command(CLI::App& talus, Command& chosen) {
  auto o = std::make_shared<SolveOptions>();
  CLI::App* c = talus.add_subcommand(
      "solve",
      "Solve a contact problem saved by `talus run --save-problem` and record the error "
      "against solver time. From the problem's warm start until the contact-law residual is "
      "below --tolerance (on several ranks: the parallel DDM-NLGS, as in the run); the "
      "errors against --reference when given; the trace in the --trace CSV.");
  c->add_option("PROBLEM.h5", o->problem, "the contact problem file")->required()->type_name("");
  choices(c->add_option("--method", o->method,
                        "nlgs: fixed order (on several ranks: the parallel DDM-NLGS); shuffled: "
                        "one random order; relaxed: over-relaxation --omega; apgd: accelerated "
                        "projected gradient (Nesterov, adaptive step, gradient restart, De Saxce "
                        "shift for friction; one rank); tao: PETSc/Tao global solver "
                        "(bound-constrained QP, Tresca fixed point for friction)"),
          {"nlgs", "shuffled", "relaxed", "apgd", "tao"});
  c->add_option("--tolerance", o->trace_settings.tolerance,
                "stop when the contact-law residual is below T (> 0)")
      ->type_name("T")
      ->check(number("a number > 0", [](double x) { return x > 0; }));
  c->add_option("--max-iterations", o->trace_settings.max_iterations,
                "stop after N iterations (>= 1)")
      ->type_name("N")
      ->transform(integer("a number >= 1", [](double x) { return x >= 1 && x < 9e18; }));
  c->add_option("--max-seconds", o->trace_settings.max_seconds,
                "stop after S seconds of solver time (> 0)")
      ->type_name("S")
      ->check(number("a number > 0", [](double x) { return x > 0; }));
  c->add_option("--omega", o->omega, "relaxed: the over-relaxation factor W, in (0, 2)")
      ->type_name("W")
      ->check(number("a number in (0, 2)", [](double x) { return x > 0 && x < 2; }));
  c->add_option("--shift-every", o->shift_every,
                "apgd: iterations between updates of the De Saxce shift (1: at every iteration's "
                "extrapolated point; K > 1: frozen for K iterations, momentum restarted)")
      ->type_name("K")
      ->transform(integer("a whole number >= 1",
                          [](double x) { return x >= 1 && x == std::floor(x) && x < 2e9; }));
  c->add_flag("--no-restart", o->no_restart, "apgd: no gradient restart of the momentum");
  c->add_option("--seed", o->seed, "shuffled: the seed of the random order (>= 0)")
      ->type_name("S")
      ->transform(integer("a number >= 0", [](double x) { return x >= 0 && x < 1.8e19; }));
  c->add_option("--reference", o->reference,
                "a solution of this problem (--save-solution); the trace has the impulse and "
                "velocity errors against it")
      ->type_name("REF.h5");
  c->add_option("--trace", o->trace, "write the error against solver time to this CSV file")
      ->type_name("OUT.csv");
  c->add_option("--label", o->label,
                "the solve's name in the trace (default: the method, e.g. relaxed-1.3, "
                "tao-tron)")
      ->type_name("NAME")
      ->default_str("");
  c->add_option("--save-solution", o->solution,
                "write the solution (impulses, velocities) to this file, for --reference, "
                "--start or --tresca-bounds")
      ->type_name("OUT.h5");
  c->add_flag("--overwrite", o->overwrite,
              "replace an existing trace or solution file (default: refuse)");
  c->add_option("--start", o->start,
                "the initial impulses: warm (the problem's warm start), cold (zero), or those "
                "of a solution of this problem saved by --save-solution, to continue a solve")
      ->type_name("warm|cold|SOL.h5")
      ->check(
          needs("warm, cold or a solution file", [](const std::string& s) { return !s.empty(); }));
  c->add_flag("--frictionless", o->frictionless, "solve the problem with mu_s = mu_r = 0");
  c->add_option("--tao-type", o->tao_type,
                "tao: the Tao solver; bqpip: interior point, Newton systems by MUMPS's "
                "Cholesky factorisation (-ksp_type/-pc_type/-pc_factor_mat_solver_type "
                "override it), fixed variables removed, each infinite bound replaced by "
                "--tao-box F times the largest magnitude of the scaled QP's data (an error if "
                "the solution uses half of it), stopped on the QP's natural-map residual or "
                "after 50 iterations without gain")
      ->type_name("TYPE");
  choices(c->add_option("--tao-scaling", o->tao_scaling,
                        "tao: the QP's variables scaled by diag(W)^-1/2 (jacobi) or not (none)"),
          {"jacobi", "none"});
  c->add_option("--tao-box", o->tao_box,
                "tao bqpip: the factor F of the bounds that replace infinite ones (> 1)")
      ->type_name("F")
      ->check(number("a number > 1", [](double x) { return x > 1; }));
  c->add_option("--petsc-options", o->petsc_options,
                "tao: PETSc options, e.g. --petsc-options '-ksp_type cg -pc_type jacobi'")
      ->type_name("'OPTS'");
  c->add_option("--tresca-bounds", o->tresca,
                "tao: one Tresca QP with its bounds from SOL.h5's normal impulses, solved until "
                "its own natural-map residual is below T")
      ->type_name("SOL.h5");
  c->add_option("--sample-growth", o->trace_settings.sample_growth,
                "trace rows at iterations 1..10, then each time the count has grown by the "
                "factor G (> 1)")
      ->type_name("G")
      ->check(number("a number > 1", [](double x) { return x > 1; }));
  c->add_option("--rebuild-every", o->trace_settings.rebuild_every,
                "NLGS: the velocities rebuilt from the impulses every K sweeps and at every "
                "trace row, so that the round-off of the incremental updates does not build "
                "up (0: at the rows only)")
      ->type_name("K")
      ->transform(integer("a whole number >= 0",
                          [](double x) { return x >= 0 && x == std::floor(x) && x < 9e18; }));
  add_quiet_flag(*c);
  c->callback([&chosen, o] {
    chosen.needs_mpi = true;
    chosen.handles_signals = false;
    chosen.run = [o](parallel::Comm comm) { return solve(*o, comm); };
  });
}

namespace {

int solve(SolveOptions o, parallel::Comm comm) {
  const int rank = parallel::rank(comm), size = parallel::size(comm);
#ifndef TALUS_HAVE_PETSC
  if (o.method == "tao")
    return usage("--method tao: this talus was built without PETSc (see tools/setup.sh)", rank);
#endif
  namespace fs = std::filesystem;
  for (const std::string* f : {&o.trace, &o.solution})
    if (!f->empty() && fs::exists(*f) && !o.overwrite)
      return usage(*f + " exists; talus does not replace it: pass --overwrite", rank);
  if (o.label.empty()) {
    std::ostringstream os;
    os << (o.method == "tao" ? "tao-" + o.tao_type : o.method);
    if (o.method == "relaxed") os << "-" << o.omega;
    o.label = os.str();
  }
  try {
    problem::ContactProblem p = problem::read_problem(o.problem);
    std::string start_note = ", " + o.start + " start";
    if (o.start == "cold") {
      for (auto& c : p.contacts) c.rn = c.rt = c.rs = 0;
    } else if (o.start != "warm") {
      // A restart: the impulses of a solution of this problem (read_solution checks that it
      // is one); the velocities are rebuilt from them.
      const problem::Solution s0 = problem::read_solution(o.start, p);
      for (std::size_t k = 0; k < p.contacts.size(); ++k) {
        p.contacts[k].rn = s0.rn[k];
        p.contacts[k].rt = s0.rt[k];
        p.contacts[k].rs = s0.rs[k];
      }
      std::ostringstream os;
      os << ", start from " << o.start << " (" << s0.method << ", " << s0.iterations
         << " iterations, residual " << s0.residual << ")";
      start_note = os.str();
    }
    if (o.frictionless) {
      for (auto& c : p.contacts) {
        c.mu = c.mu_r_l = 0;
        c.rt = c.rs = 0;
      }
      p.features.rolling = false;
      p.source += " (frictionless)";
    }
    problem::Solution ref;
    if (!o.reference.empty()) ref = problem::read_solution(o.reference, p);
    const problem::Solution* refp = o.reference.empty() ? nullptr : &ref;
    if (rank == 0) {
      std::ostringstream os;
      os << "solve " << o.problem << ": " << p.n_contacts() << " contacts, " << p.n_bodies()
         << " bodies (" << p.source << ", step " << p.step << "), method " << o.label << " on "
         << size << (size > 1 ? " ranks" : " rank") << ", tolerance " << o.trace_settings.tolerance
         << start_note;
      log::info(os.str());
    }
    problem::TraceResult result;
    if (o.method == "tao") {
#ifdef TALUS_HAVE_PETSC
      problem::TaoSettings ts;
      ts.type = o.tao_type;
      ts.tolerance = o.trace_settings.tolerance;
      ts.max_seconds = o.trace_settings.max_seconds;
      ts.sample_growth = o.trace_settings.sample_growth;
      ts.max_inner =
          static_cast<int>(std::min<std::int64_t>(o.trace_settings.max_iterations, 1 << 30));
      ts.petsc_options = o.petsc_options;
      ts.scale = o.tao_scaling == "jacobi";
      ts.box_factor = o.tao_box;
      problem::Solution bounds;
      if (!o.tresca.empty()) {
        bounds = problem::read_solution(o.tresca, p);
        ts.tresca_bounds = &bounds;
      }
      result = problem::trace_tao(p, refp, ts, comm);
#endif
    } else if (o.method == "apgd") {
      solver::ApgdSettings as;
      as.shift_every = o.shift_every;
      as.restart = !o.no_restart;
      result = problem::trace_apgd(p, refp, as, o.trace_settings, comm);
    } else {
      problem::NlgsVariant v;
      v.name = o.label;
      v.shuffled = o.method == "shuffled";
      v.seed = o.seed;
      v.relaxation = o.method == "relaxed" ? o.omega : 1.0;
      result = problem::trace_nlgs(p, refp, v, o.trace_settings, comm);
    }
    if (rank == 0) {
      if (!o.trace.empty())
        problem::write_trace_csv(o.trace, o.label, size, fs::path(o.problem).stem().string(),
                                 result.points);
      if (!o.solution.empty()) problem::write_solution(o.solution, p, result.solution);
      const problem::TracePoint last =
          result.points.empty() ? problem::TracePoint{} : result.points.back();
      std::ostringstream os;
      os << std::setprecision(3) << "solve: " << (result.converged ? "converged" : "NOT converged")
         << " after " << last.iteration << " iterations";
      if (last.outer > 0) os << " (" << last.outer << " outer)";
      os << " in " << last.seconds << " s; residual " << last.error.residual;
      if (refp)
        os << ", impulse error " << last.error.impulse << ", velocity error "
           << last.error.velocity;
      if (!result.note.empty()) os << "; " << result.note;
      if (!o.trace.empty()) os << "; trace " << o.trace;
      if (!o.solution.empty()) os << "; solution " << o.solution;
      if (result.converged)
        log::info(os.str());
      else
        log::warning(os.str());
    }
    return 0;
  } catch (const InputError& e) {
    if (rank == 0)
      for (const auto& d : e.diagnostics()) log::error(d.format());
    return 2;
  } catch (const std::exception& e) {
    log::error(e.what());
    return 1;
  }
}

}  // namespace

}  // namespace talus::app
