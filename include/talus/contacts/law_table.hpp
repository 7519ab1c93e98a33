// The material-pair law table: for each unordered pair of material ids (walls included),
// the contact law parameters. Missing pairs are an input error caught by the scene reader.
#pragma once

#include <vector>

#include "talus/core/types.hpp"

namespace talus::contacts {

/// Parameters of the contact law between two materials. Units as in PairLawSpec.
struct PairLaw {
  Real friction = 0.0;          ///< mu_s
  Real rolling_friction = 0.0;  ///< mu_r
  Real restitution_n = 0.0, restitution_t = 0.0, restitution_r = 0.0;
  Real bond_strength = 0.0;      ///< sigma_a of bonds (N/m^2): f_a = l sigma_a
  Real residual_adhesion = 0.0;  ///< sigma_a of touching unbonded contacts (N/m^2)
  Real bond_create_gap = 0.02;   ///< delta_cre
  Real bond_eps_n = 0.02, bond_eps_t = 0.02;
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

  /// Features used by any defined pair.
  bool any_rolling() const;
  bool any_bonds() const;
  bool any_residual_adhesion() const;
  /// Some pair has a normal restitution rho_n > 0 (impacts from an open gap need the impact
  /// law of ContactSolve::open_shift).
  bool any_restitution() const;

 private:
  int n_;
  std::vector<PairLaw> laws_;
};

}  // namespace talus::contacts
