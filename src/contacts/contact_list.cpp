#include "talus/contacts/contact_list.hpp"

namespace talus::contacts {

void ContactList::permute(const std::vector<std::size_t>& perm) {
  std::vector<ContactSolve> s(perm.size());
  std::vector<ContactInfo> f(perm.size());
  for (std::size_t k = 0; k < perm.size(); ++k) {
    s[k] = solve_[perm[k]];
    f[k] = info_[perm[k]];
  }
  solve_.swap(s);
  info_.swap(f);
}

void KeyIndex::build(const std::vector<ContactKey>& keys) {
  std::size_t capacity = 16;
  while (capacity < 2 * keys.size()) capacity *= 2;
  mask_ = capacity - 1;
  slots_.assign(capacity, Slot{});
  for (std::size_t k = 0; k < keys.size(); ++k) {
    std::size_t s = slot_of(keys[k]);
    while (slots_[s].index >= 0) s = (s + 1) & mask_;
    slots_[s].key = keys[k];
    slots_[s].index = static_cast<std::int64_t>(k);
  }
}

}  // namespace talus::contacts
