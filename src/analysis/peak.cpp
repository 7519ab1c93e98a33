#include "talus/analysis/peak.hpp"

#include <algorithm>
#include <cmath>

#include "talus/core/error.hpp"

namespace talus::analysis {

const char* peak_status_name(PeakStatus s) {
  switch (s) {
    case PeakStatus::found:
      return "found";
    case PeakStatus::no_softening:
      return "no_softening";
    case PeakStatus::no_candidate:
      return "no_candidate";
    case PeakStatus::no_residual:
      return "no_residual";
  }
  return "?";
}

PeakResult find_peak(const std::vector<StrengthRow>& rows, const PeakSettings& settings) {
  TALUS_REQUIRE(settings.smoothing > 0, "find_peak: smoothing must be > 0");
  TALUS_REQUIRE(settings.drop > 0, "find_peak: drop must be > 0");
  PeakResult out;
  const std::size_t n = rows.size();
  if (n == 0) return out;
  // The strain reached so far: non-decreasing, so the windows are found by two pointers.
  std::vector<Real> e(n);
  Real reached = rows[0].eps_q;
  for (std::size_t k = 0; k < n; ++k) e[k] = reached = std::max(reached, rows[k].eps_q);
  // Prefix sums of sigma1 and sigma2 (long double: 1e6 rows of 1e7 N/m lose no digit).
  std::vector<long double> c1(n + 1, 0), c2(n + 1, 0);
  for (std::size_t k = 0; k < n; ++k) {
    c1[k + 1] = c1[k] + rows[k].sigma1;
    c2[k + 1] = c2[k] + rows[k].sigma2;
  }
  const Real half = 0.5 * settings.smoothing;
  const Real deg = 180.0 / kPi;
  std::size_t lo = 0, hi = 0;  // window of row k: [lo, hi)
  bool have_max = false;
  PeakResult best;  // running maximum over the candidates up to `end`
  for (std::size_t k = 0; k < n; ++k) {
    if (e[k] - half < e[0] || e[k] + half > e[n - 1] || e[k] < settings.start) continue;
    while (e[lo] < e[k] - half) ++lo;
    hi = std::max(hi, k + 1);
    while (hi < n && e[hi] <= e[k] + half) ++hi;
    const auto m = static_cast<long double>(hi - lo);
    const Real s1 = static_cast<Real>((c1[hi] - c1[lo]) / m);
    const Real s2 = static_cast<Real>((c2[hi] - c2[lo]) / m);
    const Real phi = std::asin(std::clamp((s1 - s2) / (s1 + s2), -1.0, 1.0)) * deg;
    ++out.candidates;
    const Real residual = settings.residual_phi_deg;
    if (have_max && best.phi_deg >= residual + settings.drop &&
        phi <= 0.5 * (best.phi_deg + residual)) {
      best.status = PeakStatus::found;
      best.softening_eps_q = e[k];
      best.softening_phi_deg = phi;
      best.candidates = out.candidates;
      // Count the remaining candidates for the record.
      for (std::size_t j = k + 1; j < n; ++j)
        if (e[j] - half >= e[0] && e[j] + half <= e[n - 1] && e[j] >= settings.start)
          ++best.candidates;
      return best;
    }
    if (e[k] <= settings.end && (!have_max || phi > best.phi_deg)) {
      have_max = true;
      best.row = k;
      best.eps_q = e[k];
      best.phi_deg = phi;
      best.sigma1 = s1;
      best.sigma2 = s2;
      best.window_from = e[lo];
      best.window_to = e[hi - 1];
      best.window_rows = static_cast<std::int64_t>(hi - lo);
    }
  }
  if (out.candidates == 0) return out;
  best.candidates = out.candidates;
  if (!have_max)
    best.status = PeakStatus::no_candidate;
  else if (!std::isfinite(settings.residual_phi_deg))
    best.status = PeakStatus::no_residual;
  else
    best.status = PeakStatus::no_softening;
  return best;
}

}  // namespace talus::analysis
