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

}  // namespace talus::contacts
