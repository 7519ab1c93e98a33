// The material-pair law table: for each unordered pair of material ids (walls included),
// the contact law parameters. Missing pairs are an input error caught by the scene reader.
#pragma once

#include <vector>

#include "talus/core/types.hpp"
#include "talus/laws/cement_bond.hpp"
#include "talus/laws/registry.hpp"
#include "talus/laws/restitution.hpp"

namespace talus::contacts {

/// Parameters of the contact law between two materials: the parts of laws/registry.hpp (units
/// in their headers).
struct PairLaw : laws::PairLawParams {
  bool defined = false;
};

class LawTable {
 public:
  explicit LawTable(int n_materials = 0) : n_(n_materials), laws_(n_materials * n_materials) {}
  int n_materials() const { return n_; }
  /// Sets the law of the pair (a, b) and of (b, a).
  void set(int a, int b, const PairLaw& law);
  const PairLaw& get(int a, int b) const { return laws_[a * n_ + b]; }
  /// Index of the pair in [0, n^2), stored in contacts.
  int index(int a, int b) const { return a * n_ + b; }
  const PairLaw& at_index(int k) const { return laws_[k]; }

  /// The kernel features (laws::Feature bits) some defined pair needs.
  unsigned features() const;
  /// Some pair makes cement bonds (sigma_a > 0).
  bool any_bonds() const;
  /// Some pair has a normal restitution rho_n > 0 (impacts from an open gap need the impact
  /// law of ContactSolve::open_shift).
  bool any_restitution() const { return (features() & laws::kImpacts) != 0; }
  /// The largest laws::CementBond::reach_fraction over the defined pairs (-).
  Real bond_reach_fraction() const;

 private:
  int n_;
  std::vector<PairLaw> laws_;
};

}  // namespace talus::contacts
