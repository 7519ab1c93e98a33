// Weighted recursive coordinate bisection without gathering the points.
//
// The points never move: at each level, every rank sorts its points into the groups of the
// level (the box each point lies in), and one reduction over comm carries small per-group
// arrays for all the groups at once (bounding boxes and weight sums below trial cuts). Ranks
// hold arbitrary points (not only those of their own group), so sub-communicators of the
// group's ranks could not see the group's weight without first migrating the points; reducing
// per-group arrays over the whole communicator needs the same number of messages per level.
//
// Cut search: a multisection search on the coordinate. The bracket (a, b] holds the crossing
// (weight of the points at or below a < target <= weight at or below b); kTrials trial cuts
// split it into kSlots slots, one reduction gives each slot's weight, count and coordinate
// extent, and the bracket shrinks to the extent of the points of the slot holding the
// crossing. It ends when that slot holds a single coordinate value x: the best cut is then
// just below or just above x. Weights are summed as 64-bit integers (fixed point, power-of-two
// scale), so every sum is exact and every rank takes the same decisions.
#include "talus/domain/partition.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "talus/core/error.hpp"

namespace talus::domain {

bool Box::contains(const Vec2& x) const {
  return lo.x() <= x.x() && x.x() < hi.x() && lo.y() <= x.y() && x.y() < hi.y();
}

int Partition::owner_of(const Vec2& x) const {
  for (std::size_t r = 0; r < boxes.size(); ++r)
    if (boxes[r].contains(x)) return static_cast<int>(r);
  return -1;
}

namespace {

using Int = std::int64_t;
__extension__ typedef __int128 Wide;  // exact products of 62-bit sums and rank counts

constexpr Real kInf = std::numeric_limits<Real>::infinity();
constexpr int kTrials = 15;          // trial cuts per bracket and round
constexpr int kSlots = kTrials + 1;  // slots between the trial cuts

Real below(Real x) {
  return std::nextafter(x, -kInf);
}
Real above(Real x) {
  return std::nextafter(x, kInf);
}

/// A group of ranks still to be split, and what the level learns about its points.
struct Group {
  int r0 = 0, p = 1;  // ranks [r0, r0 + p)
  Box region;
  Int n = 0, q = 0;                     // number of points, sum of their fixed-point weights
  Real lo[2] = {0, 0}, hi[2] = {0, 0};  // bounding box of the points
  bool by_count() const { return q == 0; }
  Int total() const { return by_count() ? n : q; }
  int p_lo() const { return p / 2; }
  int p_hi() const { return p - p / 2; }
};

/// A cut along an axis: side 0 is "at x" (points at x go up), side 1 "just above x" (points
/// at x go down). Ordered like the sets of points they put on the lower side.
struct Cut {
  Real x = 0;
  int side = 0;
  friend bool operator<(const Cut& a, const Cut& b) {
    return a.x < b.x || (a.x == b.x && a.side < b.side);
  }
};

/// Smallest coordinate x of the group's points with F(x) >= target, where F(x) is the weight
/// (or the count) of the points at or below x.
struct Search {
  int group = 0, axis = 0;
  bool by_count = false;
  Int target = 1;
  // bracket (a, b]: F(a) = fa < target <= F(b) = fb; ca, cb the counts
  Real a = 0, b = 0;
  Int fa = 0, fb = 0, ca = 0, cb = 0;
  bool done = false;
  std::vector<Real> trials;
  // result: the coordinate and the weight / count strictly below it and at or below it
  Real x = 0;
  Int f_below = 0, f_incl = 0, c_below = 0, c_incl = 0;
};

/// The rank's points as the search sees them.
struct Local {
  std::vector<Real> coord[2];
  std::vector<Int> q;
  std::vector<int> node;  // index of the group holding the point
};

void allreduce(std::vector<Int>& v, MPI_Op op, MPI_Comm comm) {
  if (!v.empty())
    MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_INT64_T, op, comm);
}
void allreduce(std::vector<Real>& v, MPI_Op op, MPI_Comm comm) {
  if (!v.empty())
    MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, op, comm);
}

