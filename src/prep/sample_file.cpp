#include "talus/prep/sample_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <utility>

#include "talus/core/error.hpp"
#include "talus/h5/hdf5_file.hpp"

namespace talus::prep {

namespace {

using h5::Id;
using h5::Reader;
using h5::Writer;

constexpr const char* kFormat = "talus prepared sample";
constexpr std::int64_t kFormatVersion = 1;

}  // namespace

void write_sample(const std::string& path, const PreparedSample& s) {
  TALUS_REQUIRE(s.position.size() == s.radius.size(), "write_sample: positions and radii differ");
  h5::write_file_atomically(path, [&](const Writer& w) {
    const hid_t root = w.file;
    w.format(kFormat, kFormatVersion);
    w.attr_str(root, "talus_version", s.talus_version);
    w.attr_str(root, "preparation", s.preparation);
    w.attr_str(root, "material", s.material);
    w.attr_f64(root, "density", s.density);
    w.attr_f64(root, "x_left", s.x_left);
    w.attr_f64(root, "x_right", s.x_right);
    w.attr_f64(root, "y_floor", s.y_floor);
    w.attr_f64(root, "y_top", s.y_top);
    w.attr_i64(root, "periodic", s.periodic ? 1 : 0);
    w.attr_f64(root, "packing_fraction", s.packing_fraction);
    w.attr_f64(root, "coordination", s.coordination);
    w.attr_f64(root, "coordination_nonrattler", s.coordination_nonrattler);
    w.attr_i64(root, "relaxation_steps", s.relaxation_steps);
    w.attr_f64(root, "relaxation_time", s.relaxation_time);
    w.attr_f64(root, "deposition_seconds", s.deposition_seconds);
    w.attr_i64(root, "n_disks", static_cast<std::int64_t>(s.radius.size()));
    const hsize_t n = s.radius.size();
    std::vector<double> xy(2 * n);
    for (hsize_t k = 0; k < n; ++k) {
      xy[2 * k] = s.position[k].x();
      xy[2 * k + 1] = s.position[k].y();
    }
    w.dataset("position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n, 2}, xy.data(), "m");
    w.dataset("radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n}, s.radius.data(), "m");
    w.dataset("membrane_left", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.membrane_left.size()},
              s.membrane_left.data(), nullptr);
    w.dataset("membrane_right", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.membrane_right.size()},
              s.membrane_right.data(), nullptr);
    w.dataset("loose_left", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.loose_left.size()},
              s.loose_left.data(), nullptr);
    w.dataset("loose_right", H5T_STD_I64LE, H5T_NATIVE_INT64, {s.loose_right.size()},
              s.loose_right.data(), nullptr);
  });
}

PreparedSample read_sample(const std::string& path) {
  Id file(h5::open_for_reading(path, "prepared sample",
                               ": make it first with `talus prepare <scene>` (the scene's "
                               "[sample] section says how)"),
          H5Fclose);
  Reader r{file.get(), path, kFormat};
  r.check_format(kFormat, kFormatVersion);
  PreparedSample s;
  s.talus_version = r.attr_str("talus_version");
  s.preparation = r.attr_str("preparation");
  s.material = r.attr_str("material");
  s.density = r.attr_f64("density");
  s.x_left = r.attr_f64("x_left");
  s.x_right = r.attr_f64("x_right");
  s.y_floor = r.attr_f64("y_floor");
  s.y_top = r.attr_f64("y_top");
  s.periodic = r.attr_i64("periodic") != 0;
  s.packing_fraction = r.attr_f64("packing_fraction");
  s.coordination = r.attr_f64("coordination");
  s.coordination_nonrattler = r.attr_f64("coordination_nonrattler");
  s.relaxation_steps = r.attr_i64("relaxation_steps");
  s.relaxation_time = r.attr_f64("relaxation_time");
  s.deposition_seconds = r.attr_f64("deposition_seconds");
  const auto xy = r.read<double>("position", H5T_NATIVE_DOUBLE, 2);
  s.radius = r.read<double>("radius", H5T_NATIVE_DOUBLE, 1);
  if (xy.size() != 2 * s.radius.size()) r.bad("position and radius have different lengths");
  s.position.resize(s.radius.size());
  for (std::size_t k = 0; k < s.radius.size(); ++k) {
    s.position[k] = Vec2(xy[2 * k], xy[2 * k + 1]);
    if (!s.position[k].allFinite() || !(s.radius[k] > 0))
      r.bad("disk " + std::to_string(k) + " has a non-finite position or a radius <= 0");
  }
  // Coincident disks have no contact normal: refuse them here, naming both, instead of a
  // solver failure ("W_nn = 0") later. A sweep over the centres sorted by x.
  {
    std::vector<std::size_t> order(s.radius.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return s.position[a].x() < s.position[b].x() ||
             (s.position[a].x() == s.position[b].x() && a < b);
    });
    double r_max = 0;
    for (double v : s.radius) r_max = std::max(r_max, v);
    const double reach = 2e-9 * r_max;  // the largest tolerance of a pair
    for (std::size_t a = 0; a < order.size(); ++a)
      for (std::size_t b = a + 1; b < order.size(); ++b) {
        const std::size_t i = order[a], j = order[b];
        if (s.position[j].x() - s.position[i].x() > reach) break;
        if ((s.position[j] - s.position[i]).norm() <= 1e-9 * (s.radius[i] + s.radius[j])) {
          char at[64];
          std::snprintf(at, sizeof at, "(%.17g, %.17g)", s.position[i].x(), s.position[i].y());
          r.bad("disks " + std::to_string(std::min(i, j)) + " and " +
                std::to_string(std::max(i, j)) + " have the same centre " + at +
                " (coincident disks); prepare the sample again");
        }
      }
  }
  s.membrane_left = r.read<std::int64_t>("membrane_left", H5T_NATIVE_INT64, 1);
  s.membrane_right = r.read<std::int64_t>("membrane_right", H5T_NATIVE_INT64, 1);
  s.loose_left = r.read<std::int64_t>("loose_left", H5T_NATIVE_INT64, 1);
  s.loose_right = r.read<std::int64_t>("loose_right", H5T_NATIVE_INT64, 1);
  const auto n = static_cast<std::int64_t>(s.radius.size());
  if (!s.periodic && (s.membrane_left.size() < 2 || s.membrane_right.size() < 2))
    r.bad("a membrane chain has fewer than 2 disks");
  std::vector<char> used(s.radius.size(), 0);
  for (const auto* chain : {&s.membrane_left, &s.membrane_right, &s.loose_left, &s.loose_right})
    for (std::int64_t g : *chain) {
      if (g < 0 || g >= n) r.bad("membrane disk id " + std::to_string(g) + " out of range");
      if (used[static_cast<std::size_t>(g)]++)
        r.bad("disk " + std::to_string(g) + " is listed twice in the membranes");
    }
  for (const auto* chain : {&s.membrane_left, &s.membrane_right})
    for (std::int64_t g : *chain)
      if (g < 0 || g >= n) r.bad("membrane disk id " + std::to_string(g) + " out of range");
  if (r.attr_i64("n_disks") != n) r.bad("attribute n_disks differs from the number of disks");
  return s;
}

}  // namespace talus::prep
