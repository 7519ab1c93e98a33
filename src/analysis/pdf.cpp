#include "talus/analysis/pdf.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "talus/core/error.hpp"

namespace talus::analysis {

namespace {
constexpr Real kNaN = std::numeric_limits<Real>::quiet_NaN();

bool passes(const ContactSample& c, const SampleFilter& f) {
  return accepted(c, f.walls) && force_carrying(c, f.force_threshold);
}
}  // namespace

Real quantity_value(const ContactSample& c, Quantity q) {
  switch (q) {
    case Quantity::normal_force:
      return c.fn;
    case Quantity::tangential_force:
      return std::abs(c.ft);
    case Quantity::moment:
      return std::abs(c.moment);
  }
  return kNaN;
}

// ---- MeanAccumulator ----

void MeanAccumulator::add(const ContactSample& c) {
  if (passes(c, filter_)) add_value(quantity_value(c, filter_.quantity));
}

void MeanAccumulator::add_value(Real x) {
  sum_ += x;
  ++count_;
}

void MeanAccumulator::merge(const MeanAccumulator& other) {
  TALUS_REQUIRE(other.filter_ == filter_, "MeanAccumulator::merge: different filters");
  sum_ += other.sum_;
  count_ += other.count_;
}

Real MeanAccumulator::mean() const {
  return count_ > 0 ? sum_ / static_cast<Real>(count_) : kNaN;
}

std::vector<double> MeanAccumulator::pack() const {
  return {sum_, static_cast<double>(count_)};
}

MeanAccumulator MeanAccumulator::unpack(const double* data, const SampleFilter& filter) {
  MeanAccumulator a(filter);
  a.sum_ = data[0];
  a.count_ = static_cast<std::int64_t>(std::llround(data[1]));
  return a;
}

// ---- PdfBins ----

PdfBins::PdfBins(std::vector<Real> edges) : edges_(std::move(edges)) {
  TALUS_REQUIRE(edges_.size() >= 2, "PdfBins: at least 2 edges needed");
  TALUS_REQUIRE(edges_.front() >= 0, "PdfBins: edges must be >= 0");
  for (std::size_t k = 1; k < edges_.size(); ++k) {
    TALUS_REQUIRE(edges_[k] > edges_[k - 1], "PdfBins: edges must increase strictly");
  }
}

PdfBins PdfBins::log_spaced(Real lo, Real hi, int n) {
  TALUS_REQUIRE(lo > 0 && hi > lo && n >= 1, "PdfBins::log_spaced: need 0 < lo < hi, n >= 1");
  std::vector<Real> e(static_cast<std::size_t>(n) + 1);
  const Real a = std::log(lo), b = std::log(hi);
  for (int k = 0; k <= n; ++k) e[static_cast<std::size_t>(k)] = std::exp(a + (b - a) * k / n);
  e.front() = lo;
  e.back() = hi;
  return PdfBins(std::move(e));
}

PdfBins PdfBins::linear(Real lo, Real hi, int n) {
  TALUS_REQUIRE(lo >= 0 && hi > lo && n >= 1, "PdfBins::linear: need 0 <= lo < hi, n >= 1");
  std::vector<Real> e(static_cast<std::size_t>(n) + 1);
  for (int k = 0; k <= n; ++k) e[static_cast<std::size_t>(k)] = lo + (hi - lo) * k / n;
  e.back() = hi;
  return PdfBins(std::move(e));
}

PdfBins PdfBins::hybrid(Real xi_min, int n_log, Real xi_max, int n_lin) {
  TALUS_REQUIRE(xi_min < 1 && xi_max > 1, "PdfBins::hybrid: need xi_min < 1 < xi_max");
  std::vector<Real> e = log_spaced(xi_min, 1, n_log).edges();
  const std::vector<Real> l = linear(1, xi_max, n_lin).edges();
  e.insert(e.end(), l.begin() + 1, l.end());
  return PdfBins(std::move(e));
}

std::ptrdiff_t PdfBins::find(Real xi) const {
  const auto it = std::upper_bound(edges_.begin(), edges_.end(), xi);
  return (it - edges_.begin()) - 1;  // -1 below, size() at or above the last edge
}

// ---- fit ----

LineFit fit_line(const std::vector<Real>& x, const std::vector<Real>& y) {
  TALUS_REQUIRE(x.size() == y.size(), "fit_line: x and y sizes differ");
  LineFit f;
  f.points = static_cast<int>(x.size());
  if (x.size() < 2) {
    f.slope = f.slope_error = f.intercept = kNaN;
    return f;
  }
  const Real n = static_cast<Real>(x.size());
  Real mx = 0, my = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    mx += x[k];
    my += y[k];
  }
  mx /= n;
  my /= n;
  Real sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sxx += (x[k] - mx) * (x[k] - mx);
    sxy += (x[k] - mx) * (y[k] - my);
  }
  f.slope = sxx > 0 ? sxy / sxx : kNaN;
  f.intercept = my - f.slope * mx;
  if (x.size() < 3 || !(sxx > 0)) {
    f.slope_error = kNaN;
    return f;
  }
  Real rss = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const Real e = y[k] - f.intercept - f.slope * x[k];
    rss += e * e;
  }
  f.slope_error = std::sqrt(rss / (n - 2) / sxx);
  return f;
}