/// Runs the searches (all groups of a level at once; a group may have several) to the end.
void run_searches(std::vector<Search>& searches, const std::vector<Group>& groups,
                  const Local& local, MPI_Comm comm) {
  if (searches.empty()) return;
  std::vector<std::vector<int>> of_group(groups.size());
  for (std::size_t s = 0; s < searches.size(); ++s) {
    Search& sr = searches[s];
    const Group& g = groups[static_cast<std::size_t>(sr.group)];
    of_group[static_cast<std::size_t>(sr.group)].push_back(static_cast<int>(s));
    sr.a = below(g.lo[sr.axis]);
    sr.b = g.hi[sr.axis];
    sr.fa = 0;
    sr.ca = 0;
    sr.fb = sr.by_count ? g.n : g.q;
    sr.cb = g.n;
    sr.done = false;
    TALUS_REQUIRE(sr.target >= 1 && sr.target <= sr.fb,
                  "bisection: search target " << sr.target << " outside [1, " << sr.fb << "]");
  }

  std::vector<int> slot_of(searches.size(), -1);
  std::vector<Int> sums;
  std::vector<Real> extents;
  for (;;) {
    int active = 0;
    for (std::size_t s = 0; s < searches.size(); ++s) {
      Search& sr = searches[s];
      slot_of[s] = sr.done ? -1 : active++;
      if (sr.done) continue;
      sr.trials.clear();
      for (int k = 1; k <= kTrials; ++k) {
        const Real m = sr.a + (sr.b - sr.a) * (static_cast<Real>(k) / kSlots);
        if (m > sr.a && m < sr.b && (sr.trials.empty() || m > sr.trials.back()))
          sr.trials.push_back(m);
      }
      if (sr.trials.empty() && above(sr.a) < sr.b) sr.trials.push_back(above(sr.a));
    }
    if (active == 0) break;

    // Per slot: weight and count of the points in it; minimum and -maximum coordinate.
    sums.assign(static_cast<std::size_t>(active) * kSlots * 2, 0);
    extents.assign(static_cast<std::size_t>(active) * kSlots * 2, kInf);
    const std::size_t np = local.q.size();
    for (std::size_t i = 0; i < np; ++i) {
      for (const int s : of_group[static_cast<std::size_t>(local.node[i])]) {
        const int slot0 = slot_of[static_cast<std::size_t>(s)];
        if (slot0 < 0) continue;
        const Search& sr = searches[static_cast<std::size_t>(s)];
        const Real x = local.coord[sr.axis][i];
        if (!(x > sr.a && x <= sr.b)) continue;
        const auto j = std::lower_bound(sr.trials.begin(), sr.trials.end(), x) - sr.trials.begin();
        const std::size_t at =
            (static_cast<std::size_t>(slot0) * kSlots + static_cast<std::size_t>(j)) * 2;
        sums[at] += sr.by_count ? 1 : local.q[i];
        sums[at + 1] += 1;
        extents[at] = std::min(extents[at], x);
        extents[at + 1] = std::min(extents[at + 1], -x);
      }
    }
    allreduce(sums, MPI_SUM, comm);
    allreduce(extents, MPI_MIN, comm);

    for (std::size_t s = 0; s < searches.size(); ++s) {
      Search& sr = searches[s];
      if (sr.done) continue;
      const std::size_t base = static_cast<std::size_t>(slot_of[s]) * kSlots * 2;
      const std::size_t nslots = sr.trials.size() + 1;
      Int f = sr.fa, c = sr.ca;
      std::size_t j = 0;
      for (; j + 1 < nslots; ++j) {
        if (f + sums[base + 2 * j] >= sr.target) break;
        f += sums[base + 2 * j];
        c += sums[base + 2 * j + 1];
      }
      // The last slot ends at b, where F(b) >= target: the loop always stops on a slot.
      sr.fa = f;
      sr.ca = c;
      sr.fb = f + sums[base + 2 * j];
      sr.cb = c + sums[base + 2 * j + 1];
      const Real mn = extents[base + 2 * j], mx = -extents[base + 2 * j + 1];
      TALUS_REQUIRE(mn <= mx, "bisection: empty slot holds the crossing");
      if (mn == mx) {
        sr.done = true;
        sr.x = mn;
        sr.f_below = sr.fa;
        sr.f_incl = sr.fb;
        sr.c_below = sr.ca;
        sr.c_incl = sr.cb;
      } else {
        sr.a = below(mn);
        sr.b = mx;
      }
    }
  }
}

/// What the level decides for a group.
struct Decision {
  int axis = 0;
  Cut cut;
  bool settled = false;  // a feasible cut was found
  Cut best_main;         // weight-best cut on the main axis (the fallback)
};

