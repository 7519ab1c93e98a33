#include "talus/problem/problem_file.hpp"

#include <sstream>

#include "talus/core/build_info.hpp"
#include "talus/h5/hdf5_file.hpp"
#include "talus/solver/delassus.hpp"

namespace talus::problem {

namespace {

constexpr const char* kProblemFormat = "talus contact problem";
constexpr const char* kSolutionFormat = "talus contact solution";
constexpr std::int64_t kVersion = 1;

using h5::Id;
using h5::Reader;
using h5::Writer;

std::vector<double> flat(const std::vector<Vec2>& v) {
  std::vector<double> out(2 * v.size());
  for (std::size_t k = 0; k < v.size(); ++k) {
    out[2 * k] = v[k].x();
    out[2 * k + 1] = v[k].y();
  }
  return out;
}

std::vector<Vec2> pairs(const std::vector<double>& v) {
  std::vector<Vec2> out(v.size() / 2);
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = Vec2(v[2 * k], v[2 * k + 1]);
  return out;
}

/// The attributes every problem and solution file starts with (what check_format reads).
void write_header(const Writer& w, const char* format, const std::string& source) {
  w.format(format, kVersion);
  w.attr_str(w.file, "talus_version", talus::version_string());
  w.attr_str(w.file, "source", source);
}

}  // namespace

void write_problem(const std::string& path, const ContactProblem& p) {
  validate(p, "write_problem(" + path + ")");
  h5::write_file_atomically(path, [&](const Writer& w) {
    const hid_t root = w.file;
    write_header(w, kProblemFormat, p.source);
    w.attr_i64(root, "step", p.step);
    w.attr_f64(root, "dt", p.dt);
    w.attr_i64(root, "n_disks", p.n_disks);
    w.attr_i64(root, "n_bodies", static_cast<std::int64_t>(p.n_bodies()));
    w.attr_i64(root, "n_contacts", static_cast<std::int64_t>(p.n_contacts()));
    w.attr_i64(root, "rolling", p.features.rolling ? 1 : 0);
    w.attr_i64(root, "cohesion", p.features.cohesion ? 1 : 0);
    w.attr_i64(root, "coupled", p.features.coupled ? 1 : 0);
    w.f64("disk_position", flat(p.position), 2, "m");
    w.f64("disk_radius", p.radius, 1, "m");
    w.f64("v_free", flat(p.free.v), 2, "m/s");
    w.f64("w_free", p.free.w, 1, "rad/s");
    w.f64("inv_mass", flat(p.free.inv_mass), 2, "1/(kg/m)");
    w.f64("inv_inertia", p.free.inv_inertia, 1, "1/(kg m^2/m)");
    const std::size_t m = p.n_contacts();
    std::vector<std::int64_t> body(2 * m), key(2 * m);
    std::vector<double> normal(2 * m), arm(2 * m), block(5 * m), shift(3 * m), law(3 * m),
        warm(3 * m);
    for (std::size_t k = 0; k < m; ++k) {
      const auto& c = p.contacts[k];
      body[2 * k] = c.i;
      body[2 * k + 1] = c.j;
      key[2 * k] = p.keys[k].a;
      key[2 * k + 1] = p.keys[k].b;
      normal[2 * k] = c.n.x();
      normal[2 * k + 1] = c.n.y();
      arm[2 * k] = c.ri;
      arm[2 * k + 1] = c.rj;
      const double b[5] = {c.wnn, c.wnt, c.wtt, c.wtr, c.wrr};
      for (int q = 0; q < 5; ++q) block[5 * k + q] = b[q];
      shift[3 * k] = c.shift_n;
      shift[3 * k + 1] = c.shift_t;
      shift[3 * k + 2] = c.shift_r;
      law[3 * k] = c.mu;
      law[3 * k + 1] = c.mu_r_l;
      law[3 * k + 2] = c.na;
      warm[3 * k] = c.rn;
      warm[3 * k + 1] = c.rt;
      warm[3 * k + 2] = c.rs;
    }
    w.i64("contact_bodies", body, 2);
    w.i64("contact_key", key, 2);
    w.f64("contact_normal", normal, 2, "1");
    w.f64("contact_arms", arm, 2, "m");
    w.f64("contact_block", block, 5, "W_nn W_nt W_tt W_tr W_rr (SI)");
    w.f64("contact_shift", shift, 3, "m/s m/s rad/s");
    w.f64("contact_law", law, 3, "mu_s, mu_r*l (m), Na (N s/m)");
    w.f64("contact_lever", p.lever, 1, "m");
    w.f64("warm_start", warm, 3, "N s/m, N s/m, N s");
  });
}

ContactProblem read_problem(const std::string& path) {
  const Id file = h5::open_of_format(path, "contact problem",
                                     " (save one with `talus run SCENE --save-problem STEP`)",
                                     kProblemFormat, kVersion);
  Reader r{file.get(), path, kProblemFormat};
  ContactProblem p;
  p.source = r.attr_str("source");
  p.step = r.attr_i64("step");
  p.dt = r.attr_f64("dt");
  p.n_disks = static_cast<Index>(r.attr_i64("n_disks"));
  p.features.rolling = r.attr_i64("rolling") != 0;
  p.features.cohesion = r.attr_i64("cohesion") != 0;
  p.features.coupled = r.attr_i64("coupled") != 0;
  p.position = pairs(r.f64("disk_position", 2));
  p.radius = r.f64("disk_radius", 1);
  p.free.v = pairs(r.f64("v_free", 2));
  p.free.w = r.f64("w_free", 1);
  p.free.inv_mass = pairs(r.f64("inv_mass", 2));
  p.free.inv_inertia = r.f64("inv_inertia", 1);
  const auto body = r.i64("contact_bodies", 2);
  const auto key = r.i64("contact_key", 2);
  const auto normal = r.f64("contact_normal", 2);
  const auto arm = r.f64("contact_arms", 2);
  const auto block = r.f64("contact_block", 5);
  const auto shift = r.f64("contact_shift", 3);
  const auto law = r.f64("contact_law", 3);
  const auto warm = r.f64("warm_start", 3);
  p.lever = r.f64("contact_lever", 1);
  const std::size_t m = p.lever.size();
  if (body.size() != 2 * m || key.size() != 2 * m || normal.size() != 2 * m ||
      arm.size() != 2 * m || block.size() != 5 * m || shift.size() != 3 * m ||
      law.size() != 3 * m || warm.size() != 3 * m)
    r.bad("the contact datasets have different row counts");
  if (r.attr_i64("n_contacts") != static_cast<std::int64_t>(m))
    r.bad("attribute n_contacts differs from the contact datasets");
  if (r.attr_i64("n_bodies") != static_cast<std::int64_t>(p.free.v.size()))
    r.bad("attribute n_bodies differs from the body datasets");
  p.contacts.resize(m);
  p.keys.resize(m);
  for (std::size_t k = 0; k < m; ++k) {
    auto& c = p.contacts[k];
    c.i = static_cast<Index>(body[2 * k]);
    c.j = static_cast<Index>(body[2 * k + 1]);
    p.keys[k] = {key[2 * k], key[2 * k + 1]};
    c.n = Vec2(normal[2 * k], normal[2 * k + 1]);
    c.ri = arm[2 * k];
    c.rj = arm[2 * k + 1];
    c.wnn = block[5 * k];
    c.wnt = block[5 * k + 1];
    c.wtt = block[5 * k + 2];
    c.wtr = block[5 * k + 3];
    c.wrr = block[5 * k + 4];
    solver::set_inverse_diagonal(c);  // validate() refuses a non-positive diagonal
    c.shift_n = shift[3 * k];
    c.shift_t = shift[3 * k + 1];
    c.shift_r = shift[3 * k + 2];
    c.mu = law[3 * k];
    c.mu_r_l = law[3 * k + 1];
    c.na = law[3 * k + 2];
    c.rn = warm[3 * k];
    c.rt = warm[3 * k + 1];
    c.rs = warm[3 * k + 2];
  }
  validate(p, path);
  return p;
}

void write_solution(const std::string& path, const ContactProblem& p, const Solution& s) {
  TALUS_REQUIRE(s.rn.size() == p.n_contacts() && s.rt.size() == p.n_contacts() &&
                    s.rs.size() == p.n_contacts() && s.v.size() == p.n_bodies() &&
                    s.w.size() == p.n_bodies(),
                "write_solution: the solution does not fit the problem");
  h5::write_file_atomically(path, [&](const Writer& w) {
    const hid_t root = w.file;
    write_header(w, kSolutionFormat, p.source);
    w.attr_str(root, "method", s.method);
    w.attr_f64(root, "residual", s.residual);
    w.attr_i64(root, "iterations", s.iterations);
    w.attr_i64(root, "n_contacts", static_cast<std::int64_t>(p.n_contacts()));
    w.attr_i64(root, "n_bodies", static_cast<std::int64_t>(p.n_bodies()));
    std::vector<double> r(3 * p.n_contacts());
    for (std::size_t k = 0; k < p.n_contacts(); ++k) {
      r[3 * k] = s.rn[k];
      r[3 * k + 1] = s.rt[k];
      r[3 * k + 2] = s.rs[k];
    }
    w.f64("impulse", r, 3, "N s/m, N s/m, N s");
    w.f64("velocity", flat(s.v), 2, "m/s");
    w.f64("spin", s.w, 1, "rad/s");
  });
}

Solution read_solution(const std::string& path, const ContactProblem& p) {
  const Id file = h5::open_of_format(path, "contact solution",
                                     " (make one with `talus solve PROBLEM --save-solution FILE`)",
                                     kSolutionFormat, kVersion);
  Reader r{file.get(), path, kSolutionFormat};
  Solution s;
  s.method = r.attr_str("method");
  s.residual = r.attr_f64("residual");
  s.iterations = r.attr_i64("iterations");
  const auto imp = r.f64("impulse", 3);
  s.v = pairs(r.f64("velocity", 2));
  s.w = r.f64("spin", 1);
  if (imp.size() != 3 * p.n_contacts() || s.v.size() != p.n_bodies() || s.w.size() != p.n_bodies())
    r.bad("it does not fit the problem (contact or body counts differ)");
  s.rn.resize(p.n_contacts());
  s.rt.resize(p.n_contacts());
  s.rs.resize(p.n_contacts());
  for (std::size_t k = 0; k < p.n_contacts(); ++k) {
    s.rn[k] = imp[3 * k];
    s.rt[k] = imp[3 * k + 1];
    s.rs[k] = imp[3 * k + 2];
  }
  return s;
}

}  // namespace talus::problem
