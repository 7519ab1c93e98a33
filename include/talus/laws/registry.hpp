// The one registry of contact-law parts: a pair law (contacts::PairLaw, scenes::PairLawSpec)
// is the composition of the parts listed in LawParts. Its parameters are the parts' Params
// (one struct that inherits them all, so a parameter is spelled `law.friction` wherever it is
// used), the scene keys of `[[laws]]` are the parts' parameter tables in this order (the reader
// parses and validates them, the resolved scene text writes them), the kernel features of a
// scene are the union of the parts' features over its pair laws, a contact's constants of one
// step are the parts' `derive` in this order, and a contact's history (what migrates and is
// checkpointed with it) is the parts' History records.
//
// Adding a part: its header in this folder (Params, parameters, features, derive; its kernel
// update and projection if it has a row of the local solve) and one entry of LawParts below.
// See docs/architecture.md, "Extension points".
#pragma once

#include "talus/core/archive.hpp"
#include "talus/laws/cement_bond.hpp"
#include "talus/laws/coulomb.hpp"
#include "talus/laws/part.hpp"
#include "talus/laws/restitution.hpp"
#include "talus/laws/rolling.hpp"
#include "talus/laws/signorini.hpp"

namespace talus::laws {

/// The per-contact history of a part without one (an empty base of its own type, so that
/// several such parts do not repeat a base).
template <class Part>
struct NoHistory {
  static constexpr int kPacked = 0;
  void pack(double*) const {}
  void unpack(const double*) {}
  void checkpoint(core::Archive&) {}
};
template <class Part>
struct HistoryOf {
  using type = NoHistory<Part>;
};
template <class Part>
requires requires {
  typename Part::History;
}
struct HistoryOf<Part> {
  using type = typename Part::History;
};

/// A list of law parts, and what is made of it.
template <class... Parts>
struct PartList {
  /// Calls f.template operator()<Part>() for each part, in order.
  template <class F>
  static constexpr void for_each(F&& f) {
    (f.template operator()<Parts>(), ...);
  }
  /// All parts' parameters in one struct.
  struct Params : Parts::Params... {};
  /// All parts' per-contact histories in one struct: what goes with a contact from one step
  /// to the next, when it migrates (kPacked doubles, pack / unpack) and into checkpoints.
  struct History : HistoryOf<Parts>::type... {
    static constexpr int kPacked = (0 + ... + HistoryOf<Parts>::type::kPacked);
    void pack(double* out) const {
      ((static_cast<const typename HistoryOf<Parts>::type&>(*this).pack(out),
        out += HistoryOf<Parts>::type::kPacked),
       ...);
    }
    void unpack(const double* in) {
      ((static_cast<typename HistoryOf<Parts>::type&>(*this).unpack(in),
        in += HistoryOf<Parts>::type::kPacked),
       ...);
    }
    void checkpoint(core::Archive& ar) {
      (static_cast<typename HistoryOf<Parts>::type&>(*this).checkpoint(ar), ...);
    }
  };
};

/// The registry. The order is the order of the keys in `[[laws]]` and in the resolved scene,
/// and of `derive` (Restitution sets the shifts that SignoriniNormal adds the gap term to).
using LawParts =
    PartList<CoulombFriction, RollingFriction, Restitution, SignoriniNormal, CementBond>;

/// The parameters of one pair law, defaults as in the parts.
using PairLawParams = LawParts::Params;
/// The history of one contact (contacts::ContactInfo::bond_data).
using ContactHistory = LawParts::History;

/// The kernel features (laws::Feature bits) the law needs.
inline unsigned features(const PairLawParams& law) {
  unsigned f = kNoFeature;
  LawParts::for_each([&]<class Part>() { f |= Part::features(law); });
  return f;
}

/// The contact's constants of the step.
inline StepTerms derive(const PairLawParams& law, const StepInput& in) {
  StepTerms out;
  LawParts::for_each([&]<class Part>() { Part::derive(law, in, out); });
  return out;
}

/// Calls f(key, value, part) for every parameter of the law, in the registry's order, with
/// value a reference into `law` (Real& or const Real&).
template <class Law, class F>
void for_each_parameter(Law& law, F&& f) {
  LawParts::for_each([&]<class Part>() {
    for (const auto& p : Part::parameters) f(p, law.*(p.member));
  });
}

}  // namespace talus::laws
