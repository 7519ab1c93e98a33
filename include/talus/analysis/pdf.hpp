// Probability density of a normalised contact quantity xi = x / <x> (thesis chapter 4):
// x = fn, |ft| or |M| among the force-carrying contacts (fn > force_threshold, default 0),
// with the fits  P(xi) ~ xi^alpha  (xi < 1)  and  P(xi) ~ exp(-beta xi)  (xi > 1).
//
// Two passes: <x> is needed before binning. First a MeanAccumulator over the contacts
// (mergeable: reduce it over the ranks), then a PdfAccumulator given that mean. The mean is
// a parameter of the PdfAccumulator; accumulators with different means do not merge.
//
// Bins (PdfBins): any strictly increasing edges; the default, PdfBins::hybrid, is
// log-spaced on [xi_min, 1] and linear on [1, xi_max]. The choice makes both fits unbiased
// in the slope for the laws they fit: the mean density over [a, a r] of a power law is
// proportional to a^alpha (so log P vs log of the geometric centre has slope alpha exactly),
// the mean density over [a, a + h] of an exponential is proportional to exp(-beta a) (so
// log P vs the arithmetic centre has slope -beta exactly). Bin k is [e_k, e_k+1); samples
// below e_0 or at/above the last edge are counted as `below` / `above` (they count in the
// normalisation). The accumulator holds integer counts only, so a merge is exact.
//
// Density: P_k = count_k / (total * width_k), total = every sample added (in range or not).
// Fits (ordinary least squares, unweighted, over the non-empty bins):
//  - alpha: slope of ln P_k vs ln(sqrt(e_k e_k+1)) over the bins with e_k > 0, e_k+1 <= 1;
//  - beta: minus the slope of ln P_k vs (e_k + e_k+1)/2 over the bins with e_k >= 1.
// Standard errors: sqrt(RSS / (n - 2) / S_xx) (NaN when n < 3; the slope is NaN when n < 2).
// Bins straddling 1 are in neither fit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "talus/analysis/contact_sample.hpp"

namespace talus::analysis {

enum class Quantity { normal_force, tangential_force, moment };

/// fn, |ft| or |M|.
Real quantity_value(const ContactSample& c, Quantity q);

/// Which contacts the PDF and mean accumulators take.
struct SampleFilter {
  Quantity quantity = Quantity::normal_force;
  Real force_threshold = 0;  ///< force-carrying: fn > force_threshold (N/m)
  WallPolicy walls = WallPolicy::include;
  bool operator==(const SampleFilter&) const = default;
};

/// <x> over the force-carrying contacts; mergeable. Packed layout: [sum, count].
class MeanAccumulator {
 public:
  static constexpr std::size_t kPackSize = 2;
  explicit MeanAccumulator(const SampleFilter& filter = {}) : filter_(filter) {}
  void add(const ContactSample& c);
  void add_value(Real x);  ///< adds a value directly (no filter)
  void merge(const MeanAccumulator& other);
  /// sum / count; NaN when empty.
  Real mean() const;
  Real sum() const { return sum_; }
  std::int64_t count() const { return count_; }
  const SampleFilter& filter() const { return filter_; }
  std::vector<double> pack() const;
  static MeanAccumulator unpack(const double* data, const SampleFilter& filter = {});

 private:
  SampleFilter filter_;
  Real sum_ = 0;
  std::int64_t count_ = 0;
};

/// Bin edges of xi.
class PdfBins {
 public:
  /// Strictly increasing edges (at least 2), all >= 0.
  explicit PdfBins(std::vector<Real> edges);
  /// n_log log-spaced bins on [xi_min, 1] and n_lin linear bins on [1, xi_max].
  static PdfBins hybrid(Real xi_min = 1e-2, int n_log = 20, Real xi_max = 6, int n_lin = 20);
  static PdfBins log_spaced(Real lo, Real hi, int n);
  static PdfBins linear(Real lo, Real hi, int n);
  const std::vector<Real>& edges() const { return edges_; }
  std::size_t size() const { return edges_.size() - 1; }
  /// Bin of xi, -1 below the first edge, size() at or above the last edge.
  std::ptrdiff_t find(Real xi) const;
  bool operator==(const PdfBins&) const = default;

 private:
  std::vector<Real> edges_;
};

/// A least-squares line y = intercept + slope x.
struct LineFit {
  Real slope = 0;
  Real slope_error = 0;  ///< standard error of the slope
  Real intercept = 0;
  int points = 0;
};
/// Ordinary least squares; slope NaN when fewer than 2 points, error NaN when fewer than 3.
LineFit fit_line(const std::vector<Real>& x, const std::vector<Real>& y);

struct PdfResult {
  std::vector<Real> edges;
  std::vector<Real> centers;      ///< arithmetic centres
  std::vector<Real> log_centers;  ///< geometric centres (0 when the lower edge is 0)
  std::vector<std::int64_t> counts;
  std::vector<Real> density;  ///< P_k (normalised by every sample added)
  std::int64_t total = 0, below = 0, above = 0;
  Real alpha = 0, alpha_error = 0;  ///< P ~ xi^alpha for xi < 1
  Real beta = 0, beta_error = 0;    ///< P ~ exp(-beta xi) for xi > 1
  int alpha_points = 0, beta_points = 0;
};

/// Histogram of xi = x / mean. Packed layout: [below, counts..., above].
class PdfAccumulator {
 public:
  PdfAccumulator(PdfBins bins, Real mean, const SampleFilter& filter = {});
  /// Adds the contact's x / mean if it passes the filter.
  void add(const ContactSample& c);
  /// Adds a normalised value xi directly.
  void add_normalised(Real xi);
  /// Same bins, mean and filter required.
  void merge(const PdfAccumulator& other);
  PdfResult result() const;

  const PdfBins& bins() const { return bins_; }
  Real mean() const { return mean_; }
  const SampleFilter& filter() const { return filter_; }
  std::size_t pack_size() const { return bins_.size() + 2; }
  std::vector<double> pack() const;
  static PdfAccumulator unpack(const double* data, PdfBins bins, Real mean,
                               const SampleFilter& filter = {});

 private:
  PdfBins bins_;
  Real mean_;
  SampleFilter filter_;
  std::vector<std::int64_t> counts_;  ///< [below, bins..., above]
};

/// Both passes over a serial contact list.
PdfResult compute_pdf(const std::vector<ContactSample>& contacts, const SampleFilter& filter = {},
                      const PdfBins& bins = PdfBins::hybrid());

}  // namespace talus::analysis
