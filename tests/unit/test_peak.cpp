// The biaxial peak finder (analysis/peak.hpp) on synthetic phi(eps_q) curves: a
// hardening-softening curve with noise and a later fluctuation higher than the peak, a
// start-up spike, a curve that never softens, and the degenerate histories.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "talus/analysis/peak.hpp"

using talus::kPi;
using talus::Real;
using namespace talus::analysis;

namespace {

constexpr Real kP = 1e6;  // sigma2 (N/m)
constexpr Real kDeg = 180.0 / kPi;

Real deg(Real sin_phi) {
  return std::asin(sin_phi) * kDeg;
}

/// Rows every `step` of eps_q up to `end`, with sin(phi) = q(e) + uniform noise of amplitude
/// `noise` (seeded), sigma2 = p and sigma1 = p (1 + q) / (1 - q).
std::vector<StrengthRow> curve(const std::function<Real(Real)>& q, Real end, Real step = 1e-4,
                               Real noise = 0, unsigned seed = 1) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<Real> u(-1, 1);
  std::vector<StrengthRow> rows;
  for (int k = 0; k * step <= end + 1e-12; ++k) {
    const Real e = k * step;
    const Real s = q(e) + noise * u(gen);
    rows.push_back({e, kP * (1 + s) / (1 - s), kP});
  }
  return rows;
}

/// The largest phi of a single row (the former definition of the peak).
Real largest_phi(const std::vector<StrengthRow>& rows, Real* at = nullptr) {
  Real best = -90;
  for (const auto& r : rows) {
    const Real phi = deg((r.sigma1 - r.sigma2) / (r.sigma1 + r.sigma2));
    if (phi > best) {
      best = phi;
      if (at) *at = r.eps_q;
    }
  }
  return best;
}

// Hardening to sin(phi) = 0.6 at eps_q = 0.01, softening to 0.45, noise of +-0.03 on every
// row, and at eps_q = 0.15 a fluctuation to 0.7 (44.4 deg, higher than the peak's 36.9).
Real hardening_softening(Real e) {
  Real q = e < 0.01 ? 0.6 * e / 0.01 : 0.45 + 0.15 * std::exp(-(e - 0.01) / 0.02);
  if (std::abs(e - 0.15) < 0.003) q = 0.7;
  return q;
}

TEST(PeakFinder, HardeningSofteningWithNoiseAndALaterHigherFluctuation) {
  const auto rows = curve(hardening_softening, 0.3, 1e-4, 0.03);
  Real at = 0;
  const Real largest = largest_phi(rows, &at);
  ASSERT_NEAR(at, 0.15, 0.004) << "the synthetic curve's largest phi is the late fluctuation";
  ASSERT_GT(largest, 44.0);

  PeakSettings s;  // smoothing 0.002, drop 2 deg
  s.residual_phi_deg = deg(0.45);
  s.end = 0.21;  // the default residual window [0.7, 1] of eps_q 0.3 starts there
  const PeakResult r = find_peak(rows, s);
  ASSERT_EQ(r.status, PeakStatus::found) << peak_status_name(r.status);
  // The smoothed maximum near eps_q = 0.01: without noise the 0.002 window around the sharp
  // corner of the curve gives 36.39 deg at 0.0108 (0.5 below the corner's 36.87); the noise,
  // +-0.03 in sin(phi) per row, moves the mean of 21 rows by about 0.3 deg rms.
  EXPECT_NEAR(r.eps_q, 0.0108, 0.002);
  EXPECT_NEAR(r.phi_deg, 36.39, 0.8);
  EXPECT_LT(r.phi_deg, largest - 5.0);
  // sigma1, sigma2 are the window means, consistent with the angle.
  EXPECT_NEAR(deg((r.sigma1 - r.sigma2) / (r.sigma1 + r.sigma2)), r.phi_deg, 1e-9);
  EXPECT_DOUBLE_EQ(r.sigma2, kP);
  EXPECT_NEAR(r.window_from, r.eps_q - 0.001, 1.01e-4);
  EXPECT_NEAR(r.window_to, r.eps_q + 0.001, 1.01e-4);
  EXPECT_NEAR(static_cast<double>(r.window_rows), 21.0, 1.0);
  // The softening: half-way from the peak to the residual, soon after the peak.
  EXPECT_GT(r.softening_eps_q, r.eps_q);
  EXPECT_LT(r.softening_eps_q, 0.05);
  EXPECT_LE(r.softening_phi_deg, 0.5 * (r.phi_deg + s.residual_phi_deg));
  // The candidates: rows whose 0.002 window fits in [0, 0.3].
  EXPECT_NEAR(static_cast<double>(r.candidates), static_cast<double>(rows.size()) - 20, 2.0);
}

TEST(PeakFinder, TheLaterFluctuationIsNotThePeakEvenWithoutAnEnd) {
  // No `end`: the fluctuation at 0.15 is a candidate, but the softening after the early peak
  // comes first.
  PeakSettings s;
  s.residual_phi_deg = deg(0.45);
  const PeakResult r = find_peak(curve(hardening_softening, 0.3, 1e-4, 0.03), s);
  ASSERT_EQ(r.status, PeakStatus::found);
  EXPECT_NEAR(r.eps_q, 0.01, 0.002);
}

