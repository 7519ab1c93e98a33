#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "commands.hpp"
#include "talus/core/build_info.hpp"
#include "talus/core/error.hpp"
#include "talus/core/log.hpp"
#include "talus/problem/problem_file.hpp"
#include "talus/problem/trace.hpp"
#ifdef TALUS_HAVE_PETSC
#include "talus/problem/petsc_tao.hpp"
#endif

namespace talus::app {

const char* kSolveHelp =
    "  talus solve PROBLEM.h5 [--method nlgs|shuffled|relaxed|tao] [--tolerance T]\n"
    "              [--max-iterations N] [--max-seconds S] [--omega W] [--seed S]\n"
    "              [--reference REF.h5] [--trace OUT.csv] [--label NAME]\n"
    "              [--save-solution OUT.h5] [--overwrite] [--tao-type TYPE]\n"
    "              [--tao-scaling jacobi|none] [--petsc-options 'OPTS']\n"
    "              [--start warm|cold|SOL.h5]\n"
    "              [--frictionless] [--tresca-bounds SOL.h5] [--sample-growth G]\n"
    "              [--tao-box F] [--rebuild-every K]\n"
    "      solve a contact problem saved by `talus run --save-problem`, from its warm\n"
    "      start (cold: from zero impulses; SOL.h5: from the impulses of a solution of\n"
    "      this problem saved by --save-solution, to continue a solve), until the\n"
    "      contact-law residual is below T (default 1e-10), recording the error against\n"
    "      solver time (errors against REF.h5 when given) in OUT.csv. --frictionless:\n"
    "      with mu_s = mu_r = 0.\n"
    "      nlgs: fixed order (on several ranks: the parallel DDM-NLGS); shuffled: one\n"
    "      random order; relaxed: over-relaxation W (default 1.3); tao: PETSc/Tao global\n"
    "      solver (bound-constrained QP, Tresca fixed point for friction; with\n"
    "      --tresca-bounds, one Tresca QP with its bounds from SOL.h5's normal impulses,\n"
    "      solved until its own natural-map residual is below T). --tao-scaling: the\n"
    "      QP's variables scaled by diag(W)^-1/2 (jacobi) or not (none).\n"
    "      --tao-type bqpip: interior point, Newton systems by MUMPS's Cholesky\n"
    "      factorisation (-ksp_type/-pc_type/-pc_factor_mat_solver_type override it),\n"
    "      fixed variables removed, each infinite bound replaced by F times the largest\n"
    "      magnitude of the scaled QP's data (an error if the solution uses half of it),\n"
    "      stopped on the QP's natural-map residual or after 50 iterations without gain.\n"
    "      Defaults: --max-iterations 100000, --max-seconds 600, --tao-type tron,\n"
    "      --tao-scaling jacobi, --tao-box 1000, --sample-growth 1.05 (trace rows at\n"
    "      iterations 1..10, then every 5 %), --rebuild-every 1000 (NLGS: the velocities\n"
    "      rebuilt from the impulses every K sweeps and at every trace row, so that the\n"
    "      round-off of the incremental updates does not build up; 0: at the rows only)\n";

namespace {

struct SolveOptions {
  std::string problem, method = "nlgs", reference, trace, label, solution, tao_type = "tron",
                       petsc_options, tresca;
  problem::TraceSettings trace_settings;
  Real omega = 1.3;
  Real tao_box = 1e3;
  bool tao_scaling = true;
  std::uint64_t seed = 1;
  bool overwrite = false;
  /// warm: the saved warm start; cold: zero impulses; else a solution file's impulses
  std::string start = "warm";
  bool frictionless = false;  ///< solve the problem with mu_s = mu_r = 0
};

int usage(const std::string& m, int rank) {
  if (rank == 0) {
    log::error(m);
    std::fprintf(stderr, "run 'talus --help' for usage\n");
  }
  return 2;
}

bool parse_real(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && *end == '\0' && std::isfinite(out);
}

}  // namespace

int solve_command(const std::vector<std::string>& args, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  SolveOptions o;
  for (std::size_t k = 1; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&]() -> const std::string* { return k + 1 < args.size() ? &args[++k] : nullptr; };
    auto number = [&](double& out) -> bool {
      const std::string* v = value();
      return v && parse_real(*v, out);
    };
    double x = 0;
    if (a == "--help" || a == "-h") {
      if (rank == 0) std::fputs(kSolveHelp, stdout);
      return 0;
    }
    if (a == "--method") {
      const std::string* v = value();
      if (!v) return usage("--method needs nlgs, shuffled, relaxed or tao", rank);
      o.method = *v;
    } else if (a == "--tolerance") {
      if (!number(x) || !(x > 0)) return usage("--tolerance needs a number > 0", rank);
      o.trace_settings.tolerance = x;
    } else if (a == "--max-iterations") {
      if (!number(x) || x < 1) return usage("--max-iterations needs a number >= 1", rank);
      o.trace_settings.max_iterations = static_cast<std::int64_t>(x);
    } else if (a == "--max-seconds") {
      if (!number(x) || !(x > 0)) return usage("--max-seconds needs a number > 0", rank);
      o.trace_settings.max_seconds = x;
    } else if (a == "--sample-growth") {
      if (!number(x) || !(x > 1)) return usage("--sample-growth needs a number > 1", rank);
      o.trace_settings.sample_growth = x;
    } else if (a == "--rebuild-every") {
      if (!number(x) || x < 0 || x != std::floor(x))
        return usage("--rebuild-every needs a whole number >= 0", rank);
      o.trace_settings.rebuild_every = static_cast<std::int64_t>(x);
    } else if (a == "--omega") {
      if (!number(x) || !(x > 0 && x < 2)) return usage("--omega needs a number in (0, 2)", rank);
      o.omega = x;
    } else if (a == "--tao-box") {
      if (!number(x) || !(x > 1)) return usage("--tao-box needs a number > 1", rank);
      o.tao_box = x;
    } else if (a == "--tao-scaling") {
      const std::string* v = value();
      if (!v || (*v != "jacobi" && *v != "none"))
        return usage("--tao-scaling needs jacobi or none", rank);
      o.tao_scaling = *v == "jacobi";
    } else if (a == "--seed") {
      if (!number(x) || x < 0) return usage("--seed needs a number >= 0", rank);
      o.seed = static_cast<std::uint64_t>(x);
    } else if (a == "--reference" || a == "--trace" || a == "--label" || a == "--save-solution" ||
               a == "--tao-type" || a == "--petsc-options" || a == "--tresca-bounds") {
      const std::string* v = value();
      if (!v) return usage(a + " needs a value", rank);
      if (a == "--reference") o.reference = *v;
      if (a == "--trace") o.trace = *v;
      if (a == "--label") o.label = *v;
      if (a == "--save-solution") o.solution = *v;
      if (a == "--tao-type") o.tao_type = *v;
      if (a == "--petsc-options") o.petsc_options = *v;
      if (a == "--tresca-bounds") o.tresca = *v;
    } else if (a == "--start") {
      const std::string* v = value();
      if (!v || v->empty()) return usage("--start needs warm, cold or a solution file", rank);
      o.start = *v;
    } else if (a == "--frictionless") {
      o.frictionless = true;
    } else if (a == "--overwrite") {
      o.overwrite = true;
    } else if (a == "-q" || a == "--quiet") {
      log::set_level(log::Level::warning);
    } else if (!a.empty() && a[0] == '-') {
      return usage("unknown option '" + a + "'", rank);
    } else if (o.problem.empty()) {
      o.problem = a;
    } else {
      return usage("more than one problem file given", rank);
    }
  }
  if (o.problem.empty()) return usage("solve needs a problem file (PROBLEM.h5)", rank);
  if (o.method != "nlgs" && o.method != "shuffled" && o.method != "relaxed" && o.method != "tao")
    return usage("--method '" + o.method + "': expected nlgs, shuffled, relaxed or tao", rank);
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
      ts.scale = o.tao_scaling;
      ts.box_factor = o.tao_box;
      problem::Solution bounds;
      if (!o.tresca.empty()) {
        bounds = problem::read_solution(o.tresca, p);
        ts.tresca_bounds = &bounds;
      }
      result = problem::trace_tao(p, refp, ts, comm);
#endif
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

}  // namespace talus::app
