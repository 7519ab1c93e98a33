#include "prepared_file.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

namespace talus::prep::detail {

h5::Id open_prepared(const std::string& path, const char* what, const char* section,
                     const char* format, std::int64_t version) {
  return h5::open_of_format(path, what,
                            std::string(": make it first with `talus prepare <scene>` (the "
                                        "scene's [") +
                                section + "] section says how)",
                            format, version);
}

void write_disks(const h5::Writer& w, const std::vector<Vec2>& position,
                 const std::vector<Real>& radius) {
  const std::size_t n = radius.size();
  std::vector<double> xy(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    xy[2 * k] = position[k].x();
    xy[2 * k + 1] = position[k].y();
  }
  w.f64("position", xy, 2, "m");
  w.f64("radius", radius, 1, "m");
}

void read_disks(const h5::Reader& r, std::vector<Vec2>& position, std::vector<Real>& radius) {
  const auto xy = r.f64("position", 2);
  radius = r.f64("radius", 1);
  const std::size_t n = radius.size();
  if (xy.size() != 2 * n) r.bad("position and radius have different lengths");
  if (r.attr_i64("n_disks") != static_cast<std::int64_t>(n))
    r.bad("attribute n_disks differs from the number of disks");
  position.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    position[k] = Vec2(xy[2 * k], xy[2 * k + 1]);
    if (!position[k].allFinite() || !(radius[k] > 0))
      r.bad("disk " + std::to_string(k) + " has a non-finite position or a radius <= 0");
  }
  // Coincident disks have no contact normal: refuse them here, naming both, instead of a
  // solver failure ("W_nn = 0") later. A sweep over the centres sorted by x.
  std::vector<std::size_t> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return position[a].x() < position[b].x() || (position[a].x() == position[b].x() && a < b);
  });
  double r_max = 0;
  for (double v : radius) r_max = std::max(r_max, v);
  const double reach = 2e-9 * r_max;  // the largest tolerance of a pair
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b) {
      const std::size_t i = order[a], j = order[b];
      if (position[j].x() - position[i].x() > reach) break;
      if ((position[j] - position[i]).norm() <= 1e-9 * (radius[i] + radius[j])) {
        char at[64];
        std::snprintf(at, sizeof at, "(%.17g, %.17g)", position[i].x(), position[i].y());
        r.bad("disks " + std::to_string(std::min(i, j)) + " and " + std::to_string(std::max(i, j)) +
              " have the same centre " + at + " (coincident disks); prepare it again");
      }
    }
}

}  // namespace talus::prep::detail