/// |lower * p - total * p_lo|: the distance (scaled by p) of a lower weight from the target.
Wide miss(Int lower, const Group& g) {
  const Wide d = static_cast<Wide>(lower) * g.p - static_cast<Wide>(g.total()) * g.p_lo();
  return d < 0 ? -d : d;
}

bool counts_ok(Int lower_count, const Group& g) {
  return g.n < g.p || (lower_count >= g.p_lo() && g.n - lower_count >= g.p_hi());
}

Search weight_search(int group, int axis, const Group& g) {
  Search s;
  s.group = group;
  s.axis = axis;
  s.by_count = g.by_count();
  const Wide t = (static_cast<Wide>(g.total()) * g.p_lo() + (g.p - 1)) / g.p;  // ceil
  s.target = std::clamp<Int>(static_cast<Int>(t), 1, g.total());
  return s;
}

/// The weight-best of the two cuts around the crossing, preferring one the counts allow.
Cut best_of(const Search& s, const Group& g, bool* ok) {
  const Cut at{s.x, 0}, up{s.x, 1};
  const Wide m_at = miss(s.f_below, g), m_up = miss(s.f_incl, g);
  const bool ok_at = counts_ok(s.c_below, g), ok_up = counts_ok(s.c_incl, g);
  if (ok_at != ok_up) {
    *ok = true;
    return ok_at ? at : up;
  }
  *ok = ok_at;
  return m_at <= m_up ? at : up;
}

/// Count searches for the feasible range of cuts of a group along an axis: the lowest cut
/// leaving p_lo points below is just above the p_lo-th coordinate; the highest leaving p_hi
/// points above is at the (n - p_hi + 1)-th.
void add_count_searches(std::vector<Search>& out, int group, int axis, const Group& g) {
  Search s;
  s.group = group;
  s.axis = axis;
  s.by_count = true;
  s.target = g.p_lo();
  out.push_back(s);
  s.target = g.n - g.p_hi() + 1;
  out.push_back(s);
}

void validate(const std::vector<Vec2>& points, const std::vector<Real>& weights, MPI_Comm comm) {
  std::string problem;
  if (points.size() != weights.size()) {
    problem = std::to_string(points.size()) + " points but " + std::to_string(weights.size()) +
              " weights";
  } else {
    for (std::size_t i = 0; i < points.size() && problem.empty(); ++i) {
      if (!std::isfinite(points[i].x()) || !std::isfinite(points[i].y()))
        problem = "point " + std::to_string(i) + " is not finite";
      else if (!std::isfinite(weights[i]) || weights[i] < 0)
        problem = "weight " + std::to_string(i) + " (" + std::to_string(weights[i]) +
                  ") is negative or not finite";
    }
  }
  int ok = problem.empty() ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, comm);
  if (!problem.empty()) throw RuntimeError("recursive_bisection: " + problem);
  if (!ok) throw RuntimeError("recursive_bisection: bad input on another rank");
}

}  // namespace

