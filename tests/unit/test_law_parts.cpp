// The contact law's parts and their registry (laws/registry.hpp): the [[laws]] keys and
// defaults against docs/input.md, the features, the step terms against the formulas of
// docs/model.md section 4, the contact history's packing and checkpoint, the reader's use of
// the parameter tables, and the membrane link's law.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "talus/contacts/contact_list.hpp"
#include "talus/contacts/law_table.hpp"
#include "talus/core/archive.hpp"
#include "talus/core/error.hpp"
#include "talus/io/scene_reader.hpp"
#include "talus/laws/membrane_link.hpp"
#include "talus/laws/registry.hpp"

namespace fs = std::filesystem;
using talus::Real;
using talus::Vec2;
namespace laws = talus::laws;

namespace {

struct Key {
  std::string key;
  Real default_value = 0;
};

/// The registry's keys with their defaults, in order.
std::vector<Key> registry_keys() {
  std::vector<Key> out;
  laws::PairLawParams law;
  laws::for_each_parameter(law, [&](const auto& p, Real& v) {
    out.push_back(Key{std::string(p.key), v});
  });
  return out;
}

TEST(LawParts, DocsTableIsTheRegistry) {
  // The rows of the [[laws]] table of docs/input.md after `a`, `b`: key and default.
  std::ifstream in(fs::path(TALUS_SOURCE_DIR) / "docs" / "input.md");
  ASSERT_TRUE(in);
  std::string line;
  bool in_section = false;
  std::vector<Key> docs;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) in_section = line == "## `[[laws]]`";
    if (!in_section || line.rfind("| `", 0) != 0 || line.rfind("| `a`", 0) == 0) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    std::string cell;
    while (std::getline(ss, cell, '|')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 4u) << line;
    auto trim = [](std::string s) {
      s.erase(0, s.find_first_not_of(" `"));
      s.erase(s.find_last_not_of(" `") + 1);
      return s;
    };
    docs.push_back(Key{trim(cells[0]), std::stod(trim(cells[3]))});
  }
  const std::vector<Key> reg = registry_keys();
  ASSERT_EQ(docs.size(), reg.size());
  for (std::size_t k = 0; k < reg.size(); ++k) {
    EXPECT_EQ(docs[k].key, reg[k].key);
    EXPECT_EQ(docs[k].default_value, reg[k].default_value) << reg[k].key;
  }
}

TEST(LawParts, KeysAreUniqueAndTheReaderReadsThemAll) {
  const std::vector<Key> reg = registry_keys();
  std::string scene = "[[materials]]\nname = \"g\"\n[[laws]]\na = \"g\"\nb = \"g\"\n";
  for (std::size_t k = 0; k < reg.size(); ++k) {
    for (std::size_t q = 0; q < k; ++q) EXPECT_NE(reg[k].key, reg[q].key);
    // Distinct values in every range: 0.5 + k / 100 (the restitutions' range is [0, 1]).
    scene += reg[k].key + " = " + std::to_string(0.5 + 0.01 * static_cast<Real>(k)) + "\n";
  }
  scene += "[solver]\ndt = 1e-3\nsteps = 1\n";
  const auto s = talus::io::read_scene_string(scene, "laws.toml");
  ASSERT_EQ(s.pair_laws.size(), 1u);
  std::vector<Real> read;
  laws::for_each_parameter(s.pair_laws[0], [&](const auto&, const Real& v) { read.push_back(v); });
  ASSERT_EQ(read.size(), reg.size());
  for (std::size_t k = 0; k < reg.size(); ++k)
    EXPECT_DOUBLE_EQ(read[k], 0.5 + 0.01 * static_cast<Real>(k)) << reg[k].key;
}

