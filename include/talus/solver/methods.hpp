// The methods that solve a step's contact problem (solver.method in a scene, docs/input.md):
// one table, from the input keyword to the method. A new method is its own files plus a row.
#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace talus::solver {

enum class Method {
  nlgs,  ///< nonlinear Gauss-Seidel (solver/nlgs.hpp), serial and parallel (DDM)
  apgd,  ///< accelerated projected gradient (solver/apgd.hpp), serial
};

struct MethodEntry {
  std::string_view name;  ///< the input keyword
  Method method;
  bool parallel;  ///< runs on several ranks
};

inline constexpr std::array<MethodEntry, 2> kMethods{{
    {"nlgs", Method::nlgs, true},
    {"apgd", Method::apgd, false},
}};

inline std::optional<MethodEntry> find_method(std::string_view name) {
  for (const MethodEntry& m : kMethods)
    if (m.name == name) return m;
  return std::nullopt;
}

}  // namespace talus::solver