Partition recursive_bisection(const std::vector<Vec2>& points, const std::vector<Real>& weights,
                              MPI_Comm comm) {
  validate(points, weights, comm);
  int nranks = 1;
  MPI_Comm_size(comm, &nranks);

  Partition out;
  out.boxes.resize(static_cast<std::size_t>(nranks));
  Group root;
  root.p = nranks;
  root.region = Box{Vec2(-kInf, -kInf), Vec2(kInf, kInf)};
  if (nranks == 1) {
    out.boxes[0] = root.region;
    return out;
  }

  // Fixed-point weights: q = w 2^e with e such that the sum of all q stays below 2^62.
  Local local;
  const std::size_t np = points.size();
  {
    Int n_all = static_cast<Int>(np);
    Real w_max = 0;
    for (const Real w : weights) w_max = std::max(w_max, w);
    MPI_Allreduce(MPI_IN_PLACE, &n_all, 1, MPI_INT64_T, MPI_SUM, comm);
    MPI_Allreduce(MPI_IN_PLACE, &w_max, 1, MPI_DOUBLE, MPI_MAX, comm);
    Real scale = 0;
    if (w_max > 0 && n_all > 0) {
      const int e = 61 - (std::ilogb(static_cast<Real>(n_all)) + 1) - (std::ilogb(w_max) + 1);
      scale = std::ldexp(1.0, std::min(e, 1000));
    }
    for (int a = 0; a < 2; ++a) local.coord[a].resize(np);
    local.q.resize(np);
    local.node.assign(np, 0);
    for (std::size_t i = 0; i < np; ++i) {
      local.coord[0][i] = points[i].x();
      local.coord[1][i] = points[i].y();
      local.q[i] = static_cast<Int>(std::llround(weights[i] * scale));
    }
  }

  std::vector<Group> groups{root};
  std::vector<int> level{0};  // groups to split at this level (p >= 2)
  std::vector<int> pos;       // group -> index in level, -1 if not in it
  while (!level.empty()) {
    const std::size_t ng = level.size();
    pos.assign(groups.size(), -1);
    for (std::size_t k = 0; k < ng; ++k)
      pos[static_cast<std::size_t>(level[k])] = static_cast<int>(k);

    // 1. Totals and bounding boxes.
    std::vector<Int> totals(2 * ng, 0);
    std::vector<Real> bbox(4 * ng, kInf);
    for (std::size_t i = 0; i < np; ++i) {
      const int k = pos[static_cast<std::size_t>(local.node[i])];
      if (k < 0) continue;
      const auto kk = static_cast<std::size_t>(k);
      totals[2 * kk] += 1;
      totals[2 * kk + 1] += local.q[i];
      for (int a = 0; a < 2; ++a) {
        bbox[4 * kk + static_cast<std::size_t>(a)] =
            std::min(bbox[4 * kk + static_cast<std::size_t>(a)], local.coord[a][i]);
        bbox[4 * kk + 2 + static_cast<std::size_t>(a)] =
            std::min(bbox[4 * kk + 2 + static_cast<std::size_t>(a)], -local.coord[a][i]);
      }
    }
    allreduce(totals, MPI_SUM, comm);
    allreduce(bbox, MPI_MIN, comm);
    for (std::size_t k = 0; k < ng; ++k) {
      Group& g = groups[static_cast<std::size_t>(level[k])];
      g.n = totals[2 * k];
      g.q = totals[2 * k + 1];
      for (int a = 0; a < 2; ++a) {
        g.lo[a] = bbox[4 * k + static_cast<std::size_t>(a)];
        g.hi[a] = -bbox[4 * k + 2 + static_cast<std::size_t>(a)];
      }
    }

    // 2. Weight search along the axis of larger extent.
    std::vector<Decision> dec(ng);
    std::vector<Search> searches;
    for (std::size_t k = 0; k < ng; ++k) {
      const Group& g = groups[static_cast<std::size_t>(level[k])];
      if (g.n == 0) continue;
      dec[k].axis = (g.hi[0] - g.lo[0]) >= (g.hi[1] - g.lo[1]) ? 0 : 1;
      searches.push_back(weight_search(level[k], dec[k].axis, g));
    }
    run_searches(searches, groups, local, comm);
    std::vector<std::size_t> need_counts;  // groups whose weight-best cut leaves a side short
    for (const Search& s : searches) {
      const auto k = static_cast<std::size_t>(pos[static_cast<std::size_t>(s.group)]);
      bool ok = false;
      dec[k].best_main = best_of(s, groups[static_cast<std::size_t>(s.group)], &ok);
      dec[k].cut = dec[k].best_main;
      dec[k].settled = ok;
      if (!ok) need_counts.push_back(k);
    }

    // 3. When the counts forbid the weight-best cut: clamp it to the allowed range of cuts, on
    //    the main axis if it has one, else on the other axis.
    for (int attempt = 0; attempt < 2 && !need_counts.empty(); ++attempt) {
      std::vector<Search> count_searches, other_weight;
      for (const std::size_t k : need_counts) {
        const Group& g = groups[static_cast<std::size_t>(level[k])];
        const int axis = attempt == 0 ? dec[k].axis : 1 - dec[k].axis;
        add_count_searches(count_searches, level[k], axis, g);
        if (attempt == 1) other_weight.push_back(weight_search(level[k], axis, g));
      }
      run_searches(count_searches, groups, local, comm);
      run_searches(other_weight, groups, local, comm);
      std::vector<std::size_t> still;
      for (std::size_t m = 0; m < need_counts.size(); ++m) {
        const std::size_t k = need_counts[m];
        const Group& g = groups[static_cast<std::size_t>(level[k])];
        const Cut lowest{count_searches[2 * m].x, 1}, highest{count_searches[2 * m + 1].x, 0};
        if (highest < lowest) {
          still.push_back(k);
          continue;
        }
        Cut best = dec[k].best_main;
        if (attempt == 1) {
          bool ok = false;
          best = best_of(other_weight[m], g, &ok);
          dec[k].axis = 1 - dec[k].axis;
        }
        dec[k].cut = best < lowest ? lowest : (highest < best ? highest : best);
        dec[k].settled = true;
      }
      need_counts = std::move(still);
    }
    // No cut on either axis gives each side enough points (repeated points): weight-best.
    for (const std::size_t k : need_counts) dec[k].cut = dec[k].best_main;

    // 4. Place each cut midway between the neighbouring coordinates.
    std::vector<Real> near(2 * ng, kInf);  // -(largest coordinate < x), smallest > x
    for (std::size_t i = 0; i < np; ++i) {
      const int k = pos[static_cast<std::size_t>(local.node[i])];
      if (k < 0) continue;
      const auto kk = static_cast<std::size_t>(k);
      const Real x = local.coord[dec[kk].axis][i], c = dec[kk].cut.x;
      if (x < c) near[2 * kk] = std::min(near[2 * kk], -x);
      if (x > c) near[2 * kk + 1] = std::min(near[2 * kk + 1], x);
    }
    allreduce(near, MPI_MIN, comm);

    std::vector<int> next_level, first_child(ng);
    for (std::size_t k = 0; k < ng; ++k) {
      const Group g = groups[static_cast<std::size_t>(level[k])];  // a copy: groups grows
      int axis = dec[k].axis;
      Real c = 0;
      if (g.n == 0) {
        // No points: halve the region (its larger finite side), or cut at a finite side.
        const auto width = [&](int a) { return g.region.hi[a] - g.region.lo[a]; };
        axis = std::isfinite(width(1)) && !(width(1) <= width(0)) ? 1 : 0;
        const Real lo = g.region.lo[axis], hi = g.region.hi[axis];
        c = std::isfinite(lo) && std::isfinite(hi) ? lo + (hi - lo) / 2
            : std::isfinite(lo)                    ? lo
            : std::isfinite(hi)                    ? hi
                                                   : 0;
      } else {
        const Cut cut = dec[k].cut;
        const Real prev = -near[2 * k], next = near[2 * k + 1];
        if (cut.side == 0) {
          c = cut.x;
          if (prev > -kInf) {
            const Real mid = prev + (cut.x - prev) / 2;
            if (mid > prev && mid <= cut.x) c = mid;
          }
        } else {
          c = above(cut.x);
          if (next < kInf) {
            const Real mid = cut.x + (next - cut.x) / 2;
            c = mid > cut.x && mid <= next ? mid : next;
          }
        }
        c = std::clamp(c, g.region.lo[axis], g.region.hi[axis]);
      }

      Group lower, upper;
      lower.r0 = g.r0;
      lower.p = g.p_lo();
      upper.r0 = g.r0 + g.p_lo();
      upper.p = g.p_hi();
      lower.region = upper.region = g.region;
      lower.region.hi[axis] = c;
      upper.region.lo[axis] = c;
      const int id_lower = static_cast<int>(groups.size());
      groups.push_back(lower);
      groups.push_back(upper);
      for (const int id : {id_lower, id_lower + 1}) {
        const Group& child = groups[static_cast<std::size_t>(id)];
        if (child.p == 1)
          out.boxes[static_cast<std::size_t>(child.r0)] = child.region;
        else
          next_level.push_back(id);
      }
      dec[k].cut.x = c;  // from here on: the final cut value
      dec[k].axis = axis;
      first_child[k] = id_lower;
    }

    // 5. Points follow the cut into the child groups.
    for (std::size_t i = 0; i < np; ++i) {
      const int k = pos[static_cast<std::size_t>(local.node[i])];
      if (k < 0) continue;
      const auto kk = static_cast<std::size_t>(k);
      local.node[i] = first_child[kk] + (local.coord[dec[kk].axis][i] < dec[kk].cut.x ? 0 : 1);
    }
    level = std::move(next_level);
  }
  return out;
}

Real imbalance(Real local_weight, MPI_Comm comm) {
  int nranks = 1;
  MPI_Comm_size(comm, &nranks);
  Real total = 0, largest = 0;
  MPI_Allreduce(&local_weight, &total, 1, MPI_DOUBLE, MPI_SUM, comm);
  MPI_Allreduce(&local_weight, &largest, 1, MPI_DOUBLE, MPI_MAX, comm);
  if (!(total > 0)) return 1;
  return largest / (total / nranks);
}

}  // namespace talus::domain
