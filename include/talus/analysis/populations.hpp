// Contact populations by mobilisation of friction (thesis chapter 4).
//
// A force-carrying contact (fn > force_threshold, default 0) is
//  - sliding   when |ft| >= (1 - eta_s) mu_s fn      (eta_s default 1e-3),
//  - rolling   when |M|  >= (1 - eta_r) mu_r l fn    (eta_r default 1e-3, l = `lever`),
// using the contact's own mu_s, mu_r and l. eta is the relative tolerance of "on the
// threshold" for the solver's converged forces. With mu_s = 0 every force-carrying contact
// is sliding (0 >= 0), with mu_r = 0 every one is rolling. For a cohesive law the criterion
// is still taken on fn as given (the caller may pass a shifted fn if the threshold includes
// the adhesion). The velocities ut, ur are not used.
//
// Populations: s-nr (sliding, not rolling), ns-r, s-r, ns-nr. Contacts that carry no force
// (fn <= force_threshold, including tensile bonded contacts) form the "other" group: they
// are in no population but their f (x) l is kept so that the partial tensors add up to the
// total Love-Weber tensor of every contact added.
//
// Per population P: count, fraction = count / (number of force-carrying contacts), partial
// stress sigma^P = (1/V) sum_{c in P} f (x) l, and the partial friction coefficient
//   mu*_P = (sigma^P_xy + sigma^P_yx) / (sigma_xx + sigma_yy)
// with the TOTAL trace, so that sum_P mu*_P + mu*_other = mu* exactly (mu*_other = 0 when
// no contact is tensile and the zero-force contacts carry no tangential force), and
//   k = (mu*_s-nr - mu*_ns-r) / (mu*_s-nr + mu*_ns-r)    (NaN when the denominator is 0).
// Wall contacts follow the WallPolicy (stress.hpp) for everything (counts too).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "talus/analysis/contact_sample.hpp"
#include "talus/analysis/stress.hpp"

namespace talus::analysis {

enum class Population : int { s_nr = 0, ns_r = 1, s_r = 2, ns_nr = 3 };
inline constexpr int kPopulationCount = 4;

/// "s-nr", "ns-r", "s-r", "ns-nr".
const char* population_name(Population p);

struct PopulationSettings {
  Real eta_s = 1e-3;         ///< relative tolerance of the sliding threshold
  Real eta_r = 1e-3;         ///< relative tolerance of the rolling threshold
  Real force_threshold = 0;  ///< force-carrying: fn > force_threshold (N/m)
  WallPolicy walls = WallPolicy::include;
};

/// |ft| >= (1 - eta_s) mu_s fn.
bool is_sliding(const ContactSample& c, Real eta_s = 1e-3);
/// |M| >= (1 - eta_r) mu_r l fn.
bool is_rolling(const ContactSample& c, Real eta_r = 1e-3);
/// The population of a force-carrying contact; nullopt when it carries no force.
std::optional<Population> classify(const ContactSample& c, const PopulationSettings& s = {});

struct PopulationStats {
  std::int64_t count = 0;
  Real fraction = 0;          ///< count / force-carrying count (other: count / all added)
  Mat2 sigma = Mat2::Zero();  ///< partial stress (N/m)
  Real mu_star = 0;           ///< partial friction coefficient (total trace)
};

struct PopulationResult {
  std::array<PopulationStats, kPopulationCount> populations;  ///< indexed by Population
  PopulationStats other;            ///< contacts without force (fn <= force_threshold)
  Stress total;                     ///< stress of every contact added
  std::int64_t force_carrying = 0;  ///< number of force-carrying contacts
  Real k = 0;                       ///< (mu*_s-nr - mu*_ns-r) / (mu*_s-nr + mu*_ns-r)
  const PopulationStats& operator[](Population p) const {
    return populations[static_cast<std::size_t>(p)];
  }
};

class PopulationAccumulator {
 public:
  /// Groups s-nr, ns-r, s-r, ns-nr, other; each [count, S_xx, S_xy, S_yx, S_yy].
  static constexpr std::size_t kGroupSize = 5;
  static constexpr std::size_t kPackSize = kGroupSize * (kPopulationCount + 1);

  explicit PopulationAccumulator(const PopulationSettings& settings = {}) : settings_(settings) {}

  void add(const ContactSample& c);
  /// Same settings required.
  void merge(const PopulationAccumulator& other);
  /// The populations over the area `volume` (m^2, > 0).
  PopulationResult result(Real volume) const;

  const PopulationSettings& settings() const { return settings_; }

  std::vector<double> pack() const;
  static PopulationAccumulator unpack(const double* data, const PopulationSettings& settings = {});

 private:
  PopulationSettings settings_;
  std::array<std::int64_t, kPopulationCount + 1> count_{};
  std::array<Mat2, kPopulationCount + 1> sum_{Mat2::Zero(), Mat2::Zero(), Mat2::Zero(),
                                              Mat2::Zero(), Mat2::Zero()};
};

}  // namespace talus::analysis
