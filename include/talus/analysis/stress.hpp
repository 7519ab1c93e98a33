// The Love-Weber (granular) stress tensor of a set of contacts (thesis chapter 4):
//
//   sigma_ab V = sum_c f_a l_b        (a: force component, b: branch component)
//
// with f the force on body i and l the branch vector (contact_sample.hpp). Compression is
// positive (fn > 0 and l along n give sigma_xx + sigma_yy > 0). With rolling resistance the
// tensor is not symmetric (the moments M enter the moment balance of the disks, not the
// sum), hence mu* uses sigma_xy + sigma_yx.
//
// Wall contacts (WallPolicy):
//  - include (default): counted with l from the contact point to the disk centre. Summing
//    f (x_c - x_b) over every contact of every disk b inside V gives, per disk-disk contact,
//    f l with the full branch, and, per disk-wall contact, f times (centre - contact point):
//    this is the standard Love-Weber stress of the disks inside V (the walls outside).
//  - exclude: only disk-disk contacts are summed (the inner network; V should then be the
//    area the inner contacts represent).
// Every contact given is summed, whatever the sign of fn (tensile bonded contacts count);
// a contact without force contributes 0.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "talus/analysis/contact_sample.hpp"

namespace talus::analysis {

using Mat2 = Eigen::Matrix2d;

/// f (x) l of one contact (N, i.e. N/m times m).
inline Mat2 force_branch(const ContactSample& c) {
  return contact_force(c) * c.branch.transpose();
}

/// Principal values of the symmetric part (m + m^T)/2 of a 2x2 tensor.
struct Principal {
  Real major = 0;  ///< largest principal value
  Real minor = 0;  ///< smallest principal value
  Real angle = 0;  ///< angle of the major direction from x (rad), in (-pi/2, pi/2]; 0 if isotropic
};
Principal principal(const Mat2& m);

/// (m_xy + m_yx) / (total_xx + total_yy): the friction coefficient of a partial tensor
/// `m` relative to the total's trace. NaN when the trace is 0.
Real partial_mu_star(const Mat2& m, const Mat2& total);

/// The stress of a set of contacts.
struct Stress {
  Mat2 sigma = Mat2::Zero();  ///< sigma_ab = (1/V) sum f_a l_b (N/m); row = force component
  Real p = 0;                 ///< (sigma_xx + sigma_yy) / 2 (N/m)
  Real q = 0;                 ///< (sigma_1 - sigma_2) / 2 >= 0 (N/m)
  Real mu_star = 0;           ///< (sigma_xy + sigma_yx) / (sigma_xx + sigma_yy); NaN if 0/0
  Real sigma1 = 0;            ///< major principal value of the symmetric part (N/m)
  Real sigma2 = 0;            ///< minor principal value of the symmetric part (N/m)
  Real angle = 0;             ///< direction of sigma1 from x (rad), in (-pi/2, pi/2]
  Real skew = 0;              ///< (sigma_xy - sigma_yx) / 2 (N/m), from the rolling moments
  std::int64_t count = 0;     ///< number of contacts summed
};

/// Stress from a sum S = sum f (x) l (N) and the area V (m^2, > 0).
Stress make_stress(const Mat2& sum, Real volume, std::int64_t count = 0);

/// Sums f (x) l over contacts; mergeable (per-rank partial sums).
class StressAccumulator {
 public:
  /// Packed layout: [S_xx, S_xy, S_yx, S_yy, count].
  static constexpr std::size_t kPackSize = 5;

  explicit StressAccumulator(WallPolicy walls = WallPolicy::include) : walls_(walls) {}

  /// Adds one contact (skipped when it is a wall contact and walls are excluded).
  void add(const ContactSample& c);
  /// Adds another accumulator's sums (same wall policy required).
  void merge(const StressAccumulator& other);
  /// The stress over the area `volume` (m^2, > 0).
  Stress result(Real volume) const;

  const Mat2& sum() const { return sum_; }
  std::int64_t count() const { return count_; }
  WallPolicy walls() const { return walls_; }

  /// The sums as kPackSize doubles; an MPI_SUM of packed vectors is the merged accumulator.
  std::vector<double> pack() const;
  static StressAccumulator unpack(const double* data, WallPolicy walls = WallPolicy::include);

 private:
  WallPolicy walls_;
  Mat2 sum_ = Mat2::Zero();
  std::int64_t count_ = 0;
};

}  // namespace talus::analysis