// The start-up transient of a thesis-size run: 3 rows at 47.6 deg around eps_q = 9e-4 while
// the curve there is near 15 deg; then hardening to 30 deg at 0.02 and softening to 23.6 deg.
Real with_spike(Real e) {
  if (std::abs(e - 9e-4) < 1.5e-4) return std::sin(47.6 / kDeg);
  const Real peak = 0.5, residual = 0.4;
  if (e < 0.02) return 0.2 + (peak - 0.2) * e / 0.02;
  return residual + (peak - residual) * std::exp(-(e - 0.02) / 0.02);
}

TEST(PeakFinder, AStartUpSpikeIsNotThePeak) {
  const auto rows = curve(with_spike, 0.2, 1e-4, 0.01, 7);
  Real at = 0;
  ASSERT_GT(largest_phi(rows, &at), 47.0);
  ASSERT_LT(at, 0.0011);
  PeakSettings s;
  s.residual_phi_deg = deg(0.4);
  s.end = 0.14;
  const PeakResult r = find_peak(rows, s);
  ASSERT_EQ(r.status, PeakStatus::found);
  EXPECT_NEAR(r.eps_q, 0.02, 0.002);
  EXPECT_NEAR(r.phi_deg, 30.0, 0.5);
  // Without the smoothing (a window narrower than a row) the spike would be the peak: the
  // running mean is what keeps it out.
  s.smoothing = 5e-5;
  const PeakResult raw = find_peak(rows, s);
  ASSERT_EQ(raw.status, PeakStatus::found);
  EXPECT_LT(raw.eps_q, 0.0011);
  EXPECT_GT(raw.phi_deg, 47.0);
  // Nor is it, even without the smoothing, when `start` skips the start-up range.
  s.start = 0.002;
  s.smoothing = 5e-5;
  EXPECT_NEAR(find_peak(rows, s).eps_q, 0.02, 0.0015);
}

TEST(PeakFinder, ACurveWithoutSofteningHasNoPeak) {
  // A loose sample: phi rises to a plateau at 33 deg and stays there (noise +-0.02 in sin).
  const Real plateau = std::sin(33.0 / kDeg);
  const auto rows =
      curve([&](Real e) { return plateau * (1 - std::exp(-e / 0.02)); }, 0.3, 1e-4, 0.02, 3);
  PeakSettings s;
  s.residual_phi_deg = 33.0;
  s.end = 0.21;
  const PeakResult r = find_peak(rows, s);
  EXPECT_EQ(r.status, PeakStatus::no_softening) << peak_status_name(r.status);
  EXPECT_STREQ(peak_status_name(r.status), "no_softening");
  // For information: the largest smoothed angle up to `end`, on the plateau, within `drop`.
  EXPECT_GT(r.phi_deg, 32.0);
  EXPECT_LT(r.phi_deg, 33.0 + s.drop);
  EXPECT_LE(r.eps_q, 0.21);
  EXPECT_TRUE(std::isnan(r.softening_eps_q));
  // A bump of 1.5 deg above the residual (below `drop`) followed by a return is no peak either.
  const auto bumped = curve(
      [&](Real e) {
        return std::abs(e - 0.05) < 0.005 ? std::sin(34.5 / kDeg)
                                          : plateau * (1 - std::exp(-e / 0.02));
      },
      0.3);
  EXPECT_EQ(find_peak(bumped, s).status, PeakStatus::no_softening);
  // With a smaller `drop` the same bump is a peak.
  s.drop = 1.0;
  const PeakResult b = find_peak(bumped, s);
  EXPECT_EQ(b.status, PeakStatus::found);
  EXPECT_NEAR(b.eps_q, 0.05, 0.005);
}

TEST(PeakFinder, DegenerateHistories) {
  PeakSettings s;
  s.residual_phi_deg = 20.0;
  EXPECT_EQ(find_peak({}, s).status, PeakStatus::no_candidate);
  // Shorter than one window: no row has a full window.
  const auto short_rows = curve([](Real) { return 0.5; }, 0.0015);
  EXPECT_EQ(find_peak(short_rows, s).status, PeakStatus::no_candidate);
  // Everything before `start`.
  const auto rows = curve(hardening_softening, 0.3);
  s.start = 0.5;
  EXPECT_EQ(find_peak(rows, s).status, PeakStatus::no_candidate);
  // Without a residual angle the softening cannot be judged.
  s.start = 0;
  s.residual_phi_deg = std::nan("");
  const PeakResult r = find_peak(rows, s);
  EXPECT_EQ(r.status, PeakStatus::no_residual);
  EXPECT_STREQ(peak_status_name(r.status), "no_residual");
  // Bad settings are refused.
  s.smoothing = 0;
  EXPECT_ANY_THROW(find_peak(rows, s));
}

}  // namespace
