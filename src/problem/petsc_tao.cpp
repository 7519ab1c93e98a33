#include "talus/problem/petsc_tao.hpp"

#include <petscmat.h>
#include <petsctao.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "talus/core/error.hpp"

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
  MPI_Comm comm = MPI_COMM_NULL;
  int dofs = 2;     // per contact: N, T (and S with rolling)
  Mat W = nullptr;  ///< D W D
  Vec b = nullptr;  ///< D b
  Vec work = nullptr;
  Vec scale = nullptr;  ///< D: r = D y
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
  MPI_Allreduce(MPI_IN_PLACE, &sec, 1, MPI_DOUBLE, MPI_MAX, c.comm);
  tp.seconds = sec;
  tp.error = errors(*c.p, cs, bodies, c.reference ? *c.reference : c.zero);
  if (!c.reference) tp.error.impulse = tp.error.velocity = std::numeric_limits<Real>::quiet_NaN();
  Real sum = 0;
  for (const auto& k : cs) sum += k.rn;
  tp.sum_n = sum;  // replaced by the change below
  return tp;
}

PetscErrorCode objective_gradient(Tao, Vec x, PetscReal* f, Vec g, void* ctx) {
  auto* c = static_cast<Context*>(ctx);
  // g = W x + b; f = 0.5 x^T W x + b^T x = 0.5 x^T (g + b).
  PetscCall(MatMult(c->W, x, g));
  PetscCall(VecAXPY(g, 1.0, c->b));
  PetscCall(VecWAXPY(c->work, 1.0, g, c->b));
  PetscScalar dot = 0;
  PetscCall(VecDot(x, c->work, &dot));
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
  c->solver_seconds += now() - c->last_exit;
  PetscInt its = 0;
  PetscCall(TaoGetIterationNumber(tao, &its));
  if (its > 0) {
    Vec x = nullptr;
    PetscCall(TaoGetSolution(tao, &x));
    if (on_iteration(*c, x)) PetscCall(TaoSetConvergedReason(tao, TAO_CONVERGED_USER));
  }
  c->last_exit = now();
  return 0;
}

}  // namespace

TraceResult trace_tao(const ContactProblem& p, const Solution* reference,
                      const TaoSettings& settings, MPI_Comm comm) {
  ensure_petsc(settings.petsc_options);
  TraceResult out;
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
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
  c.W = W.obj;
  c.b = b.obj;
  c.work = work.obj;
  c.scale = scale.obj;
  c.rwork = rwork.obj;
  c.to_all = to_all.obj;
  c.all = all.obj;

  PetscReal bnorm = 0;
  check(VecNorm(b.obj, NORM_2, &bnorm), "VecNorm");
  bnorm = std::max(bnorm, PetscReal(1e-300));
  // The natural-map residual of the (unregularised) bound-constrained QP in the scaled
  // variables, |y - P(y - (D W D y + D b))| / |D b|: zero exactly at a solution of the QP.
  auto qp_residual = [&]() {
    check(MatMult(W.obj, x.obj, grad.obj), "MatMult");
    check(VecAXPY(grad.obj, 1.0, b.obj), "VecAXPY");
    check(VecAYPX(grad.obj, -1.0, x.obj), "VecAYPX");
    check(VecMedian(lo.obj, grad.obj, hi.obj, grad.obj), "VecMedian");
    check(VecAXPY(grad.obj, -1.0, x.obj), "VecAXPY");
    PetscReal r = 0;
    check(VecNorm(grad.obj, NORM_2, &r), "VecNorm");
    return r / bnorm;
  };
  Own<Tao, TaoDestroy> tao;
  check(TaoCreate(comm, &tao.obj), "TaoCreate");
  check(TaoSetType(tao.obj, settings.type.c_str()), "TaoSetType");
  check(TaoSetObjectiveAndGradient(tao.obj, nullptr, objective_gradient, &c),
        "TaoSetObjectiveAndGradient");
  check(TaoSetHessian(tao.obj, W.obj, W.obj, hessian, &c), "TaoSetHessian");
  check(TaoSetMonitor(tao.obj, monitor, &c, nullptr), "TaoSetMonitor");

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
        const bool held = cs.na > 1e20;  // membrane links: any tension
        const Real n_k = settings.tresca_bounds
                             ? settings.tresca_bounds->rn[static_cast<std::size_t>(k)]
                             : xa[o] * sa[o];
        const Real nn = held ? 0.0 : std::max(0.0, n_k + cs.na);
        la[o] = held ? -inf : -cs.na / sa[o];
        ha[o] = inf;
        la[o + 1] = -cs.mu * nn / sa[o + 1];
        ha[o + 1] = cs.mu * nn / sa[o + 1];
        if (d == 3) {
          la[o + 2] = -cs.mu_r_l * nn / sa[o + 2];
          ha[o + 2] = cs.mu_r_l * nn / sa[o + 2];
        }
      }
      check(VecRestoreArrayRead(x.obj, &xa), "VecRestoreArrayRead");
      check(VecRestoreArrayRead(scale.obj, &sa), "VecRestoreArrayRead");
      check(VecRestoreArray(lo.obj, &la), "VecRestoreArray");
      check(VecRestoreArray(hi.obj, &ha), "VecRestoreArray");
    }
    // Project the start into the box.
    check(VecMedian(lo.obj, x.obj, hi.obj, x.obj), "VecMedian");
    // The Tresca fixed point's inner problems are solved inexactly: each only until its
    // projected gradient has fallen by the factor inner_reduction (Tao's gttol) or below
    // the final tolerance; a single QP to the final tolerance. Floored at 1e-14 |D b|: the
    // round-off of the gradient is not far below, and a lower request is never met.
    const PetscReal gatol = std::max(1e-3 * settings.tolerance, 1e-14) * bnorm;
    const PetscReal gttol = one_qp ? 0.0 : settings.inner_reduction;
    check(TaoSetSolution(tao.obj, x.obj), "TaoSetSolution");
    check(TaoSetVariableBounds(tao.obj, lo.obj, hi.obj), "TaoSetVariableBounds");
    check(TaoSetTolerances(tao.obj, gatol, 0, gttol), "TaoSetTolerances");
    check(TaoSetMaximumIterations(tao.obj, settings.max_inner), "TaoSetMaximumIterations");
    check(TaoSetMaximumFunctionEvaluations(tao.obj, 10 * static_cast<PetscInt>(settings.max_inner)),
          "TaoSetMaximumFunctionEvaluations");
    if (outer == 1) check(TaoSetFromOptions(tao.obj), "TaoSetFromOptions");
    check(TaoSolve(tao.obj), "TaoSolve");
    TaoConvergedReason reason = TAO_CONTINUE_ITERATING;
    check(TaoGetConvergedReason(tao.obj, &reason), "TaoGetConvergedReason");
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
