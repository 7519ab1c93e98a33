#include "talus/problem/petsc_tao.hpp"

#include <petscksp.h>
#include <petscmat.h>
#include <petsctao.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "talus/core/error.hpp"
#include "talus/laws/local_problem.hpp"

namespace talus::problem {

namespace {

void check(PetscErrorCode e, const char* what) {
  if (e != 0) {
    std::ostringstream os;
    os << "PETSc failed in " << what << " (error code " << static_cast<int>(e) << ")";
    throw RuntimeError(os.str());
  }
}

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// PETSc is initialised on first use (on top of the MPI talus started) and left running:
/// finalising it before MPI_Finalize would need a hook in parallel::Environment, and a
/// second initialisation after a finalise is not supported.
void ensure_petsc(const std::string& options) {
  PetscBool up = PETSC_FALSE;
  PetscInitialized(&up);
  if (!up) {
    // talus handles SIGTERM/SIGINT itself; PETSc must not install its handlers.
    check(PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr), "PetscOptionsSetValue");
    check(PetscInitializeNoArguments(), "PetscInitialize");
  }
  if (!options.empty()) check(PetscOptionsInsertString(nullptr, options.c_str()), "options");
}

/// RAII for PETSc objects.
template <class T, PetscErrorCode (*Destroy)(T*)>
struct Own {
  T obj = nullptr;
  ~Own() {
    if (obj) Destroy(&obj);
  }
  Own() = default;
  Own(const Own&) = delete;
  Own& operator=(const Own&) = delete;
};

struct Context {
  const ContactProblem* p = nullptr;
  const Solution* reference = nullptr;
  const TaoSettings* settings = nullptr;
  parallel::Comm comm{};  ///< set by trace_tao
  int dofs = 2;           // per contact: N, T (and S with rolling)
  Mat W = nullptr;        ///< D W D
  Vec b = nullptr;        ///< D b
  Vec scale = nullptr;    ///< D: r = D y
  Vec rwork = nullptr;
  VecScatter to_all = nullptr;
  Vec all = nullptr;
  TraceResult* out = nullptr;
  Sampler* sample = nullptr;
  Solution zero;
  std::int64_t inner_total = 0;
  std::int64_t outer = 0;
  double solver_seconds = 0;
  double last_exit = 0;
  bool stop = false;
  Progress progress;
  /// Interior-point types (bqpip): their own stopping test on the natural-map residual of
  /// the QP (with the true, possibly infinite bounds), and the best iterate seen.
  bool interior = false;
  Vec lo = nullptr, hi = nullptr;  ///< the QP's true bounds (infinite where it has none)
  Vec grad = nullptr;
  PetscReal bnorm = 1;
  Real ip_target = 0;
  Real ip_best = std::numeric_limits<Real>::infinity();
  std::int64_t ip_best_at = 0;
  std::int64_t ip_its = 0;
  Vec ip_best_x = nullptr;
  /// The QP Tao sees: W, b and a work vector (all variables) or, for interior-point types, the
  /// reduced QP over the variables that are not fixed (lower bound = upper bound), keep their
  /// indices and full the full iterate they are copied into.
  Mat Wt = nullptr;
  Vec bt = nullptr, twork = nullptr;
  IS keep = nullptr;
  Vec full = nullptr;
};

/// Full impulse vector on every rank, into the problem's contacts.
/// x holds the scaled variables y; the impulses are r = D y.
std::vector<contacts::ContactSolve> gather(Context& c, Vec x) {
  check(VecPointwiseMult(c.rwork, x, c.scale), "VecPointwiseMult");
  check(VecScatterBegin(c.to_all, c.rwork, c.all, INSERT_VALUES, SCATTER_FORWARD), "scatter");
  check(VecScatterEnd(c.to_all, c.rwork, c.all, INSERT_VALUES, SCATTER_FORWARD), "scatter");
  const PetscScalar* a = nullptr;
  check(VecGetArrayRead(c.all, &a), "VecGetArrayRead");
  std::vector<contacts::ContactSolve> cs = c.p->contacts;
  for (std::size_t k = 0; k < cs.size(); ++k) {
    cs[k].rn = a[c.dofs * k];
    cs[k].rt = a[c.dofs * k + 1];
    cs[k].rs = c.dofs == 3 ? a[c.dofs * k + 2] : 0.0;
  }
  check(VecRestoreArrayRead(c.all, &a), "VecRestoreArrayRead");
  return cs;
}

TracePoint measure(Context& c, const std::vector<contacts::ContactSolve>& cs) {
  const solver::SolverBodies bodies = start_bodies(*c.p, cs);
  TracePoint tp;
  tp.iteration = c.inner_total;
  tp.outer = c.outer;
  double sec = c.solver_seconds;
  parallel::max_in_place(&sec, 1, c.comm);
  tp.seconds = sec;
  tp.error = errors(*c.p, cs, bodies, c.reference ? *c.reference : c.zero);
  if (!c.reference) tp.error.impulse = tp.error.velocity = std::numeric_limits<Real>::quiet_NaN();
  Real sum = 0;
  for (const auto& k : cs) sum += k.rn;
  tp.sum_n = sum;  // replaced by the change below
  return tp;
}

/// An infinite bound (PETSC_INFINITY is a finite double, PETSC_MAX_REAL / 4).
bool unbounded(PetscReal v) {
  return !(std::abs(v) < 1e300);
}

/// The natural-map residual of the bound-constrained QP in the scaled variables (its true
/// bounds), |y - P(y - (D W D y + D b))| / |D b|: zero exactly at a solution of the QP.
PetscErrorCode natural_residual(Context& c, Vec x, PetscReal* r) {
  PetscCall(MatMult(c.W, x, c.grad));
  PetscCall(VecAXPY(c.grad, 1.0, c.b));
  PetscCall(VecAYPX(c.grad, -1.0, x));
  PetscCall(VecMedian(c.lo, c.grad, c.hi, c.grad));
  PetscCall(VecAXPY(c.grad, -1.0, x));
  PetscCall(VecNorm(c.grad, NORM_2, r));
  *r /= c.bnorm;
  return 0;
}

PetscErrorCode objective_gradient(Tao, Vec x, PetscReal* f, Vec g, void* ctx) {
  auto* c = static_cast<Context*>(ctx);
  // g = W x + b; f = 0.5 x^T W x + b^T x = 0.5 x^T (g + b).
  PetscCall(MatMult(c->Wt, x, g));
  PetscCall(VecAXPY(g, 1.0, c->bt));
  PetscCall(VecWAXPY(c->twork, 1.0, g, c->bt));
  PetscScalar dot = 0;
  PetscCall(VecDot(x, c->twork, &dot));
  *f = 0.5 * dot;
  return 0;
}

PetscErrorCode hessian(Tao, Vec, Mat, Mat, void*) {
  return 0;  // W is constant
}

/// Counts an inner iteration and samples the trace; true when the time budget is spent.
bool on_iteration(Context& c, Vec x) {
  ++c.inner_total;
  if (!(*c.sample)(c.inner_total)) return false;
  const auto cs = gather(c, x);
  TracePoint tp = measure(c, cs);
  c.out->points.push_back(tp);
  c.progress.report(tp);
  if (tp.seconds > c.settings->max_seconds) c.stop = true;
  return c.stop;
}

PetscErrorCode monitor(Tao tao, void* ctx) {
  auto* c = static_cast<Context*>(ctx);
  if (c->interior) {
    // BQPIP's own test, sqrt(duality gap + dual infeasibility) against gatol, cannot reach
    // round-off (the square root of the gap): stop on the QP's natural-map residual instead,
    // or when it has not improved for kStall iterations; keep the best iterate.
    constexpr std::int64_t kStall = 50;
    Vec x = nullptr;
    PetscCall(TaoGetSolution(tao, &x));
    if (c->keep) {
      PetscCall(VecISCopy(c->full, c->keep, SCATTER_FORWARD, x));
      x = c->full;
    }
    PetscReal r = 0;
    PetscCall(natural_residual(*c, x, &r));
    ++c->ip_its;
    if (r < c->ip_best) {
      c->ip_best = r;
      c->ip_best_at = c->ip_its;
      PetscCall(VecCopy(x, c->ip_best_x));
    }
    if (r < c->ip_target || c->ip_its - c->ip_best_at >= kStall)
      PetscCall(TaoSetConvergedReason(tao, TAO_CONVERGED_USER));
  }
  c->solver_seconds += now() - c->last_exit;
  PetscInt its = 0;
  PetscCall(TaoGetIterationNumber(tao, &its));
  if (its > 0) {
    Vec x = nullptr;
    PetscCall(TaoGetSolution(tao, &x));
    if (c->keep) x = c->full;  // copied above
    if (on_iteration(*c, x)) PetscCall(TaoSetConvergedReason(tao, TAO_CONVERGED_USER));
  }
  c->last_exit = now();
  return 0;
}

}  // namespace

