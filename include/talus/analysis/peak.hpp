// The peak strength of a biaxial test, as the thesis defines it (docs/model.md, "Biaxial
// test"): the strength the sample reaches at small strain, before it softens towards the
// residual strength (thesis §1 and §3.2.3: "Initialement, la résistance de l'échantillon est
// très élevée (i.e., la résistance au pic), et, lorsque la déformation déviatorique εq
// augmente, la résistance du milieu diminue et se stabilise autour d'une valeur de
// résistance appelée la résistance résiduelle"; annex 7.2.1: φ*_P is "l'angle de frottement
// du matériau au pic de résistance", φ*_R the angle "après le pic"; a loose medium has "pas
// un pic de résistance, mais uniquement une résistance résiduelle").
//
// Rule (find_peak), on the history of one test, rows in the order of the test:
//  1. Smoothing: with e_k the strain reached at row k (the running maximum of eps_q, which
//     orders the rows even where eps_q fluctuates by a round-off), the means S1, S2 of sigma1
//     and sigma2 over the rows with e in the centred window [e_k - w/2, e_k + w/2]
//     (w = `smoothing`), and the smoothed angle sin(phi_k) = (S1 - S2) / (S1 + S2) (the form of
//     the residual state's). Only rows whose whole window lies inside the history
//     (e_k - w/2 >= e_first, e_k + w/2 <= e_last) and with e_k >= `start` are candidates: a
//     start-up transient narrower than the window is averaged with its neighbours instead of
//     being taken as the peak, and the first w/2 of strain, where no centred window fits, is
//     never a candidate.
//  2. Softening, against the residual angle phi_R (given: the residual state's, from its own
//     window): scanning the candidates in order, with M the largest smoothed angle so far
//     among the candidates with e <= `end` (at row k*), softening has set in at the first
//     candidate whose smoothed angle is at or below (M + phi_R) / 2 (half-way down from M to
//     the residual) while M >= phi_R + `drop`. The peak is then row k*: the maximum of the
//     smoothed curve before the softening, standing at least `drop` degrees above the
//     residual. A later fluctuation, however high, is never the peak; a dip of the hardening
//     stage below a maximum that is not `drop` above the residual is not a softening.
//     Candidates beyond `end` (the start of the residual window) can confirm the softening
//     but cannot become the peak.
//  3. No softening (the curve hardens, or its maxima stay within `drop` of the residual, up
//     to the end of the test): there is no peak (status no_softening); the result still
//     holds the largest smoothed angle over the candidates up to `end`, for information.
// Pure and serial: call it on the rank that holds the whole history.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "talus/core/types.hpp"

namespace talus::analysis {

/// One row of a biaxial history: the deviatoric strain and the principal stresses (N/m,
/// compression positive, sigma1 the major).
struct StrengthRow {
  Real eps_q = 0;
  Real sigma1 = 0;
  Real sigma2 = 0;
};

struct PeakSettings {
  Real smoothing = 0.002;  ///< w: width of the centred strain window of the running mean (> 0)
  Real start = 0;          ///< candidates have eps_q >= start (>= 0)
  Real drop = 2.0;         ///< degrees: least height of a peak above the residual (> 0)
  Real residual_phi_deg = std::numeric_limits<Real>::quiet_NaN();  ///< phi_R (degrees)
  /// candidates with eps_q > end can only confirm the softening (the residual window's start)
  Real end = std::numeric_limits<Real>::infinity();
};

enum class PeakStatus {
  found,         ///< a peak followed by softening
  no_softening,  ///< candidates, but the smoothed curve never fell `drop` below its maximum
  no_candidate,  ///< no row has a full window with eps_q >= start (history too short)
  no_residual,   ///< residual_phi_deg is not finite: softening cannot be judged
};

/// "found", "no_softening", "no_candidate", "no_residual".
const char* peak_status_name(PeakStatus s);

struct PeakResult {
  PeakStatus status = PeakStatus::no_candidate;
  /// The peak row (found), or the row of the largest smoothed angle up to `end`
  /// (no_softening); meaningless for no_candidate.
  std::size_t row = 0;
  Real eps_q = 0;                       ///< e (strain reached) at that row
  Real phi_deg = 0;                     ///< smoothed angle there (degrees)
  Real sigma1 = 0;                      ///< S1, mean sigma1 over its window (N/m)
  Real sigma2 = 0;                      ///< S2, mean sigma2 over its window (N/m)
  Real window_from = 0, window_to = 0;  ///< its eps_q window
  std::int64_t window_rows = 0;         ///< rows averaged
  /// eps_q of the row that confirmed the softening (found), else NaN
  Real softening_eps_q = std::numeric_limits<Real>::quiet_NaN();
  /// smoothed angle there (degrees): <= (phi_deg + phi_R) / 2 (found), else NaN
  Real softening_phi_deg = std::numeric_limits<Real>::quiet_NaN();
  std::int64_t candidates = 0;  ///< rows with a full window and eps_q >= start
};

/// The rule of the header comment. Rows in test order; sigma1 + sigma2 > 0.
PeakResult find_peak(const std::vector<StrengthRow>& rows, const PeakSettings& settings = {});

}  // namespace talus::analysis
