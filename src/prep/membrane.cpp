#include "talus/prep/membrane.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_map>

#include "talus/core/error.hpp"

namespace talus::prep {

namespace {

/// Neighbour lists of the near-contact graph (gap < gap_fraction * (r_i + r_j)), by a grid.
std::vector<std::vector<Index>> near_contacts(const std::vector<Vec2>& x,
                                              const std::vector<Real>& r, Real gap_fraction) {
  const Index n = static_cast<Index>(x.size());
  std::vector<std::vector<Index>> adj(n);
  if (n == 0) return adj;
  Real r_max = 0, x_lo = x[0].x(), y_lo = x[0].y();
  for (Index k = 0; k < n; ++k) {
    r_max = std::max(r_max, r[k]);
    x_lo = std::min(x_lo, x[k].x());
    y_lo = std::min(y_lo, x[k].y());
  }
  const Real cell = 2 * r_max * (1 + gap_fraction) * 1.0001;
  std::unordered_map<std::int64_t, std::vector<Index>> grid;
  auto key = [&](std::int64_t i, std::int64_t j) { return i * 1000003 + j; };
  auto cell_of = [&](const Vec2& p) {
    return std::pair<std::int64_t, std::int64_t>{
        static_cast<std::int64_t>(std::floor((p.x() - x_lo) / cell)),
        static_cast<std::int64_t>(std::floor((p.y() - y_lo) / cell))};
  };
  for (Index k = 0; k < n; ++k) {
    const auto [i, j] = cell_of(x[k]);
    grid[key(i, j)].push_back(k);
  }
  for (Index a = 0; a < n; ++a) {
    const auto [i, j] = cell_of(x[a]);
    for (std::int64_t di = -1; di <= 1; ++di) {
      for (std::int64_t dj = -1; dj <= 1; ++dj) {
        auto it = grid.find(key(i + di, j + dj));
        if (it == grid.end()) continue;
        for (Index b : it->second) {
          if (b == a) continue;
          const Real gap = (x[a] - x[b]).norm() - r[a] - r[b];
          if (gap < gap_fraction * (r[a] + r[b])) adj[a].push_back(b);
        }
      }
    }
  }
  return adj;
}

}  // namespace

std::vector<Index> boundary_chain(const std::vector<Vec2>& x, const std::vector<Real>& r, Side side,
                                  Real wall_x, Real y_floor, Real y_top, Real gap_fraction) {
  TALUS_REQUIRE(x.size() == r.size(), "boundary_chain: positions and radii differ in size");
  const char* side_name = side == Side::left ? "left" : "right";
  const Index n = static_cast<Index>(x.size());
  auto wall_gap = [&](Index k) {
    return side == Side::left ? x[k].x() - r[k] - wall_x : wall_x - x[k].x() - r[k];
  };
  auto touches_wall = [&](Index k) { return wall_gap(k) < gap_fraction * 2 * r[k]; };
  auto touches_top = [&](Index k) { return y_top - x[k].y() - r[k] < gap_fraction * 2 * r[k]; };

  // Start in the bottom corner: the disk on the floor nearest to the wall (else the lowest
  // disk touching the wall), so that no corner disk is left outside the membrane.
  auto touches_floor = [&](Index k) { return x[k].y() - r[k] - y_floor < gap_fraction * 2 * r[k]; };
  bool any_wall = false;
  for (Index k = 0; k < n; ++k) any_wall = any_wall || touches_wall(k);
  Index start = -1;
  for (Index k = 0; k < n; ++k)
    if (touches_floor(k) && (start < 0 || wall_gap(k) < wall_gap(start))) start = k;
  if (start < 0)
    for (Index k = 0; k < n; ++k)
      if (touches_wall(k) && (start < 0 || x[k].y() < x[start].y())) start = k;
  if (!any_wall || start < 0) {
    std::ostringstream os;
    os << "membrane: no disk touches the " << side_name << " wall (x = " << wall_x
       << "): the sample is not relaxed against it";
    throw RuntimeError(os.str());
  }
  const auto adj = near_contacts(x, r, gap_fraction);
  // Walk the outer face with the wall on the walker's side, upwards. On the left side the
  // wall is on the left: turn clockwise from the way back; on the right, counter-clockwise.
  const Real turn = side == Side::left ? -1.0 : 1.0;
  std::vector<Index> chain{start};
  std::vector<Index> position_in_chain(n, -1);
  position_in_chain[start] = 0;
  Index current = start;
  Vec2 back(0, -1);  // arriving from below
  const std::int64_t max_steps = 4 * static_cast<std::int64_t>(n) + 16;
  // The next disk by the turning rule: the first neighbour met rotating from the way back
  // towards the wall side.
  auto next_of = [&](Index c, const Vec2& way_back) {
    const Real back_angle = std::atan2(way_back.y(), way_back.x());
    Index best = -1;
    Real best_turn = 0;
    for (Index b : adj[c]) {
      const Vec2 d = x[b] - x[c];
      Real a = turn * (std::atan2(d.y(), d.x()) - back_angle);
      a = std::fmod(a, 2 * kPi);
      if (a <= 1e-12) a += 2 * kPi;  // the way back comes last
      if (best < 0 || a < best_turn) {
        best = b;
        best_turn = a;
      }
    }
    return best;
  };
  // Up to the top wall; along it, on to the disks nearer to the wall (the top corner).
  auto finished = [&](Index c, const Vec2& way_back) {
    if (!touches_top(c)) return false;
    const Index nx = adj[c].empty() ? -1 : next_of(c, way_back);
    return nx < 0 || !touches_top(nx) || !(wall_gap(nx) < wall_gap(c)) ||
           position_in_chain[nx] >= 0;
  };
  for (std::int64_t step = 0; !finished(current, back); ++step) {
    if (step > max_steps || adj[current].empty()) {
      std::ostringstream os;
      os << "membrane: the walk along the " << side_name << " boundary from disk " << start
         << " does not reach the top wall (stuck at disk " << current
         << "): the near-contact graph is not connected along that side";
      throw RuntimeError(os.str());
    }
    const Index best = next_of(current, back);
    back = x[current] - x[best];
    current = best;
    if (position_in_chain[current] >= 0) {
      // Back at a disk already in the chain: cut the loop out.
      const Index keep = position_in_chain[current] + 1;
      for (std::size_t k = keep; k < chain.size(); ++k) position_in_chain[chain[k]] = -1;
      chain.resize(keep);
    } else {
      position_in_chain[current] = static_cast<Index>(chain.size());
      chain.push_back(current);
    }
  }
  return chain;
}

std::vector<Index> loose_wall_disks(const std::vector<Vec2>& x, const std::vector<Real>& r,
                                    Side side, Real wall_x, Real gap_fraction,
                                    const std::vector<Index>& chain) {
  std::vector<char> in_chain(x.size(), 0);
  for (Index k : chain) in_chain[static_cast<std::size_t>(k)] = 1;
  std::vector<Index> out;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const Real gap = side == Side::left ? x[k].x() - r[k] - wall_x : wall_x - x[k].x() - r[k];
    if (!in_chain[k] && gap < gap_fraction * 2 * r[k]) out.push_back(static_cast<Index>(k));
  }
  return out;
}

