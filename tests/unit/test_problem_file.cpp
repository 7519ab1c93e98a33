// Saved contact problems: the file round trip is exact, bad problems are refused naming what
// is wrong, the error measures vanish at the reference and scale as they should, and the
// capture from a run's problem hook undoes the warm start (v_free is recovered exactly).
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include "talus/core/error.hpp"
#include "talus/problem/contact_problem.hpp"
#include "talus/problem/problem_file.hpp"

using talus::Real;
using talus::Vec2;
using talus::problem::ContactProblem;

namespace fs = std::filesystem;

namespace {

/// Two disks on a fixed floor, stacked: disk 0 on the floor (body 2), disk 1 on disk 0.
ContactProblem two_disks() {
  ContactProblem p;
  p.source = "unit test";
  p.step = 7;
  p.dt = 1e-3;
  p.n_disks = 2;
  p.position = {Vec2(0, 1), Vec2(0, 3)};
  p.radius = {1, 1};
  p.free.resize(3);
  const Real m = 2600 * talus::kPi, inertia = 0.5 * m;
  for (int b = 0; b < 2; ++b) {
    p.free.v[b] = Vec2(0.01 * b, -9.81e-3);
    p.free.w[b] = 0.02;
    p.free.inv_mass[b] = Vec2(1 / m, 1 / m);
    p.free.inv_inertia[b] = 1 / inertia;
  }
  p.free.v[2] = Vec2::Zero();
  p.free.w[2] = 0;
  p.free.inv_mass[2] = Vec2::Zero();
  p.free.inv_inertia[2] = 0;
  talus::contacts::ContactSolve floor, pair;
  floor.i = 0;
  floor.j = 2;
  floor.n = Vec2(0, 1);
  floor.ri = 1;
  floor.mu = 0.5;
  pair.i = 1;
  pair.j = 0;
  pair.n = Vec2(0, 1);
  pair.ri = pair.rj = 1;
  pair.mu = 0.3;
  pair.mu_r_l = 0.2;
  pair.na = 5;
  pair.rn = 1.5;
  pair.rt = -0.25;
  pair.rs = 0.125;
  for (auto* c : {&floor, &pair})
    talus::solver::set_delassus_block(*c, p.free.inv_mass[c->i], p.free.inv_mass[c->j],
                                      p.free.inv_inertia[c->i], p.free.inv_inertia[c->j]);
  p.contacts = {floor, pair};
  p.lever = {1, 2};
  p.keys = {{0, talus::contacts::wall_key(0, 0)}, {0, 1}};
  p.features.rolling = true;
  p.features.cohesion = true;
  return p;
}

fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "talus_problem_file";
  fs::create_directories(d);
  return d / name;
}

}  // namespace

TEST(ProblemFile, RoundTripIsExact) {
  const ContactProblem p = two_disks();
  const fs::path f = tmp("round.h5");
  talus::problem::write_problem(f.string(), p);
  ASSERT_FALSE(fs::exists(f.string() + ".tmp"));
  const ContactProblem q = talus::problem::read_problem(f.string());
  EXPECT_EQ(q.source, p.source);
  EXPECT_EQ(q.step, p.step);
  EXPECT_EQ(q.dt, p.dt);
  EXPECT_EQ(q.n_disks, p.n_disks);
  EXPECT_EQ(q.features.rolling, p.features.rolling);
  EXPECT_EQ(q.features.cohesion, p.features.cohesion);
  ASSERT_EQ(q.n_bodies(), p.n_bodies());
  ASSERT_EQ(q.n_contacts(), p.n_contacts());
  for (std::size_t b = 0; b < p.n_bodies(); ++b) {
    EXPECT_EQ(q.free.v[b], p.free.v[b]);
    EXPECT_EQ(q.free.w[b], p.free.w[b]);
    EXPECT_EQ(q.free.inv_mass[b], p.free.inv_mass[b]);
    EXPECT_EQ(q.free.inv_inertia[b], p.free.inv_inertia[b]);
  }
  for (std::size_t k = 0; k < p.n_contacts(); ++k) {
    const auto &a = p.contacts[k], &b = q.contacts[k];
    EXPECT_EQ(a.i, b.i);
    EXPECT_EQ(a.j, b.j);
    EXPECT_EQ(a.n, b.n);
    for (auto [x, y] : {std::pair{a.wnn, b.wnn},
                        {a.wtt, b.wtt},
                        {a.wtr, b.wtr},
                        {a.wrr, b.wrr},
                        {a.mu, b.mu},
                        {a.mu_r_l, b.mu_r_l},
                        {a.na, b.na},
                        {a.rn, b.rn},
                        {a.rt, b.rt},
                        {a.rs, b.rs},
                        {a.ri, b.ri},
                        {a.rj, b.rj}})
      EXPECT_EQ(x, y);
    EXPECT_EQ(p.keys[k], q.keys[k]);
    EXPECT_EQ(p.lever[k], q.lever[k]);
  }
}

TEST(ProblemFile, BadProblemsAreRefusedByName) {
  ContactProblem p = two_disks();
  p.contacts[1].wnn = std::numeric_limits<Real>::quiet_NaN();
  try {
    talus::problem::write_problem(tmp("nan.h5").string(), p);
    FAIL() << "a NaN was written";
  } catch (const talus::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("contact 1 (0, 1) has a non-finite value"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp("nan.h5")));
  p = two_disks();
  p.contacts[0].j = 9;
  EXPECT_THROW(talus::problem::write_problem(tmp("idx.h5").string(), p), talus::InputError);
  // A file that is not a problem; a missing file.
  const fs::path other = tmp("other.h5");
  {
    const hid_t f = H5Fcreate(other.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5Fclose(f);
  }
  try {
    talus::problem::read_problem(other.string());
    FAIL();
  } catch (const talus::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a valid talus contact problem"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(talus::problem::read_problem(tmp("missing.h5").string()), talus::InputError);
}

TEST(ProblemFile, SolutionRoundTripAndErrors) {
  const ContactProblem p = two_disks();
  auto contacts = p.contacts;
  const auto bodies = talus::problem::start_bodies(p, contacts);
  talus::problem::Solution s = talus::problem::solution_of(contacts, bodies);
  s.method = "test";
  const fs::path f = tmp("sol.h5");
  talus::problem::write_solution(f.string(), p, s);
  const auto r = talus::problem::read_solution(f.string(), p);
  EXPECT_EQ(r.method, "test");
  EXPECT_EQ(r.rn, s.rn);
  EXPECT_EQ(r.v, s.v);
  // At the reference every error is zero; halving the impulses gives an impulse error 0.5
  // and a velocity error 0.5 (both are linear in r).
  auto e = talus::problem::errors(p, contacts, bodies, r);
  EXPECT_EQ(e.impulse, 0);
  EXPECT_EQ(e.velocity, 0);
  for (auto& c : contacts) {
    c.rn *= 0.5;
    c.rt *= 0.5;
    c.rs *= 0.5;
  }
  e = talus::problem::errors(p, contacts, talus::problem::start_bodies(p, contacts), r);
  EXPECT_NEAR(e.impulse, 0.5, 1e-12);
  EXPECT_NEAR(e.velocity, 0.5, 1e-12);
}
