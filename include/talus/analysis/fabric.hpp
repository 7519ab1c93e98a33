// Fabric of the force-carrying contact network and its split by force class (thesis
// chapter 4).
//
// Total fabric: F = <n (x) n> over the force-carrying contacts (fn > force_threshold, default
// 0); principal values F1 >= F2, anisotropy a = 2 (F1 - F2), principal direction theta_F of
// F1 from x in (-pi/2, pi/2]. n and -n give the same n (x) n.
//
// Force classes: xi = fn / <fn>, with <fn> given to the constructor (two passes: a
// MeanAccumulator of pdf.hpp over the same contacts first, reduced over the ranks; or
// compute_fabric for a serial list). Class k is [e_k, e_k+1), the last one [e_last, inf);
// e_0 must be 0 so that every force-carrying contact is in a class.
// For each class: its own fabric F^xi = <n (x) n>_class and the SIGNED anisotropy
//   a'(xi) = 2 (F'_11 - F'_22) = 2 [(F_xx - F_yy) cos 2 theta_s + 2 F_xy sin 2 theta_s]
// in the frame of the principal directions of the TOTAL stress (1 = major = most compressive
// direction theta_s of the symmetric part of sum f (x) l over every contact added; the
// thesis's choice): a' < 0 when the class is oriented along the minor stress direction.
// The class centre is the mean xi of its contacts. xi0 = the first xi (scanning the
// non-empty classes by increasing xi) where a' changes sign, linearly interpolated between
// the centres of the two classes; the centre itself when a' = 0 there; NaN if none.
// The partial friction coefficient of a class is
//   mu*(xi) = (S^xi_xy + S^xi_yx) / (S_xx + S_yy),  S = sum f (x) l,
// with the total trace, so the classes plus the "other" group (contacts that carry no force,
// kept for their f (x) l only) sum to mu* exactly.
// Strong and weak networks (thesis section 4.5, Fig. 4.20): the force-carrying grain-grain
// contacts (not those with walls, whatever the WallPolicy: a wall's contacts all share its
// normal) with xi >= network_split (default 1: fn >= <fn>) and below it; for each its fabric,
// anisotropy a and direction theta as for the total, and the distribution P(theta) of the contact
// directions theta = atan2(n_y, n_x) folded into [0, pi) (n and -n are one direction) over
// `orientation_bins` equal bins: P_k = count_k / (N_network pi / bins), so that the integral
// over [0, pi) is 1 and an isotropic network has P = 1 / pi.
// Wall contacts follow the WallPolicy (stress.hpp) for everything.
#pragma once

#include <cstdint>
#include <vector>

#include "talus/analysis/contact_sample.hpp"
#include "talus/analysis/stress.hpp"

namespace talus::analysis {

/// 0, 0.25, 0.5, ..., 3 (13 classes, the last [3, inf)).
std::vector<Real> default_fabric_class_edges();

struct FabricSettings {
  std::vector<Real> class_edges = default_fabric_class_edges();  ///< lower edges of the classes
  Real force_threshold = 0;  ///< force-carrying: fn > force_threshold (N/m)
  WallPolicy walls = WallPolicy::include;
  Real network_split = 1;     ///< strong network: xi >= network_split
  int orientation_bins = 36;  ///< bins of P(theta) on [0, pi)
  bool operator==(const FabricSettings&) const = default;
};

/// The strong or the weak network.
struct FabricNetwork {
  std::int64_t count = 0;
  Mat2 fabric = Mat2::Zero();     ///< <n (x) n> (NaN when empty)
  Real a = 0;                     ///< 2 (f1 - f2) (NaN when empty)
  Real theta = 0;                 ///< direction of f1 (rad), in (-pi/2, pi/2] (NaN when empty)
  std::vector<Real> orientation;  ///< P(theta) per bin (1/rad; NaN when empty)
};

struct FabricClass {
  Real lower = 0, upper = 0;  ///< class [lower, upper) of xi (upper = inf for the last)
  std::int64_t count = 0;
  Real fraction = 0;           ///< count / force-carrying count
  Real xi_mean = 0;            ///< mean xi of the class (NaN when empty)
  Mat2 fabric = Mat2::Zero();  ///< <n (x) n> over the class (NaN when empty)
  Real a_prime = 0;            ///< signed anisotropy in the stress frame (NaN when empty)
  Real mu_star = 0;            ///< partial friction coefficient (total trace)
};

struct FabricResult {
  Mat2 fabric = Mat2::Zero();  ///< <n (x) n> over the force-carrying contacts
  Real f1 = 0, f2 = 0;         ///< principal values, f1 >= f2
  Real a = 0;                  ///< 2 (f1 - f2)
  Real theta = 0;              ///< direction of f1 (rad), in (-pi/2, pi/2]
  std::int64_t count = 0;      ///< force-carrying contacts
  Real stress_angle = 0;       ///< theta_s: major direction of the total stress (rad)
  Real a_prime = 0;            ///< total signed anisotropy in the stress frame
  Real mu_star = 0;            ///< (S_xy + S_yx) / (S_xx + S_yy) over every contact added
  Real mu_star_other = 0;      ///< part of mu* from the contacts without force
  std::vector<FabricClass> classes;
  Real xi0 = 0;  ///< where a'(xi) changes sign; NaN if it does not
  FabricNetwork strong, weak;
  std::vector<Real> orientation_edges;  ///< bin edges of P(theta), 0 .. pi (rad)
};

/// Signed anisotropy 2 (e1.F e1 - e2.F e2) of a fabric in the frame at angle `angle`.
Real signed_anisotropy(const Mat2& fabric, Real angle);

class FabricAccumulator {
 public:
  /// Per group (classes, then other): [count, sum xi, sum nxnx, sum nxny, sum nyny,
  /// S_xx, S_xy, S_yx, S_yy]; then per network (weak, strong): [count, sum nxnx, sum nxny,
  /// sum nyny, counts of the orientation bins...].
  static constexpr std::size_t kGroupSize = 9;
  static constexpr std::size_t kNetworkHead = 4;

  /// `mean_fn` = <fn> over the force-carrying contacts (N/m, > 0).
  FabricAccumulator(Real mean_fn, FabricSettings settings = {});

  void add(const ContactSample& c);
  /// Same mean and settings required.
  void merge(const FabricAccumulator& other);
  FabricResult result() const;

  Real mean_fn() const { return mean_fn_; }
  const FabricSettings& settings() const { return settings_; }
  std::size_t pack_size() const { return data_.size(); }
  std::vector<double> pack() const { return data_; }
  static FabricAccumulator unpack(const double* data, Real mean_fn, FabricSettings settings = {});

 private:
  double* group(std::size_t g) { return data_.data() + g * kGroupSize; }
  const double* group(std::size_t g) const { return data_.data() + g * kGroupSize; }
  std::size_t classes() const { return settings_.class_edges.size(); }
  std::size_t network_offset(int strong) const {
    return (classes() + 1) * kGroupSize +
           static_cast<std::size_t>(strong) *
               (kNetworkHead + static_cast<std::size_t>(settings_.orientation_bins));
  }

  Real mean_fn_;
  FabricSettings settings_;
  std::vector<double> data_;  ///< the packed sums (counts as doubles: exact below 2^53)
};

/// Both passes over a serial contact list (<fn> from the same contacts).
FabricResult compute_fabric(const std::vector<ContactSample>& contacts,
                            const FabricSettings& settings = {});

}  // namespace talus::analysis