std::vector<Real> covered_heights(const std::vector<Real>& y, Real y_floor, Real y_top) {
  const std::size_t n = y.size();
  std::vector<Real> h(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const Real lo = k == 0 ? y_floor : 0.5 * (y[k - 1] + y[k]);
    const Real hi = k + 1 == n ? y_top : 0.5 * (y[k] + y[k + 1]);
    h[k] = std::max(Real(0), hi - lo);
  }
  return h;
}

std::vector<Real> membrane_forces(const std::vector<Real>& y, Real y_floor, Real y_top, Real p) {
  std::vector<Real> f = covered_heights(y, y_floor, y_top);
  Real sum = 0;
  for (Real h : f) sum += h;
  const Real total = p * (y_top - y_floor);
  for (Real& v : f) v = sum > 0 ? total * v / sum : total / static_cast<Real>(f.size());
  return f;
}

Real mean_width(const std::vector<Vec2>& left, const std::vector<Real>& left_r,
                const std::vector<Vec2>& right, const std::vector<Real>& right_r, Real y_floor,
                Real y_top) {
  TALUS_REQUIRE(!left.empty() && !right.empty(), "mean_width: empty membrane chain");
  std::vector<Vec2> poly;
  poly.reserve(left.size() + right.size() + 4);
  poly.emplace_back(left.front().x() - left_r.front(), y_floor);
  for (std::size_t k = 0; k < left.size(); ++k)
    poly.emplace_back(left[k].x() - left_r[k], left[k].y());
  poly.emplace_back(left.back().x() - left_r.back(), y_top);
  poly.emplace_back(right.back().x() + right_r.back(), y_top);
  for (std::size_t k = right.size(); k-- > 0;)
    poly.emplace_back(right[k].x() + right_r[k], right[k].y());
  poly.emplace_back(right.front().x() + right_r.front(), y_floor);
  Real area2 = 0;
  for (std::size_t k = 0; k < poly.size(); ++k)
    area2 += cross(poly[k], poly[(k + 1) % poly.size()]);
  return std::abs(0.5 * area2) / (y_top - y_floor);
}

std::vector<Vec2> membrane_polygon(const std::vector<Vec2>& left, const std::vector<Vec2>& right,
                                   Real y_floor, Real y_top) {
  TALUS_REQUIRE(!left.empty() && !right.empty(), "membrane_polygon: empty membrane chain");
  std::vector<Vec2> poly;
  poly.reserve(left.size() + right.size() + 4);
  poly.emplace_back(left.front().x(), y_floor);
  poly.insert(poly.end(), left.begin(), left.end());
  poly.emplace_back(left.back().x(), y_top);
  poly.emplace_back(right.back().x(), y_top);
  poly.insert(poly.end(), right.rbegin(), right.rend());
  poly.emplace_back(right.front().x(), y_floor);
  return poly;
}

Real distance_outside(const std::vector<Vec2>& polygon, const Vec2& p) {
  const std::size_t n = polygon.size();
  bool inside = false;
  Real d2 = std::numeric_limits<Real>::infinity();
  for (std::size_t k = 0, j = n - 1; k < n; j = k++) {
    const Vec2& a = polygon[j];
    const Vec2& b = polygon[k];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y()))
      inside = !inside;
    const Vec2 ab = b - a;
    const Real len2 = ab.squaredNorm();
    const Real t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, Real(0), Real(1)) : Real(0);
    d2 = std::min(d2, (p - (a + t * ab)).squaredNorm());
  }
  return inside ? 0 : std::sqrt(d2);
}

}  // namespace talus::prep