// ---- PdfAccumulator ----

PdfAccumulator::PdfAccumulator(PdfBins bins, Real mean, const SampleFilter& filter)
    : bins_(std::move(bins)), mean_(mean), filter_(filter), counts_(bins_.size() + 2, 0) {
  TALUS_REQUIRE(mean > 0 && std::isfinite(mean),
                "PdfAccumulator: the mean must be > 0, got " << mean);
}

void PdfAccumulator::add(const ContactSample& c) {
  if (passes(c, filter_)) add_normalised(quantity_value(c, filter_.quantity) / mean_);
}

void PdfAccumulator::add_normalised(Real xi) {
  ++counts_[static_cast<std::size_t>(bins_.find(xi) + 1)];
}

void PdfAccumulator::merge(const PdfAccumulator& other) {
  TALUS_REQUIRE(other.bins_ == bins_ && other.mean_ == mean_ && other.filter_ == filter_,
                "PdfAccumulator::merge: different bins, mean or filter");
  for (std::size_t k = 0; k < counts_.size(); ++k) counts_[k] += other.counts_[k];
}

PdfResult PdfAccumulator::result() const {
  PdfResult r;
  const auto& e = bins_.edges();
  const std::size_t nb = bins_.size();
  r.edges = e;
  r.below = counts_.front();
  r.above = counts_.back();
  r.counts.assign(counts_.begin() + 1, counts_.end() - 1);
  for (const auto c : counts_) r.total += c;
  std::vector<Real> px, py, ex, ey;
  for (std::size_t k = 0; k < nb; ++k) {
    const Real lo = e[k], hi = e[k + 1];
    r.centers.push_back(0.5 * (lo + hi));
    r.log_centers.push_back(std::sqrt(lo * hi));
    const Real d =
        r.total > 0 ? static_cast<Real>(r.counts[k]) / (static_cast<Real>(r.total) * (hi - lo)) : 0;
    r.density.push_back(d);
    if (r.counts[k] == 0) continue;
    if (lo > 0 && hi <= 1) {
      px.push_back(std::log(r.log_centers.back()));
      py.push_back(std::log(d));
    } else if (lo >= 1) {
      ex.push_back(r.centers.back());
      ey.push_back(std::log(d));
    }
  }
  const LineFit fa = fit_line(px, py);
  const LineFit fb = fit_line(ex, ey);
  r.alpha = fa.slope;
  r.alpha_error = fa.slope_error;
  r.alpha_points = fa.points;
  r.beta = -fb.slope;
  r.beta_error = fb.slope_error;
  r.beta_points = fb.points;
  return r;
}

std::vector<double> PdfAccumulator::pack() const {
  std::vector<double> v(counts_.size());
  for (std::size_t k = 0; k < counts_.size(); ++k) v[k] = static_cast<double>(counts_[k]);
  return v;
}

PdfAccumulator PdfAccumulator::unpack(const double* data, PdfBins bins, Real mean,
                                      const SampleFilter& filter) {
  PdfAccumulator a(std::move(bins), mean, filter);
  for (std::size_t k = 0; k < a.counts_.size(); ++k) {
    a.counts_[k] = static_cast<std::int64_t>(std::llround(data[k]));
  }
  return a;
}

PdfResult compute_pdf(const std::vector<ContactSample>& contacts, const SampleFilter& filter,
                      const PdfBins& bins) {
  MeanAccumulator m(filter);
  for (const auto& c : contacts) m.add(c);
  PdfAccumulator p(bins, m.mean(), filter);
  for (const auto& c : contacts) p.add(c);
  return p.result();
}

}  // namespace talus::analysis