TEST(LawParts, ReaderRejectsOutOfRangeParameters) {
  const std::string base = "[[materials]]\nname = \"g\"\n[solver]\ndt = 1e-3\nsteps = 1\n";
  for (const char* bad : {"friction = -1", "restitution_n = 1.5", "bond_eps_n = 0"}) {
    const std::string scene = base + "[[laws]]\na = \"g\"\nb = \"g\"\n" + bad + "\n";
    try {
      talus::io::read_scene_string(scene, "laws.toml");
      ADD_FAILURE() << bad << " accepted";
    } catch (const talus::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(bad).substr(0, std::string(bad).find(' '))),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(LawParts, Features) {
  laws::PairLawParams l;
  EXPECT_EQ(laws::features(l), laws::kNoFeature);
  l.rolling_friction = 0.1;
  EXPECT_EQ(laws::features(l), laws::kRollingRow);
  l.residual_adhesion = 1;
  EXPECT_EQ(laws::features(l), laws::kRollingRow | laws::kAdhesion);
  l.restitution_n = 0.5;
  EXPECT_EQ(laws::features(l), laws::kRollingRow | laws::kAdhesion | laws::kImpacts);

  talus::contacts::LawTable table(2);
  talus::contacts::PairLaw a, b;
  b.bond_strength = 1e5;
  table.set(0, 0, a);
  EXPECT_EQ(table.features(), laws::kNoFeature);
  EXPECT_FALSE(table.any_bonds());
  EXPECT_EQ(table.bond_reach_fraction(), 0.0);
  table.set(0, 1, b);
  EXPECT_EQ(table.features(), laws::kAdhesion);
  EXPECT_TRUE(table.any_bonds());
  EXPECT_DOUBLE_EQ(table.bond_reach_fraction(), 0.06);
}

TEST(LawParts, StepTermsAreTheModelsFormulas) {
  laws::PairLawParams l;
  l.friction = 0.4;
  l.rolling_friction = 0.1;
  l.restitution_n = 0.3;
  l.restitution_t = 0.2;
  l.restitution_r = 0.1;
  l.bond_strength = 2e5;
  l.residual_adhesion = 3e3;
  laws::StepInput in;
  in.dt = 1e-3;
  in.theta = 0.5;
  in.lever = 1.5;
  in.un = -0.7;
  in.ut = 0.2;
  in.ur = -0.05;
  for (const Real g_star : {-1e-4, 2e-4}) {
    for (const bool bonded : {false, true}) {
      in.g_star = g_star;
      in.bonded = bonded;
      const laws::StepTerms t = laws::derive(l, in);
      Real shift_n = l.restitution_n * in.un;
      if (g_star > 0) shift_n += g_star / (in.theta * in.dt);
      EXPECT_EQ(t.shift_n, shift_n);
      EXPECT_EQ(t.shift_t, l.restitution_t * in.ut);
      EXPECT_EQ(t.shift_r, l.restitution_r * in.ur);
      EXPECT_EQ(t.mu, l.friction);
      EXPECT_EQ(t.mu_r_l, l.rolling_friction * in.lever);
      const Real na = bonded        ? in.lever * l.bond_strength * in.dt
                      : g_star <= 0 ? in.lever * l.residual_adhesion * in.dt
                                    : 0.0;
      EXPECT_EQ(t.na, na);
    }
  }
}

TEST(LawParts, BondRuptureAndMode) {
  laws::CementBond::Params p;  // eps_n = eps_t = 0.02
  EXPECT_FALSE(laws::CementBond::breaks(p, 0.019, 0.0, 1.0));
  EXPECT_TRUE(laws::CementBond::breaks(p, 0.021, 0.0, 1.0));
  EXPECT_TRUE(laws::CementBond::breaks(p, 0.015, 0.015, 1.0));  // outside the ellipse
  EXPECT_FALSE(laws::CementBond::creates(p, 0.0, 1.0));         // sigma_a = 0: no bonds
  p.bond_strength = 1;
  EXPECT_TRUE(laws::CementBond::creates(p, 0.019, 1.0));
  EXPECT_FALSE(laws::CementBond::creates(p, 0.02, 1.0));
  EXPECT_EQ(laws::CementBond::mode(1, 0.5, 0.5), laws::RuptureMode::tension);
  EXPECT_EQ(laws::CementBond::mode(0.1, 0.5, 0.5), laws::RuptureMode::sliding);
  EXPECT_EQ(laws::CementBond::mode(0.1, 0.2, 0.5), laws::RuptureMode::rolling);
}

TEST(LawParts, BondEndOfStepAccumulatesThenBreaks) {
  laws::CementBond::Params p;  // eps_n = eps_t = 0.02
  laws::BondHistory h;
  laws::BondMotion m;
  m.dt = 0.5;
  m.slide_rate = 0.1;
  m.spin_rate = -0.2;
  m.lever = 1.0;
  m.d_n = 0.01;  // inside the ellipse: holds, the opening is not asked for
  int asked = 0;
  const auto opening = [&] {
    ++asked;
    return -0.3;  // closing: counts as no opening
  };
  EXPECT_FALSE(laws::CementBond::end_of_step(p, m, h, opening));
  EXPECT_FALSE(laws::CementBond::end_of_step(p, m, h, opening));
  EXPECT_EQ(asked, 0);
  EXPECT_DOUBLE_EQ(h.slide, 0.1);  // 2 steps of 0.5 s at 0.1 m/s
  EXPECT_DOUBLE_EQ(h.roll, -0.2);
  // Outside: sliding |0.15| against rolling 0.5 l |-0.3| = 0.15 and opening 0: sliding wins
  // the tie with rolling (mode), tension loses to both.
  m.d_t = 0.03;
  const auto broke = laws::CementBond::end_of_step(p, m, h, opening);
  ASSERT_TRUE(broke);
  EXPECT_EQ(asked, 1);
  EXPECT_DOUBLE_EQ(h.slide, 0.15);
  EXPECT_DOUBLE_EQ(h.roll, -0.3);
  EXPECT_EQ(*broke, laws::RuptureMode::sliding);
  m.spin_rate = -1.0;  // now rolling 0.5 |-0.8| = 0.4 > sliding 0.2
  EXPECT_EQ(laws::CementBond::end_of_step(p, m, h, opening), laws::RuptureMode::rolling);
  EXPECT_EQ(laws::CementBond::end_of_step(p, m, h, [] { return 5.0; }), laws::RuptureMode::tension);
}

TEST(LawParts, ContactHistoryPacksAndCheckpoints) {
  static_assert(laws::ContactHistory::kPacked == laws::BondHistory::kPacked);
  talus::contacts::Bond b;
  b.point_i = Vec2(1, 2);
  b.point_j = Vec2(-3, 4);
  b.gap0 = 0.25;
  b.slide = -1e-3;
  b.roll = 0.5;
  std::vector<double> packed(laws::ContactHistory::kPacked);
  b.pack(packed.data());
  talus::contacts::Bond c;
  c.unpack(packed.data());
  EXPECT_EQ(c.point_i, b.point_i);
  EXPECT_EQ(c.point_j, b.point_j);
  EXPECT_EQ(c.gap0, b.gap0);
  EXPECT_EQ(c.slide, b.slide);
  EXPECT_EQ(c.roll, b.roll);
  // The checkpoint holds the fields in the order of the contact list's layout "contacts-2".
  talus::core::Archive out;
  out(b);
  talus::core::Archive flat;
  flat(b.point_i, b.point_j, b.gap0, b.slide, b.roll);
  EXPECT_EQ(out.bytes(), flat.bytes());
  talus::core::Archive in(out.bytes());
  talus::contacts::Bond d;
  in(d);
  EXPECT_TRUE(in.at_end());
  EXPECT_EQ(d.point_j, b.point_j);
  EXPECT_EQ(d.roll, b.roll);
}

TEST(LawParts, MembraneLinkLaw) {
  EXPECT_TRUE(laws::MembraneLink::taut(0.6, 1.0));
  EXPECT_FALSE(laws::MembraneLink::taut(0.5, 1.0));
  laws::StepInput in;
  in.dt = 1e-3;
  in.theta = 0.5;
  in.g_star = 0.8;
  const laws::StepTerms t = laws::MembraneLink::taut_terms(in, 1.0);
  EXPECT_DOUBLE_EQ(t.shift_n, 0.2 / (0.5e-3));  // the gap may open up to the length
  EXPECT_EQ(t.mu, 0);
  EXPECT_EQ(t.mu_r_l, 0);
  EXPECT_EQ(t.na, 0);
  in.g_star = 1.2;  // beyond its length: may not open further
  EXPECT_EQ(laws::MembraneLink::taut_terms(in, 1.0).shift_n, 0);
  EXPECT_EQ(laws::MembraneLink::taut_warm_start(-2.0), 2.0);
  EXPECT_EQ(laws::MembraneLink::slack_warm_start(-2.0), 0.0);
  EXPECT_EQ(laws::MembraneLink::length(-0.1), 0.0);
  EXPECT_DOUBLE_EQ(laws::MembraneLink::length(0.1, 0.05, 2.0), 0.2);
}

TEST(LawParts, ImpulseBox) {
  const laws::ImpulseBox b = laws::impulse_box(0.5, 0.1, 2.0, 4.0);
  EXPECT_EQ(b.n_min, -2.0);
  EXPECT_EQ(b.t_max, 3.0);
  EXPECT_DOUBLE_EQ(b.s_max, 0.6);
  const laws::ImpulseBox z = laws::impulse_box(0.5, 0.1, 2.0, -3.0);  // N below -Na
  EXPECT_EQ(z.t_max, 0.0);
  EXPECT_EQ(z.s_max, 0.0);
}

}  // namespace
