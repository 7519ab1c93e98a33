#include "talus/analysis/profile.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "talus/core/error.hpp"

namespace talus::analysis {

ProfileAccumulator::ProfileAccumulator(Real y_min, Real y_max, int n_bins)
    : y_min_(y_min), y_max_(y_max), n_bins_(n_bins) {
  TALUS_REQUIRE(y_max > y_min && n_bins >= 1,
                "ProfileAccumulator: need y_min < y_max and n_bins >= 1");
  data_.assign(static_cast<std::size_t>(n_bins) * kBinSize + 1, 0.0);
}

void ProfileAccumulator::add(Real y, Real value, Real weight) {
  TALUS_REQUIRE(weight >= 0, "ProfileAccumulator::add: negative weight " << weight);
  if (!(y >= y_min_ && y < y_max_)) {
    data_.back() += 1;
    return;
  }
  const Real h = (y_max_ - y_min_) / n_bins_;
  const auto k =
      std::min(static_cast<std::size_t>((y - y_min_) / h), static_cast<std::size_t>(n_bins_ - 1));
  double* d = data_.data() + k * kBinSize;
  d[0] += 1;
  d[1] += weight;
  d[2] += weight * value;
  d[3] += weight * value * value;
}

void ProfileAccumulator::merge(const ProfileAccumulator& other) {
  TALUS_REQUIRE(other.y_min_ == y_min_ && other.y_max_ == y_max_ && other.n_bins_ == n_bins_,
                "ProfileAccumulator::merge: different bins");
  for (std::size_t k = 0; k < data_.size(); ++k) data_[k] += other.data_[k];
}

ProfileResult ProfileAccumulator::result() const {
  constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();
  ProfileResult r;
  const Real h = (y_max_ - y_min_) / n_bins_;
  for (int k = 0; k < n_bins_; ++k) {
    const double* d = data_.data() + static_cast<std::size_t>(k) * kBinSize;
    r.centers.push_back(y_min_ + (k + 0.5) * h);
    r.counts.push_back(std::llround(d[0]));
    r.weights.push_back(d[1]);
    if (d[1] > 0) {
      const Real m = d[2] / d[1];
      r.mean.push_back(m);
      r.stddev.push_back(std::sqrt(std::max(0.0, d[3] / d[1] - m * m)));
    } else {
      r.mean.push_back(nan);
      r.stddev.push_back(nan);
    }
  }
  r.outside = std::llround(data_.back());
  return r;
}

ProfileAccumulator ProfileAccumulator::unpack(const double* data, Real y_min, Real y_max,
                                              int n_bins) {
  ProfileAccumulator a(y_min, y_max, n_bins);
  std::copy(data, data + a.data_.size(), a.data_.begin());
  return a;
}

}  // namespace talus::analysis
