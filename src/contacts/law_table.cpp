#include "talus/contacts/law_table.hpp"

#include <algorithm>

#include "talus/core/error.hpp"

namespace talus::contacts {

void LawTable::set(int a, int b, const PairLaw& law) {
  TALUS_REQUIRE(a >= 0 && a < n_ && b >= 0 && b < n_, "material id out of range");
  PairLaw l = law;
  l.defined = true;
  laws_[a * n_ + b] = l;
  laws_[b * n_ + a] = l;
}

unsigned LawTable::features() const {
  unsigned f = laws::kNoFeature;
  for (const auto& l : laws_)
    if (l.defined) f |= laws::features(l);
  return f;
}

bool LawTable::any_bonds() const {
  for (const auto& l : laws_)
    if (l.defined && laws::CementBond::bonds(l)) return true;
  return false;
}

Real LawTable::bond_reach_fraction() const {
  Real f = 0;
  for (const auto& l : laws_)
    if (l.defined) f = std::max(f, laws::CementBond::reach_fraction(l));
  return f;
}

}  // namespace talus::contacts
