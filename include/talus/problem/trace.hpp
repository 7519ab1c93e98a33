// Solving a saved contact problem while recording the error against run time: the points of
// a work–precision diagram. Time counts only the solver's own work (sweeps, gluing, Tao's
// iterations); the measures taken at the sample points are excluded.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "talus/parallel/environment.hpp"
#include "talus/problem/contact_problem.hpp"
#include "talus/solver/apgd.hpp"

namespace talus::problem {

struct TracePoint {
  std::int64_t iteration = 0;  ///< sweeps (NLGS) or inner iterations (Tao)
  std::int64_t outer = 0;      ///< Tao: Tresca fixed-point iteration; NLGS: 0
  double seconds = 0;          ///< solver time so far (max over ranks)
  Errors error;                ///< impulse and velocity errors are NaN without a reference
  Real sum_n = 0;              ///< thesis criterion |sum N - sum N_prev| / |sum N| at this sweep
  Real quad = 0;               ///< Quad measure of this sweep (W-norm of the change)
  Real gluing = 0;             ///< relative interface gluing error (0 in serial)
};

struct TraceSettings {
  std::int64_t max_iterations = 100000;
  double max_seconds = 600;
  /// Stop when the contact-law residual is below this.
  Real tolerance = 1e-10;
  /// Sample at iterations 1..10, then each time the count has grown by this factor.
  double sample_growth = 1.05;
  /// NLGS: every this many sweeps (and at every sample) the bodies' velocities are rebuilt
  /// from the impulses, v = v_free + M^-1 H^T r, so that the round-off of the sweeps'
  /// incremental updates (about 1e-15 of the velocity change per sweep) cannot build up
  /// over a long solve; 0: only at the samples.
  std::int64_t rebuild_every = 1000;
};

struct NlgsVariant {
  std::string name = "nlgs";
  bool shuffled = false;  ///< one random order of the contacts for the whole solve
  std::uint64_t seed = 1;
  Real relaxation = 1.0;  ///< over-relaxation factor in (0, 2)
};

struct TraceResult {
  std::vector<TracePoint> points;
  Solution solution;  ///< the final iterate, in the problem's contact order
  bool converged = false;
  int ranks = 1;
  std::string note;  ///< e.g. why Tao's last inner solve stopped
};

/// NLGS sweeps (the parallel DDM-NLGS on more than one rank of `comm`), from the problem's
/// warm start. `reference` may be null (then only the residual and criteria are traced).
/// Collective over comm.
TraceResult trace_nlgs(const ContactProblem& p, const Solution* reference,
                       const NlgsVariant& variant, const TraceSettings& settings,
                       parallel::Comm comm);

/// APGD (solver/apgd.hpp) from the problem's warm start, serial: one row per sample as
/// trace_nlgs (iteration = APGD iterations, outer = momentum restarts so far). Throws
/// InputError on more than one rank of `comm`.
TraceResult trace_apgd(const ContactProblem& p, const Solution* reference,
                       const solver::ApgdSettings& apgd, const TraceSettings& settings,
                       parallel::Comm comm);

/// Zero impulses and the free velocities: a stand-in reference when there is none (only
/// the residual is then meaningful).
Solution zero_solution(const ContactProblem& p);

/// Writes points as CSV with a header; `label` fills the method column.
void write_trace_csv(const std::string& path, const std::string& label, int ranks,
                     const std::string& problem, const std::vector<TracePoint>& points);

/// A progress line (rank 0, info level) at most every `every` seconds of wall time.
class Progress {
 public:
  explicit Progress(double every = 10.0) : every_(every) {}
  void report(const TracePoint& tp);

 private:
  double every_;
  double last_ = -1;
};

/// Decides the sample points: true at 1..10 and then at geometric steps.
class Sampler {
 public:
  explicit Sampler(double growth) : growth_(growth) {}
  bool operator()(std::int64_t it) {
    if (it <= 10 || static_cast<double>(it) >= next_) {
      if (it > 10) next_ = static_cast<double>(it) * growth_;
      return true;
    }
    return false;
  }

 private:
  double growth_;
  double next_ = 11;
};

}  // namespace talus::problem
