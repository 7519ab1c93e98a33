// A global reference solver for a saved contact problem, on PETSc's distributed vectors and
// matrices, independent of the NLGS (only the problem data and the residual are shared).
//
//   minimise 0.5 r^T W r + b^T r,  W = H M^-1 H^T (assembled, MPIAIJ), b = H v_free + shift,
//   subject to  N >= -Na,  |T| <= mu (N_k + Na),  |S| <= mu_r l (N_k + Na),
//
// a bound-constrained QP solved by Tao (default TRON: trust-region Newton with projected
// gradients). Without friction this is exactly Signorini's problem. With friction it is a
// Tresca problem whose bounds come from the normal impulses N_k of the previous outer
// iteration; the outer fixed point N_k -> N_{k+1} stops when the Coulomb problem's contact-law
// residual (the same natural-map measure as the NLGS) is below the tolerance.
// Contacts are split over the ranks in contiguous blocks; every rank reads the whole problem.
// Built only when PETSc is found (TALUS_HAVE_PETSC).
#pragma once

#include <string>

#include "talus/parallel/environment.hpp"
#include "talus/problem/trace.hpp"

namespace talus::problem {

struct TaoSettings {
  /// Any bound-constrained Tao type: tron, gpcg, blmvm, bqnls, ...; bqpip (interior point)
  /// with its Newton systems solved by MUMPS's Cholesky factorisation and its infinite
  /// bounds made finite (box_factor), stopped on the QP's natural-map residual.
  std::string type = "tron";
  Real tolerance = 1e-10;   ///< on the contact-law residual (Tresca check: the QP's residual)
  int max_outer = 1000000;  ///< Tresca fixed-point iterations (max_seconds bounds them)
  int max_inner = 20000;    ///< Tao iterations per outer iteration
  /// Tresca fixed point: each inner QP until its projected gradient has fallen by this factor.
  Real inner_reduction = 1e-2;
  double max_seconds = 600;
  double sample_growth = 1.05;
  std::string petsc_options;  ///< extra PETSc options, e.g. "-tao_view"
  /// Jacobi scaling of the variables, r = D y with D = diag(W)^-1/2 (the N, T and S/l rows
  /// of W differ by orders of magnitude).
  bool scale = true;
  /// Interior-point types (bqpip), which take finite bounds only: each infinite bound
  /// (N's upper one; both of a membrane link's N) is replaced by box_factor times the
  /// largest magnitude of the scaled QP's data (finite bounds, start, |D b|, the check's N).
  /// The solve fails if the solution comes within half of such a bound (it would be active).
  Real box_factor = 1e3;
  /// When set: one Tresca problem only, with its bounds from these normal impulses (a check
  /// of a Coulomb solution: if it is one, the Tresca QP from its N has the same velocities).
  const Solution* tresca_bounds = nullptr;
};

/// Collective over comm. Starts from the problem's warm start.
TraceResult trace_tao(const ContactProblem& p, const Solution* reference,
                      const TaoSettings& settings, parallel::Comm comm);

}  // namespace talus::problem
