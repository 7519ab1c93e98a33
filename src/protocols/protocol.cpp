#include "talus/protocols/protocol.hpp"

namespace talus::protocols {

const std::vector<Observable>& Protocol::observable_list() const {
  if (!have_observables_) {
    observables_ = observables();
    have_observables_ = true;
  }
  return observables_;
}

std::vector<std::pair<std::string, std::string>> Protocol::columns() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const Observable& o : observable_list()) out.emplace_back(o.name, o.unit);
  return out;
}

std::vector<double> Protocol::values() const {
  std::vector<double> out;
  out.reserve(observable_list().size());
  for (const Observable& o : observable_list()) out.push_back(o.value());
  return out;
}

}  // namespace talus::protocols