TraceResult trace_tao(const ContactProblem& p, const Solution* reference,
                      const TaoSettings& settings, parallel::Comm comm) {
  ensure_petsc(settings.petsc_options);
  TraceResult out;
  const int rank = parallel::rank(comm), size = parallel::size(comm);
  out.ranks = size;
  Context c;
  c.p = &p;
  c.reference = reference;
  c.settings = &settings;
  c.comm = comm;
  c.out = &out;
  c.zero = zero_solution(p);
  c.dofs = p.features.rolling ? 3 : 2;
  const PetscInt d = c.dofs;
  const auto m = static_cast<PetscInt>(p.n_contacts());
  const auto nb = static_cast<PetscInt>(p.n_bodies());
  const PetscInt c_lo = m * rank / size, c_hi = m * (rank + 1) / size;
  const PetscInt b_lo = nb * rank / size, b_hi = nb * (rank + 1) / size;

  // H (contact rows x body columns), M^-1 as a vector over the body dofs.
  Own<Mat, MatDestroy> H, HD, W;
  check(MatCreateAIJ(comm, d * (c_hi - c_lo), 3 * (b_hi - b_lo), d * m, 3 * nb, 6, nullptr, 6,
                     nullptr, &H.obj),
        "MatCreateAIJ(H)");
  check(MatSetOption(H.obj, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_FALSE), "MatSetOption");
  for (PetscInt k = c_lo; k < c_hi; ++k) {
    const auto& cs = p.contacts[static_cast<std::size_t>(k)];
    const Vec2 t = perp_cw(cs.n);
    const PetscInt i = 3 * cs.i, j = 3 * cs.j;
    const PetscInt rn = d * k, rt = d * k + 1;
    const PetscInt cols_n[4] = {i, i + 1, j, j + 1};
    const PetscScalar vals_n[4] = {cs.n.x(), cs.n.y(), -cs.n.x(), -cs.n.y()};
    check(MatSetValues(H.obj, 1, &rn, 4, cols_n, vals_n, INSERT_VALUES), "MatSetValues");
    const PetscInt cols_t[6] = {i, i + 1, i + 2, j, j + 1, j + 2};
    const PetscScalar vals_t[6] = {t.x(), t.y(), cs.ri, -t.x(), -t.y(), cs.rj};
    check(MatSetValues(H.obj, 1, &rt, 6, cols_t, vals_t, INSERT_VALUES), "MatSetValues");
    if (d == 3) {
      const PetscInt rr = d * k + 2;
      const PetscInt cols_r[2] = {i + 2, j + 2};
      const PetscScalar vals_r[2] = {1.0, -1.0};
      check(MatSetValues(H.obj, 1, &rr, 2, cols_r, vals_r, INSERT_VALUES), "MatSetValues");
    }
  }
  check(MatAssemblyBegin(H.obj, MAT_FINAL_ASSEMBLY), "MatAssembly(H)");
  check(MatAssemblyEnd(H.obj, MAT_FINAL_ASSEMBLY), "MatAssembly(H)");
  Own<Vec, VecDestroy> minv, vfree, b, x, lo, hi, work, all;
  check(MatCreateVecs(H.obj, &minv.obj, &b.obj), "MatCreateVecs");
  check(VecDuplicate(minv.obj, &vfree.obj), "VecDuplicate");
  for (PetscInt q = b_lo; q < b_hi; ++q) {
    const auto k = static_cast<std::size_t>(q);
    const PetscInt idx[3] = {3 * q, 3 * q + 1, 3 * q + 2};
    const PetscScalar im[3] = {p.free.inv_mass[k].x(), p.free.inv_mass[k].y(),
                               p.free.inv_inertia[k]};
    const PetscScalar vf[3] = {p.free.v[k].x(), p.free.v[k].y(), p.free.w[k]};
    check(VecSetValues(minv.obj, 3, idx, im, INSERT_VALUES), "VecSetValues");
    check(VecSetValues(vfree.obj, 3, idx, vf, INSERT_VALUES), "VecSetValues");
  }
  for (Vec v : {minv.obj, vfree.obj}) {
    check(VecAssemblyBegin(v), "VecAssembly");
    check(VecAssemblyEnd(v), "VecAssembly");
  }
  // W = (H M^-1) H^T, assembled.
  check(MatDuplicate(H.obj, MAT_COPY_VALUES, &HD.obj), "MatDuplicate");
  check(MatDiagonalScale(HD.obj, nullptr, minv.obj), "MatDiagonalScale");
  check(MatMatTransposeMult(HD.obj, H.obj, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &W.obj),
        "MatMatTransposeMult");
  // b = H v_free + shift.
  check(MatMult(H.obj, vfree.obj, b.obj), "MatMult");
  for (PetscInt k = c_lo; k < c_hi; ++k) {
    const auto& cs = p.contacts[static_cast<std::size_t>(k)];
    const PetscInt idx[3] = {d * k, d * k + 1, d * k + 2};
    const PetscScalar sh[3] = {cs.shift_n, cs.shift_t, cs.shift_r};
    check(VecSetValues(b.obj, d, idx, sh, ADD_VALUES), "VecSetValues");
  }
  check(VecAssemblyBegin(b.obj), "VecAssembly");
  check(VecAssemblyEnd(b.obj), "VecAssembly");
  Own<Vec, VecDestroy> scale, grad, rwork;
  for (Vec* v : {&x.obj, &lo.obj, &hi.obj, &work.obj, &scale.obj, &grad.obj, &rwork.obj})
    check(VecDuplicate(b.obj, v), "VecDuplicate");
  // Jacobi scaling r = D y, D = diag(W)^-1/2: the scaled Hessian D W D has a unit diagonal
  // (the N, T and S rows of W differ by orders of magnitude).
  if (settings.scale) {
    check(MatGetDiagonal(W.obj, scale.obj), "MatGetDiagonal");
    PetscScalar* s = nullptr;
    check(VecGetArray(scale.obj, &s), "VecGetArray");
    for (PetscInt q = 0; q < d * (c_hi - c_lo); ++q) {
      if (!(s[q] > 0)) throw RuntimeError("PETSc/Tao: a contact row of W has a zero diagonal");
      s[q] = 1 / std::sqrt(s[q]);
    }
    check(VecRestoreArray(scale.obj, &s), "VecRestoreArray");
    check(MatDiagonalScale(W.obj, scale.obj, scale.obj), "MatDiagonalScale");
    check(VecPointwiseMult(b.obj, b.obj, scale.obj), "VecPointwiseMult");
  } else {
    check(VecSet(scale.obj, 1.0), "VecSet");
  }
  // Warm start, clamped to N >= -Na, in the scaled variables.
  for (PetscInt k = c_lo; k < c_hi; ++k) {
    const auto& cs = p.contacts[static_cast<std::size_t>(k)];
    const PetscInt idx[3] = {d * k, d * k + 1, d * k + 2};
    const PetscScalar r[3] = {std::max(cs.rn, -cs.na), cs.rt, cs.rs};
    check(VecSetValues(x.obj, d, idx, r, INSERT_VALUES), "VecSetValues");
  }
  check(VecAssemblyBegin(x.obj), "VecAssembly");
  check(VecAssemblyEnd(x.obj), "VecAssembly");
  check(VecPointwiseDivide(x.obj, x.obj, scale.obj), "VecPointwiseDivide");
  Own<VecScatter, VecScatterDestroy> to_all;
  check(VecScatterCreateToAll(x.obj, &to_all.obj, &all.obj), "VecScatterCreateToAll");
  c.W = c.Wt = W.obj;
  c.b = c.bt = b.obj;
  c.twork = work.obj;
  c.scale = scale.obj;
  c.rwork = rwork.obj;
  c.to_all = to_all.obj;
  c.all = all.obj;

  PetscReal bnorm = 0;
  check(VecNorm(b.obj, NORM_2, &bnorm), "VecNorm");
  bnorm = std::max(bnorm, PetscReal(1e-300));
  c.lo = lo.obj;
  c.hi = hi.obj;
  c.grad = grad.obj;
  c.bnorm = bnorm;
  auto qp_residual = [&]() {
    PetscReal r = 0;
    check(natural_residual(c, x.obj, &r), "natural_residual");
    return r;
  };
  // Interior-point types take finite bounds only (BQPIP fails on infinite ones, "Inf or
  // NaN"): they get their own copies with every infinite bound replaced by a finite one.
  c.interior = settings.type == "bqpip";
  Own<Vec, VecDestroy> lo_ip, hi_ip, best;
  if (c.interior) {
    for (Vec* v : {&lo_ip.obj, &hi_ip.obj, &best.obj})
      check(VecDuplicate(b.obj, v), "VecDuplicate");
    c.ip_best_x = best.obj;
  }
  Real box = 0, max_box_use = 0;
  // The stand-in for an infinite bound: box_factor times the largest magnitude the QP
  // knows of in the scaled variables (finite bounds, the start, |D b|_inf — one contact's
  // unconstrained impulse, the scaled diagonal being 1 — and the check's normal impulses).
  // It must be inactive at the solution: checked after the solve.
  auto finite_bounds = [&](Vec xs, Vec lo_f, Vec hi_f) {
    const PetscScalar *la = nullptr, *ha = nullptr, *xa = nullptr, *ba = nullptr, *sa = nullptr;
    check(VecGetArrayRead(lo.obj, &la), "VecGetArrayRead");
    check(VecGetArrayRead(hi.obj, &ha), "VecGetArrayRead");
    check(VecGetArrayRead(xs, &xa), "VecGetArrayRead");
    check(VecGetArrayRead(b.obj, &ba), "VecGetArrayRead");
    check(VecGetArrayRead(scale.obj, &sa), "VecGetArrayRead");
    PetscReal big = 0;
    const PetscInt n_local = d * (c_hi - c_lo);
    for (PetscInt q = 0; q < n_local; ++q) {
      for (const PetscReal v : {la[q], ha[q], xa[q], ba[q]})
        if (!unbounded(v)) big = std::max(big, std::abs(v));
    }
    if (settings.tresca_bounds)
      for (PetscInt k = c_lo; k < c_hi; ++k)
        big = std::max(big, std::abs(settings.tresca_bounds->rn[static_cast<std::size_t>(k)] /
                                     sa[d * (k - c_lo)]));
    check(VecRestoreArrayRead(lo.obj, &la), "VecRestoreArrayRead");
    check(VecRestoreArrayRead(hi.obj, &ha), "VecRestoreArrayRead");
    check(VecRestoreArrayRead(xs, &xa), "VecRestoreArrayRead");
    check(VecRestoreArrayRead(b.obj, &ba), "VecRestoreArrayRead");
    check(VecRestoreArrayRead(scale.obj, &sa), "VecRestoreArrayRead");
    parallel::max_in_place(&big, 1, comm);
    big = settings.box_factor * std::max(big, PetscReal(1e-300));
    check(VecCopy(lo.obj, lo_f), "VecCopy");
    check(VecCopy(hi.obj, hi_f), "VecCopy");
    PetscScalar *lf = nullptr, *hf = nullptr;
    check(VecGetArray(lo_f, &lf), "VecGetArray");
    check(VecGetArray(hi_f, &hf), "VecGetArray");
    for (PetscInt q = 0; q < n_local; ++q) {
      if (unbounded(lf[q])) lf[q] = -big;
      if (unbounded(hf[q])) hf[q] = big;
    }
    check(VecRestoreArray(lo_f, &lf), "VecRestoreArray");
    check(VecRestoreArray(hi_f, &hf), "VecRestoreArray");
    return big;
  };
  // How much of the finite stand-in the solution uses: max |y_i| / box over the variables
  // whose true bound is infinite (0 when there are none).
  auto box_use = [&](Vec xs) {
    const PetscScalar *la = nullptr, *ha = nullptr, *xa = nullptr;
    check(VecGetArrayRead(lo.obj, &la), "VecGetArrayRead");
    check(VecGetArrayRead(hi.obj, &ha), "VecGetArrayRead");
    check(VecGetArrayRead(xs, &xa), "VecGetArrayRead");
    PetscReal use = 0;
    for (PetscInt q = 0; q < d * (c_hi - c_lo); ++q)
      if (unbounded(la[q]) || unbounded(ha[q])) use = std::max(use, std::abs(xa[q]));
    check(VecRestoreArrayRead(lo.obj, &la), "VecRestoreArrayRead");
    check(VecRestoreArrayRead(hi.obj, &ha), "VecRestoreArrayRead");
    check(VecRestoreArrayRead(xs, &xa), "VecRestoreArrayRead");
    parallel::max_in_place(&use, 1, comm);
    return use / box;
  };
  // A Tao of the configured type on the QP with Hessian H (W, or its reduced block).
  auto make_tao = [&](Tao* t, Mat H) {
    check(TaoCreate(comm, t), "TaoCreate");
    check(TaoSetType(*t, settings.type.c_str()), "TaoSetType");
    if (c.interior) {
      // The Newton systems of an interior-point method, W + diag(z/g + s/t), are solved
      // exactly by default: a sparse Cholesky factorisation by MUMPS (BQPIP's default, CG
      // to a relative mu/10, cannot give round-off). The options -ksp_type, -pc_type and
      // -pc_factor_mat_solver_type (BQPIP's KSP has the Tao's prefix) override it.
      KSP ksp = nullptr;
      PC pc = nullptr;
      check(TaoGetKSP(*t, &ksp), "TaoGetKSP");
      check(KSPSetType(ksp, KSPPREONLY), "KSPSetType");
      check(KSPGetPC(ksp, &pc), "KSPGetPC");
      check(PCSetType(pc, PCCHOLESKY), "PCSetType");
      check(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS), "PCFactorSetMatSolverType");
    }
    check(TaoSetObjectiveAndGradient(*t, nullptr, objective_gradient, &c),
          "TaoSetObjectiveAndGradient");
    check(TaoSetHessian(*t, H, H, hessian, &c), "TaoSetHessian");
    check(TaoSetMonitor(*t, monitor, &c, nullptr), "TaoSetMonitor");
  };
  Own<Tao, TaoDestroy> tao;
  if (!c.interior) make_tao(&tao.obj, W.obj);
  // Interior-point types: one QP over the variables that are not fixed (BQPIP cannot keep
  // a variable with equal bounds strictly inside them: its slacks g + t = 0 degenerate).
  // Its start is x's kept part (x in the box); the best iterate seen ends in x.
  auto solve_reduced = [&](Vec lo_f, Vec hi_f) {
    const PetscInt n_local = d * (c_hi - c_lo);
    PetscInt first = 0;
    check(VecGetOwnershipRange(x.obj, &first, nullptr), "VecGetOwnershipRange");
    std::vector<PetscInt> idx;
    Own<Vec, VecDestroy> xf, bf;
    check(VecDuplicate(x.obj, &xf.obj), "VecDuplicate");
    check(VecDuplicate(x.obj, &bf.obj), "VecDuplicate");
    {
      const PetscScalar *la = nullptr, *ha = nullptr, *xa = nullptr;
      PetscScalar* fa = nullptr;
      check(VecGetArrayRead(lo_f, &la), "VecGetArrayRead");
      check(VecGetArrayRead(hi_f, &ha), "VecGetArrayRead");
      check(VecGetArrayRead(x.obj, &xa), "VecGetArrayRead");
      check(VecGetArray(xf.obj, &fa), "VecGetArray");
      for (PetscInt q = 0; q < n_local; ++q) {
        const bool fixed = !(la[q] < ha[q]);
        fa[q] = fixed ? xa[q] : 0.0;  // the fixed variables' values (x is in the box)
        if (!fixed) idx.push_back(first + q);
      }
      check(VecRestoreArrayRead(lo_f, &la), "VecRestoreArrayRead");
      check(VecRestoreArrayRead(hi_f, &ha), "VecRestoreArrayRead");
      check(VecRestoreArrayRead(x.obj, &xa), "VecRestoreArrayRead");
      check(VecRestoreArray(xf.obj, &fa), "VecRestoreArray");
    }
    const auto kept =
        static_cast<PetscInt>(parallel::sum(static_cast<long long>(idx.size()), comm));
    if (kept == 0) return TAO_CONVERGED_USER;  // every variable is fixed: x solves the QP
    Own<IS, ISDestroy> keep;
    check(ISCreateGeneral(comm, static_cast<PetscInt>(idx.size()), idx.data(), PETSC_COPY_VALUES,
                          &keep.obj),
          "ISCreateGeneral");
    // The reduced QP: W_KK, (b + W x_fixed)_K, bounds and start restricted to K.
    check(MatMult(W.obj, xf.obj, bf.obj), "MatMult");
    check(VecAXPY(bf.obj, 1.0, b.obj), "VecAXPY");
    Own<Mat, MatDestroy> wr;
    check(MatCreateSubMatrix(W.obj, keep.obj, keep.obj, MAT_INITIAL_MATRIX, &wr.obj),
          "MatCreateSubMatrix");
    Own<Vec, VecDestroy> xr, br, lr, hr, tw;
    check(MatCreateVecs(wr.obj, &xr.obj, &br.obj), "MatCreateVecs");
    for (Vec* v : {&lr.obj, &hr.obj, &tw.obj}) check(VecDuplicate(xr.obj, v), "VecDuplicate");
    const std::pair<Vec, Vec> copies[] = {
        {x.obj, xr.obj}, {bf.obj, br.obj}, {lo_f, lr.obj}, {hi_f, hr.obj}};
    for (const auto& [from, to] : copies)
      check(VecISCopy(from, keep.obj, SCATTER_REVERSE, to), "VecISCopy");
    c.Wt = wr.obj;
    c.bt = br.obj;
    c.twork = tw.obj;
    c.keep = keep.obj;
    c.full = x.obj;  // the monitor copies the reduced iterate into x (fixed part kept)
    Own<Tao, TaoDestroy> t;
    make_tao(&t.obj, wr.obj);
    check(TaoSetSolution(t.obj, xr.obj), "TaoSetSolution");
    check(TaoSetVariableBounds(t.obj, lr.obj, hr.obj), "TaoSetVariableBounds");
    // BQPIP's own test, sqrt(duality gap + dual infeasibility) <= gatol, is off: the
    // monitor stops it on the QP's natural-map residual.
    check(TaoSetTolerances(t.obj, 0, 0, 0), "TaoSetTolerances");
    check(TaoSetConstraintTolerances(t.obj, 0, 0), "TaoSetConstraintTolerances");
    check(TaoSetMaximumIterations(t.obj, settings.max_inner), "TaoSetMaximumIterations");
    check(TaoSetFromOptions(t.obj), "TaoSetFromOptions");
    check(TaoSolve(t.obj), "TaoSolve");
    TaoConvergedReason reason = TAO_CONTINUE_ITERATING;
    check(TaoGetConvergedReason(t.obj, &reason), "TaoGetConvergedReason");
    c.Wt = W.obj;
    c.bt = b.obj;
    c.twork = work.obj;
    c.keep = nullptr;
    c.full = nullptr;
    // The best iterate, not the last: the steps go astray once the barrier is at round-off.
    if (std::isfinite(c.ip_best)) check(VecCopy(best.obj, x.obj), "VecCopy");
    return reason;
  };
  Sampler sample(settings.sample_growth);
  c.sample = &sample;
  const PetscReal inf = PETSC_INFINITY;
  c.last_exit = now();
  const bool friction = std::any_of(p.contacts.begin(), p.contacts.end(),
                                    [](const auto& k) { return k.mu > 0 || k.mu_r_l > 0; });
  // One QP (no friction, or the Tresca check), or the Tresca fixed point over N_k.
  const bool one_qp = !friction || settings.tresca_bounds;
  Real qp_res = std::numeric_limits<Real>::quiet_NaN();
  for (int outer = 1; outer <= settings.max_outer && !c.stop; ++outer) {
    c.outer = outer;
    // Tresca bounds from the current normal impulses (or the fixed ones of the check).
    if (outer == 1 || !one_qp) {
      const PetscScalar *xa = nullptr, *sa = nullptr;
      PetscScalar *la = nullptr, *ha = nullptr;
      check(VecGetArrayRead(x.obj, &xa), "VecGetArrayRead");
      check(VecGetArrayRead(scale.obj, &sa), "VecGetArrayRead");
      check(VecGetArray(lo.obj, &la), "VecGetArray");
      check(VecGetArray(hi.obj, &ha), "VecGetArray");
      for (PetscInt k = c_lo; k < c_hi; ++k) {
        const auto& cs = p.contacts[static_cast<std::size_t>(k)];
        const PetscInt o = d * (k - c_lo);
        const Real n_k = settings.tresca_bounds
                             ? settings.tresca_bounds->rn[static_cast<std::size_t>(k)]
                             : xa[o] * sa[o];
        const laws::ImpulseBox box = laws::impulse_box(cs.mu, cs.mu_r_l, cs.na, n_k);
        la[o] = box.n_min / sa[o];
        ha[o] = inf;
        la[o + 1] = -box.t_max / sa[o + 1];
        ha[o + 1] = box.t_max / sa[o + 1];
        if (d == 3) {
          la[o + 2] = -box.s_max / sa[o + 2];
          ha[o + 2] = box.s_max / sa[o + 2];
        }
      }
      check(VecRestoreArrayRead(x.obj, &xa), "VecRestoreArrayRead");
      check(VecRestoreArrayRead(scale.obj, &sa), "VecRestoreArrayRead");
      check(VecRestoreArray(lo.obj, &la), "VecRestoreArray");
      check(VecRestoreArray(hi.obj, &ha), "VecRestoreArray");
    }
    // Project the start into the box.
    check(VecMedian(lo.obj, x.obj, hi.obj, x.obj), "VecMedian");
    if (c.interior) box = finite_bounds(x.obj, lo_ip.obj, hi_ip.obj);
    // The Tresca fixed point's inner problems are solved inexactly: each only until its
    // projected gradient has fallen by the factor inner_reduction (Tao's gttol) or below
    // the final tolerance; a single QP to the final tolerance. Floored at 1e-14 |D b|: the
    // round-off of the gradient is not far below, and a lower request is never met.
    const PetscReal gatol = std::max(1e-3 * settings.tolerance, 1e-14) * bnorm;
    const PetscReal gttol = one_qp ? 0.0 : settings.inner_reduction;
    TaoConvergedReason reason = TAO_CONTINUE_ITERATING;
    if (c.interior) {
      c.ip_target =
          settings.tresca_bounds ? settings.tolerance : std::max(1e-3 * settings.tolerance, 1e-14);
      c.ip_best = std::numeric_limits<Real>::infinity();
      c.ip_best_at = c.ip_its = 0;
      reason = solve_reduced(lo_ip.obj, hi_ip.obj);
      max_box_use = std::max(max_box_use, box_use(x.obj));
      if (max_box_use > 0.5) {
        std::ostringstream os;
        os << std::setprecision(3) << "PETSc/Tao " << settings.type << ": the solution uses "
           << max_box_use << " of the finite bound +-" << box
           << " that stands in for an infinite one: it may be active (pass a larger --tao-box "
              "than "
           << settings.box_factor << ")";
        throw RuntimeError(os.str());
      }
    } else {
      check(TaoSetSolution(tao.obj, x.obj), "TaoSetSolution");
      check(TaoSetVariableBounds(tao.obj, lo.obj, hi.obj), "TaoSetVariableBounds");
      check(TaoSetTolerances(tao.obj, gatol, 0, gttol), "TaoSetTolerances");
      check(TaoSetMaximumIterations(tao.obj, settings.max_inner), "TaoSetMaximumIterations");
      check(
          TaoSetMaximumFunctionEvaluations(tao.obj, 10 * static_cast<PetscInt>(settings.max_inner)),
          "TaoSetMaximumFunctionEvaluations");
      if (outer == 1) check(TaoSetFromOptions(tao.obj), "TaoSetFromOptions");
      check(TaoSolve(tao.obj), "TaoSolve");
      check(TaoGetConvergedReason(tao.obj, &reason), "TaoGetConvergedReason");
    }
    out.note = std::string("Tao's last solve stopped: ") + TaoConvergedReasons[reason];
    c.solver_seconds += now() - c.last_exit;
    // The Coulomb problem's residual decides the outer loop; for the Tresca check, the
    // Tresca QP's own residual.
    const auto cs = gather(c, x.obj);
    TracePoint tp = measure(c, cs);
    out.points.push_back(tp);
    c.progress.report(tp);
    qp_res = qp_residual();
    c.last_exit = now();
    if ((settings.tresca_bounds ? qp_res : tp.error.residual) < settings.tolerance) {
      out.converged = true;
      break;
    }
    if (one_qp) break;  // one bound-constrained QP asked for
    if (tp.seconds > settings.max_seconds) break;
  }
  {
    std::ostringstream os;
    os << std::setprecision(3) << out.note << "; bound-constrained QP residual " << qp_res;
    if (c.interior)
      os << "; infinite bounds replaced by +-" << box << " (scaled), of which the solution uses "
         << max_box_use;
    out.note = os.str();
  }
  const auto cs = gather(c, x.obj);
  out.solution = solution_of(cs, start_bodies(p, cs));
  std::ostringstream name;
  name << "tao-" << settings.type;
  out.solution.method = name.str();
  out.solution.residual = out.points.empty() ? 0 : out.points.back().error.residual;
  out.solution.iterations = c.inner_total;
  // sum_n over the trace: the relative change of sum N between consecutive points.
  Real prev = out.points.empty() ? 0 : out.points.front().sum_n;
  for (TracePoint& t : out.points) {
    const Real s = t.sum_n;
    t.sum_n = s != 0 ? std::abs(s - prev) / std::abs(s) : 0.0;
    prev = s;
  }
  return out;
}

}  // namespace talus::problem
