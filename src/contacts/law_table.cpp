#include "talus/contacts/law_table.hpp"

#include "talus/core/error.hpp"

namespace talus::contacts {

void LawTable::set(int a, int b, const PairLaw& law) {
  TALUS_REQUIRE(a >= 0 && a < n_ && b >= 0 && b < n_, "material id out of range");
  PairLaw l = law;
  l.defined = true;
  laws_[a * n_ + b] = l;
  laws_[b * n_ + a] = l;
}

bool LawTable::any_rolling() const {
  for (const auto& l : laws_)
    if (l.defined && l.rolling_friction > 0) return true;
  return false;
}
bool LawTable::any_restitution() const {
  for (const auto& l : laws_)
    if (l.defined && l.restitution_n > 0) return true;
  return false;
}
bool LawTable::any_bonds() const {
  for (const auto& l : laws_)
    if (l.defined && l.bond_strength > 0) return true;
  return false;
}
bool LawTable::any_residual_adhesion() const {
  for (const auto& l : laws_)
    if (l.defined && l.residual_adhesion > 0) return true;
  return false;
}

}  // namespace talus::contacts
