// Mean profile <v>(y) of a per-disk quantity in bins of height (thesis chapter 4): e.g. the
// horizontal displacement x - x0 (m) or velocity v_x (m/s) of the disks of a sheared sample,
// optionally weighted (e.g. by the disk area for an area-weighted mean).
//
// n_bins equal bins of y on [y_min, y_max); bin k is [y_min + k h, y_min + (k+1) h). A
// sample outside [y_min, y_max) is not binned and only counted (`outside`). Per bin:
// count, sum w, sum w v, sum w v^2; mean = sum w v / sum w and standard deviation
// sqrt(sum w v^2 / sum w - mean^2) (NaN for an empty bin). Mergeable: the packed sums of
// per-rank accumulators (owned disks only) add up to the accumulator over every disk.
#pragma once

#include <cstdint>
#include <vector>

#include "talus/core/types.hpp"

namespace talus::analysis {

struct ProfileResult {
  std::vector<Real> centers;  ///< bin centres (m)
  std::vector<std::int64_t> counts;
  std::vector<Real> weights;  ///< sum w per bin
  std::vector<Real> mean;     ///< weighted mean of v (NaN when the bin is empty)
  std::vector<Real> stddev;   ///< weighted standard deviation of v (NaN when empty)
  std::int64_t outside = 0;   ///< samples outside [y_min, y_max)
};

class ProfileAccumulator {
 public:
  /// Per bin [count, sum w, sum w v, sum w v^2], then [outside].
  static constexpr std::size_t kBinSize = 4;

  ProfileAccumulator(Real y_min, Real y_max, int n_bins);

  /// Adds a sample at height y (m) of value v with weight w (>= 0).
  void add(Real y, Real value, Real weight = 1);
  /// Same bins required.
  void merge(const ProfileAccumulator& other);
  ProfileResult result() const;

  Real y_min() const { return y_min_; }
  Real y_max() const { return y_max_; }
  int bins() const { return n_bins_; }
  std::size_t pack_size() const { return data_.size(); }
  std::vector<double> pack() const { return data_; }
  static ProfileAccumulator unpack(const double* data, Real y_min, Real y_max, int n_bins);

 private:
  Real y_min_, y_max_;
  int n_bins_;
  std::vector<double> data_;
};

}  // namespace talus::analysis
