// Geometric deposition (see the header for the algorithm and its approximation).
#include "talus/prep/deposition.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <string>

#include "talus/core/error.hpp"

// Bit-identical results on every machine: no fused multiply-adds (GCC contracts a * b + c by
// default in C++ when the target has FMA, e.g. -march=native or aarch64).
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

namespace talus::prep {
namespace {

constexpr Real kEps = 1e-9;  // relative tolerance of contacts, overlaps and ties
constexpr Real kInf = std::numeric_limits<Real>::infinity();

// Support codes of a candidate (disk supports are indices >= 0).
constexpr int kFloor = -1, kLeftWall = -2, kRightWall = -3, kFreeFloor = -4;

/// splitmix64 (Steele, Lea, Flood 2014): the numbers come from the raw 64-bit output only.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1), 53 random bits.
  Real uniform() { return static_cast<Real>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in {0, ..., n - 1}.
  std::size_t below(std::size_t n) {
    return std::min(n - 1, static_cast<std::size_t>(uniform() * static_cast<Real>(n)));
  }

 private:
  std::uint64_t s_;
};

struct Candidate {
  Real y, x;
  int a, b;  // supports (disk index, or kFloor / kLeftWall / kRightWall / kFreeFloor)
};

/// Heap order: `later(p, q)` when p comes after q; a strict total order on (y, x, a, b), so the
/// pop sequence does not depend on the standard library's heap implementation.
bool later(const Candidate& p, const Candidate& q) {
  if (p.y != q.y) return p.y > q.y;
  if (p.x != q.x) return p.x > q.x;
  if (p.a != q.a) return p.a > q.a;
  return p.b > q.b;
}

std::string fmt(Real v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

/// A vertically convex box: its floor and its lid (y mirrored: -y, so that the lid is a floor
/// too), each a chain of corners with x strictly increasing, from the left end to the right.
struct Outline {
  std::vector<Vec2> floor, lid;
};

/// The floor and lid of spec.polygon; InputError naming the corner where the ring is not a
/// vertically convex polygon.
Outline outline_of(std::vector<Vec2> ring) {
  auto bad = [](const std::string& msg) {
    throw InputError(std::vector<Diagnostic>{Diagnostic{"", 0, "deposition.polygon", msg}});
  };
  const std::size_t n = ring.size();
  if (n < 3) bad("the box polygon needs at least three corners, got " + std::to_string(n));
  Real twice = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(ring[k].x()) || !std::isfinite(ring[k].y()))
      bad("corner " + std::to_string(k) + " is not finite");
    const Vec2& a = ring[k];
    const Vec2& b = ring[(k + 1) % n];
    twice += a.x() * b.y() - a.y() * b.x();
  }
  if (!(twice != 0)) bad("the box polygon has zero area");
  if (twice < 0) std::reverse(ring.begin(), ring.end());  // counter-clockwise from here
  std::size_t ll = 0;  // the lowest of the leftmost corners: the floor starts there
  for (std::size_t k = 1; k < n; ++k)
    if (ring[k].x() < ring[ll].x() || (ring[k].x() == ring[ll].x() && ring[k].y() < ring[ll].y()))
      ll = k;
  auto at = [&](std::size_t k) -> const Vec2& { return ring[(ll + k) % n]; };
  auto not_convex = [&](std::size_t k) {
    const Vec2& c = at(k);
    bad("the box polygon is not vertically convex at its corner (" + fmt(c.x()) + ", " +
        fmt(c.y()) + "): the deposition needs every vertical line to cross the box once " +
        "(a floor and a lid that are graphs of x, vertical edges only at the two ends)");
  };
  Outline o;
  std::size_t k = 0;
  o.floor.push_back(at(0));
  while (k + 1 < n && at(k + 1).x() > at(k).x()) o.floor.push_back(at(++k));
  const Real x_max = o.floor.back().x();
  while (k + 1 < n && at(k + 1).x() == x_max && at(k + 1).y() > at(k).y()) ++k;  // right wall
  std::vector<Vec2> lid{at(k)};
  while (k + 1 < n && at(k + 1).x() < at(k).x()) lid.push_back(at(++k));
  const Real x_min = at(0).x();
  if (lid.back().x() != x_min || o.floor.size() < 2) not_convex(k);
  while (k + 1 < n && at(k + 1).x() == x_min && at(k + 1).y() < at(k).y()) ++k;  // left wall
  if (k + 1 != n) not_convex(k + 1);
  for (const Vec2& v : o.floor)
    if (v.x() == x_max && &v != &o.floor.back()) not_convex(k);
  for (auto it = lid.rbegin(); it != lid.rend(); ++it) o.lid.push_back(Vec2(it->x(), -it->y()));
  return o;
}

/// The first corner k of a chain (x increasing) whose segment [k, k + 1] can reach x_lo: the
/// corners and segments within reach of [x_lo, x_hi] are k, k + 1, ... while c[k].x <= x_hi.
std::size_t first_in_reach(const std::vector<Vec2>& c, Real x_lo) {
  const auto it =
      std::lower_bound(c.begin(), c.end(), x_lo, [](const Vec2& v, Real v0) { return v.x() < v0; });
  const auto k = static_cast<std::size_t>(it - c.begin());
  return k > 0 ? k - 1 : 0;
}

/// The lowest centre height of a disk of radius r at abscissa x that stays at least r from
/// the chain (corners with x increasing) and above it: the maximum over the chain's segments
/// (offset by r along their upward normal, where the foot lies on the segment) and corners
/// (circles of radius r) within reach; -inf when none is.
Real chain_height(const std::vector<Vec2>& c, Real x, Real r) {
  Real h = -kInf;
  const std::size_t n = c.size();
  for (std::size_t k = first_in_reach(c, x - r); k < n && c[k].x() <= x + r; ++k) {
    const Real dx = x - c[k].x();
    if (std::abs(dx) <= r) h = std::max(h, c[k].y() + std::sqrt(r * r - dx * dx));
    if (k + 1 < n) {
      const Vec2 d = c[k + 1] - c[k];
      const Real len = d.norm();
      const Vec2 t = d / len, nrm(-t.y(), t.x());
      const Real lambda = (x - c[k].x() - nrm.x() * r) / t.x();
      if (lambda >= 0 && lambda <= len) h = std::max(h, c[k].y() + nrm.y() * r + lambda * t.y());
    }
  }
  return h;
}

Real lowest_floor(const Outline& o) {
  Real y = kInf;
  for (const Vec2& v : o.floor) y = std::min(y, v.y());
  return y;
}

/// `outline`: spec.polygon's, when it has one (outline_of, which refuses a bad polygon).
void validate(const DepositionSpec& s, const std::optional<Outline>& outline) {
  std::vector<Diagnostic> errors;
  auto add = [&](const std::string& key, const std::string& msg) {
    errors.push_back(Diagnostic{"", 0, "deposition." + key, msg});
  };
  Real x_min = s.x_min, x_max = s.x_max;
  if (outline) {
    if (s.periodic) add("polygon", "a box polygon cannot be periodic");
    x_min = outline->floor.front().x();
    x_max = outline->floor.back().x();
  } else if (!std::isfinite(s.x_min) || !std::isfinite(s.x_max) || !(s.x_max > s.x_min))
    add("x_max", "the box needs finite x_min < x_max (got x_min = " + fmt(s.x_min) +
                     " m, x_max = " + fmt(s.x_max) + " m)");
  if (!std::isfinite(s.y_floor)) add("y_floor", "y_floor must be finite, got " + fmt(s.y_floor));
  if (!std::isfinite(s.resolution) || !(s.resolution > 0) || s.resolution > 1)
    add("resolution", "resolution must be in (0, 1], got " + fmt(s.resolution));
  const Real width = x_max - x_min;
  for (std::size_t k = 0; k < s.radii.size(); ++k) {
    const Real r = s.radii[k];
    const std::string key = "radii[" + std::to_string(k) + "]";
    if (!std::isfinite(r) || !(r > 0))
      add(key, "disk " + std::to_string(k) + ": radius " + fmt(r) + " m must be finite and > 0");
    else if (std::isfinite(width) && width > 0 && 2 * r > width)
      add(key, "disk " + std::to_string(k) + ": diameter " + fmt(2 * r) +
                   " m is wider than the box (x_max - x_min = " + fmt(width) + " m)");
    if (errors.size() >= 20) break;  // enough to act on
  }
  if (!errors.empty()) throw InputError(std::move(errors));
}

class Depositor {
 public:
  Depositor(const DepositionSpec& spec, std::optional<Outline> outline)
      : s_(spec),
        poly_(outline.has_value()),
        outline_(poly_ ? std::move(*outline) : Outline{}),
        x0_(poly_ ? outline_.floor.front().x() : spec.x_min),
        x1_(poly_ ? outline_.floor.back().x() : spec.x_max),
        len_(x1_ - x0_),
        yf_(poly_ ? lowest_floor(outline_) : spec.y_floor),
        periodic_(spec.periodic),
        rng_(spec.seed) {
    const auto [lo, hi] = std::minmax_element(spec.radii.begin(), spec.radii.end());
    r_min_ = *lo;
    r_max_ = *hi;
    // Grid of all disks: cells at least 2 r_max, so a query of reach r + r_k spans 3 cells.
    gh_ = 2 * r_max_;
    ncx_ = std::max(1, static_cast<int>(std::floor(len_ / gh_)));
    gw_ = len_ / ncx_;
    // Skyline columns.
    ncol_ = std::max(1, static_cast<int>(std::ceil(len_ / (spec.resolution * r_min_))));
    cw_ = len_ / ncol_;
    col_h_.assign(ncol_, yf_);
    if (poly_)  // the floor's own height at each column's centre
      for (int c = 0; c < ncol_; ++c)
        col_h_[c] = chain_height(outline_.floor, x0_ + (c + 0.5) * cw_, 0);
    col_top_.assign(ncol_, -1);
    floor_columns_ = ncol_;
    col_cov_.assign(ncol_, -kInf);
    // Surface bins, at least 4 r_max wide (the largest centre distance of a useful pair).
    nsb_ = std::max(1, static_cast<int>(std::floor(len_ / (4 * r_max_))));
    if (periodic_ && nsb_ < 3) nsb_ = 1;  // 2 bins would pair each other twice through the wrap
    sbw_ = len_ / nsb_;
    sbins_.resize(nsb_);
    const std::size_t n = spec.radii.size();
    c_.reserve(n);
    rad_.reserve(n);
    count_.reserve(n);
    sbin_.reserve(n);
    spos_.reserve(n);
  }

  DepositionResult run() {
    DepositionResult res;
    res.top = yf_;
    for (std::size_t k = 0; k < s_.radii.size(); ++k) {
      const Real r = s_.radii[k];
      generate(r);
      res.candidates += static_cast<std::int64_t>(heap_.size());
      std::make_heap(heap_.begin(), heap_.end(), later);
      group_.clear();
      const Real tie = kEps * r;
      while (!heap_.empty()) {
        std::pop_heap(heap_.begin(), heap_.end(), later);
        const Candidate cand = heap_.back();
        heap_.pop_back();
        if (!group_.empty() && cand.y > group_.front().y + tie) break;
        ++res.checks;
        if (valid(cand.x, cand.y, r)) group_.push_back(cand);
      }
      if (group_.empty() && poly_ && s_.until_full) break;  // the box is full
      if (group_.empty())
        throw RuntimeError("deposition: no valid position for disk " + std::to_string(k) +
                           " (radius " + fmt(r) + " m)");
      const Candidate& pick = group_.size() > 1 ? group_[rng_.below(group_.size())] : group_[0];
      place(Vec2(pick.x, pick.y), r);
      res.top = std::max(res.top, pick.y + r);
    }
    res.centres = std::move(c_);
    return res;
  }

 private:
  // ---- small helpers ------------------------------------------------------------------------
  Real wrap(Real x) const {
    if (x < x0_) x += len_;
    if (x >= x1_) x -= len_;
    if (x >= x1_ || x < x0_) x = x0_;  // rounding at the seam
    return x;
  }
  /// Minimum-image dx (periodic) or plain dx, for points in [x0, x1).
  Real min_image(Real dx) const {
    if (!periodic_) return dx;
    if (dx > 0.5 * len_) return dx - len_;
    if (dx < -0.5 * len_) return dx + len_;
    return dx;
  }
  /// Calls f(dx) for each image of a disk at horizontal offset dx (min image) within reach.
  template <class F>
  void images(Real dx, Real reach, F&& f) const {
    if (std::abs(dx) < reach) f(dx);
    if (periodic_) {
      const Real other = dx > 0 ? dx - len_ : dx + len_;
      if (std::abs(other) < reach) f(other);
    }
  }
  int grid_col(Real x) const {
    return std::clamp(static_cast<int>(std::floor((x - x0_) / gw_)), 0, ncx_ - 1);
  }
  int grid_row(Real y) const { return static_cast<int>(std::floor((y - yf_) / gh_)); }
  /// Calls f(disk) for every disk in the grid cells covering [x - reach, x + reach] x [ylo, yhi].
  template <class F>
  void for_grid(Real x, Real reach, Real ylo, Real yhi, F&& f) const {
    const int nrows = static_cast<int>(cells_.size()) / ncx_;
    const int r0 = std::max(0, grid_row(ylo)), r1 = std::min(nrows - 1, grid_row(yhi));
    if (r0 > r1) return;
    int i0 = static_cast<int>(std::floor((x - reach - x0_) / gw_));
    int i1 = static_cast<int>(std::floor((x + reach - x0_) / gw_));
    if (!periodic_) {
      i0 = std::max(i0, 0);
      i1 = std::min(i1, ncx_ - 1);
    } else if (i1 - i0 + 1 >= ncx_) {
      i0 = 0;
      i1 = ncx_ - 1;
    }
    for (int row = r0; row <= r1; ++row)
      for (int i = i0; i <= i1; ++i) {
        const int iw = ((i % ncx_) + ncx_) % ncx_;
        for (int k : cells_[static_cast<std::size_t>(row) * ncx_ + iw]) f(k);
      }
  }
  /// Calls f(column, unwrapped column centre) for the columns whose interval meets [lo, hi].
  template <class F>
  void for_columns(Real lo, Real hi, F&& f) const {
    int c0 = static_cast<int>(std::floor((lo - x0_) / cw_));
    int c1 = static_cast<int>(std::floor((hi - x0_) / cw_));
    if (!periodic_) {
      c0 = std::max(c0, 0);
      c1 = std::min(c1, ncol_ - 1);
    }
    for (int c = c0; c <= c1; ++c) {
      const int cwr = periodic_ ? ((c % ncol_) + ncol_) % ncol_ : c;
      f(cwr, x0_ + (c + 0.5) * cw_);
    }
  }

  // ---- candidates ---------------------------------------------------------------------------
  void push(Real x, Real y, Real r, int a, int b) {
    if (poly_) {
      if (!std::isfinite(y) || x < x0_ + r - kEps * r || x > x1_ - r + kEps * r) return;
      if (y < chain_height(outline_.floor, x, r) - kEps * r) return;  // under the floor
      if (-y < chain_height(outline_.lid, x, r) - kEps * r) return;   // above the lid
      heap_.push_back(Candidate{y, x, a, b});
      return;
    }
    if (y < yf_ + r - kEps * r) return;
    if (periodic_) {
      x = wrap(x);
    } else if (x < x0_ + r - kEps * r || x > x1_ - r + kEps * r) {
      return;
    }
    heap_.push_back(Candidate{y, x, a, b});
  }

  void generate(Real r) {
    heap_.clear();
    const Real yr = yf_ + r;
    // A valid floor position leaves the floor visible from above at its abscissa, so in the
    // column that contains it: no floor column left, no floor candidate.
    floor_ = floor_columns_ > 0;
    if (floor_ && poly_) {
      floor_valleys(r);
    } else if (floor_ && !periodic_) {
      push(x0_ + r, yr, r, kLeftWall, kFloor);
      push(x1_ - r, yr, r, kRightWall, kFloor);
    } else if (floor_ && c_.empty()) {
      push(x0_ + rng_.uniform() * len_, yr, r, kFreeFloor, kFloor);
    }
    for (int b = 0; b < nsb_; ++b) {
      const auto& bin = sbins_[b];
      const std::vector<int>* next = nullptr;
      if (b + 1 < nsb_)
        next = &sbins_[b + 1];
      else if (periodic_ && nsb_ >= 3)
        next = &sbins_[0];
      for (std::size_t ia = 0; ia < bin.size(); ++ia) {
        const int i = bin[ia];
        single(i, r);
        for (std::size_t ja = ia + 1; ja < bin.size(); ++ja) pair(i, bin[ja], r, false);
        if (next)
          for (int j : *next) pair(i, j, r, false);
        if (periodic_ && nsb_ == 1) pair(i, i, r, true);  // a disk and its own image
      }
    }
  }

  /// Floor + disk i and wall + disk i.
  void single(int i, Real r) {
    const Vec2& ci = c_[i];
    const Real ri = r + rad_[i];
    if (floor_ && poly_) {
      floor_and_disk(i, r);
    } else if (floor_) {
      const Real yr = yf_ + r, dy = yr - ci.y();
      if (ci.y() > yr + kEps * ri) {  // disk i overhangs the floor: positions grazing its side
        push(ci.x() - ri, yr, r, i, kFloor);
        push(ci.x() + ri, yr, r, i, kFloor);
      } else if (std::abs(dy) < ri) {  // on the floor, touching disk i
        const Real sx = std::sqrt(ri * ri - dy * dy);
        push(ci.x() - sx, yr, r, i, kFloor);
        push(ci.x() + sx, yr, r, i, kFloor);
      }
    }
    if (periodic_) return;
    const Real tol = kEps * ri;
    const Real xl = x0_ + r, dxl = xl - ci.x();
    if (ci.x() >= xl - tol && std::abs(dxl) < ri)
      push(xl, ci.y() + std::sqrt(ri * ri - dxl * dxl), r, i, kLeftWall);
    const Real xr = x1_ - r, dxr = xr - ci.x();
    if (ci.x() <= xr + tol && std::abs(dxr) < ri)
      push(xr, ci.y() + std::sqrt(ri * ri - dxr * dxr), r, i, kRightWall);
  }

  /// Disk i + disk j: the upper intersection of (c_i, r_i + r) and (c_j, r_j + r).
  void pair(int i, int j, Real r, bool self_image) {
    const Vec2& ci = c_[i];
    const Vec2& cj = c_[j];
    const Real ri = r + rad_[i], rj = r + rad_[j], rs = ri + rj;
    const Real dy = cj.y() - ci.y();
    if (std::abs(dy) >= rs) return;
    const Real raw = cj.x() - ci.x();
    auto one = [&](Real dx) {
      const Real d2 = dx * dx + dy * dy;
      if (d2 >= rs * rs || d2 <= (ri - rj) * (ri - rj)) return;
      const Real d = std::sqrt(d2);
      const Real a = (ri * ri - rj * rj + d2) / (2 * d);
      const Real h = std::sqrt(std::max(Real(0), ri * ri - a * a));
      const Real ux = dx / d, uy = dy / d;
      const Real nx = dx >= 0 ? -uy : uy, ny = dx >= 0 ? ux : -ux;  // normal with ny >= 0
      const Real px = ci.x() + a * ux + h * nx, py = ci.y() + a * uy + h * ny;
      const Real tol = kEps * rs;
      if (py < std::max(ci.y(), cj.y()) - tol) return;  // a support above: not reachable
      const Real xlo = std::min(ci.x(), ci.x() + dx), xhi = std::max(ci.x(), ci.x() + dx);
      if (px < xlo - tol || px > xhi + tol) return;  // both supports on one side: no minimum
      push(px, py, r, std::min(i, j), std::max(i, j));
    };
    if (self_image) {
      one(len_);
      return;
    }
    if (!periodic_) {
      if (std::abs(raw) < rs) one(raw);
      return;
    }
    for (Real dx : {raw - len_, raw, raw + len_})
      if (std::abs(dx) < rs) one(dx);
  }

  // ---- a polygon's floor --------------------------------------------------------------------
  /// push() for a position meant to rest on the floor: only when it is on the floor's offset
  /// surface (not above it: a crossing of two offset lines beyond their segments) and at rest
  /// under gravity: the x of its contact points (with the floor's segments and corners it
  /// touches, and with its supports a and b) lie on both sides of its centre (on a horizontal
  /// segment the contact is under the centre: neutral, as on the flat floor).
  void push_on_floor(Real x, Real y, Real r, int a, int b) {
    if (y > chain_height(outline_.floor, x, r) + kEps * r) return;
    Real lo = kInf, hi = -kInf;
    auto contact = [&](Real cx) {
      lo = std::min(lo, cx);
      hi = std::max(hi, cx);
    };
    floor_contacts(x, y, r, contact);
    for (int sup : {a, b}) {
      if (sup >= 0) contact(x + r * (c_[sup].x() - x) / (r + rad_[sup]));
      if (sup == kLeftWall) contact(x0_);
      if (sup == kRightWall) contact(x1_);
    }
    const Real tol = kEps * r;
    if (!(lo <= x + tol && hi >= x - tol)) return;  // rolls off: not a resting position
    push(x, y, r, a, b);
  }

  /// Calls contact(x of the contact point) for each floor segment and corner that the disk
  /// (x, y, r) touches (within the contact tolerance).
  template <class F>
  void floor_contacts(Real x, Real y, Real r, F&& contact) const {
    const std::vector<Vec2>& f = outline_.floor;
    const std::size_t n = f.size();
    const Real tol = kEps * r;
    for (std::size_t k = first_in_reach(f, x - r); k < n && f[k].x() <= x + r; ++k) {
      if (std::abs((Vec2(x, y) - f[k]).norm() - r) <= tol) contact(f[k].x());
      if (k + 1 < n) {
        const Vec2 d = f[k + 1] - f[k];
        const Real len = d.norm();
        const Vec2 t = d / len, nrm(-t.y(), t.x()), w = Vec2(x, y) - f[k];
        const Real along = w.dot(t);
        if (along >= -tol && along <= len + tol && std::abs(w.dot(nrm) - r) <= tol)
          contact(x - r * nrm.x());
      }
    }
  }

  /// Floor candidates of a polygon box: the positions touching two of its floor's segments and
  /// corners (its valleys, and the ends of every offset segment), and touching a wall and the
  /// floor. push() keeps those that no other part of the floor or lid excludes.
  void floor_valleys(Real r) {
    const std::vector<Vec2>& f = outline_.floor;
    const std::size_t n = f.size();
    auto on_floor = [&](Real x, int a) { push_on_floor(x, chain_height(f, x, r), r, a, kFloor); };
    on_floor(x0_ + r, kLeftWall);
    on_floor(x1_ - r, kRightWall);
    for (std::size_t k = 0; k + 1 < n; ++k) {
      const Vec2 t = (f[k + 1] - f[k]).normalized(), nk(-t.y(), t.x());
      const Vec2 p0 = f[k] + r * nk, p1 = f[k + 1] + r * nk;  // the offset segment's ends
      push_on_floor(p0.x(), p0.y(), r, kFloor, kFloor);
      push_on_floor(p1.x(), p1.y(), r, kFloor, kFloor);
      // Its crossings with the offset segments and corner circles of the floor within reach.
      for (std::size_t j = k + 1; j < n && f[j].x() <= f[k + 1].x() + 2 * r; ++j) {
        if (j + 1 < n) {
          const Vec2 u = (f[j + 1] - f[j]).normalized(), nj(-u.y(), u.x());
          const Vec2 q0 = f[j] + r * nj;
          const Real den = t.x() * u.y() - t.y() * u.x();
          if (den != 0) {
            const Vec2 w = q0 - p0;
            const Real lambda = (w.x() * u.y() - w.y() * u.x()) / den;
            const Vec2 x = p0 + lambda * t;
            push_on_floor(x.x(), x.y(), r, kFloor, kFloor);
          }
        }
        if (j > k + 1) line_circle(p0, t, f[j], r, kFloor, kFloor, r);
      }
    }
  }

  /// push_on_floor() for the crossings p + lambda t (|t| = 1, lambda in [lo, hi]) of a line
  /// with the circle (c, rad).
  void line_circle(const Vec2& p, const Vec2& t, const Vec2& c, Real rad, int a, int b, Real r,
                   Real lo = -kInf, Real hi = kInf) {
    const Vec2 d = p - c;
    const Real bq = d.dot(t), cq = d.squaredNorm() - rad * rad, disc = bq * bq - cq;
    if (disc < 0) return;
    const Real sq = std::sqrt(disc);
    for (Real lambda : {-bq - sq, -bq + sq})
      if (lambda >= lo && lambda <= hi) {
        const Vec2 x = p + lambda * t;
        push_on_floor(x.x(), x.y(), r, a, b);
      }
  }

  /// Polygon floor + disk i: touching disk i and one of the floor's offset segments or corner
  /// circles, or, when disk i overhangs the floor, grazing its side.
  void floor_and_disk(int i, Real r) {
    const std::vector<Vec2>& f = outline_.floor;
    const std::size_t n = f.size();
    const Vec2& ci = c_[i];
    const Real ri = r + rad_[i];
    for (Real x : {ci.x() - ri, ci.x() + ri}) {
      const Real y = chain_height(f, x, r);
      // The side of disk i does not support it: at rest only on a horizontal floor.
      if (ci.y() > y + kEps * ri) push_on_floor(x, y, r, kFloor, kFloor);
    }
    for (std::size_t k = first_in_reach(f, ci.x() - ri - r); k < n && f[k].x() <= ci.x() + ri + r;
         ++k) {
      // Corner k: circle (f[k], r) and circle (c_i, ri), the upper crossing(s).
      const Vec2 d = f[k] - ci;
      const Real dist = d.norm();
      if (dist < ri + r && dist > std::abs(ri - r)) {
        const Real a = (ri * ri - r * r + dist * dist) / (2 * dist);
        const Real h = std::sqrt(std::max(Real(0), ri * ri - a * a));
        const Vec2 u = d / dist, nn(-u.y(), u.x());
        for (Real sgn : {-1.0, 1.0}) {
          const Vec2 x = ci + a * u + sgn * h * nn;
          push_on_floor(x.x(), x.y(), r, i, kFloor);
        }
      }
      if (k + 1 < n) {  // segment k, offset by r: only crossings whose foot is on the segment
        const Vec2 seg = f[k + 1] - f[k];
        const Real len = seg.norm();
        const Vec2 t = seg / len, nk(-t.y(), t.x());
        line_circle(f[k] + r * nk, t, ci, ri, i, kFloor, r, -kEps * len, len * (1 + kEps));
      }
    }
  }

  // ---- validity -----------------------------------------------------------------------------
  bool valid(Real x, Real y, Real r) const {
    // Overlap with any placed disk (exact, grid of all disks).
    bool ok = true;
    for_grid(x, r + r_max_, y - r - r_max_, y + r + r_max_, [&](int k) {
      if (!ok) return;
      const Real reach = (r + rad_[k]) * (1 - kEps);
      const Real dy = c_[k].y() - y;
      if (std::abs(dy) >= reach) return;
      images(min_image(c_[k].x() - x), reach, [&](Real dx) {
        if (dx * dx + dy * dy < reach * reach) ok = false;
      });
    });
    if (!ok) return false;
    // Reachability: no disk above the centre whose x-extent meets the fall's strip. The columns
    // give an upper bound of the centre heights of such disks; the exact test is run only when
    // that bound is above y.
    Real bound = -kInf;
    for_columns(x - r, x + r, [&](int c, Real) { bound = std::max(bound, col_cov_[c]); });
    const Real ytol = kEps * r;
    if (bound <= y + ytol) return true;
    for_grid(x, r + r_max_, y, bound + r_max_, [&](int k) {
      if (!ok) return;
      const Real reach = (r + rad_[k]) * (1 - kEps);
      if (c_[k].y() <= y + kEps * (r + rad_[k])) return;
      images(min_image(c_[k].x() - x), reach, [&](Real) { ok = false; });
    });
    return ok;
  }

  // ---- placing a disk -----------------------------------------------------------------------
  void place(const Vec2& p, Real r) {
    const int k = static_cast<int>(c_.size());
    c_.push_back(p);
    rad_.push_back(r);
    count_.push_back(0);
    sbin_.push_back(-1);
    spos_.push_back(-1);
    // Grid.
    const int row = grid_row(p.y());
    const int nrows = static_cast<int>(cells_.size()) / ncx_;
    if (row >= nrows) cells_.resize(static_cast<std::size_t>(row + 1) * ncx_);
    cells_[static_cast<std::size_t>(row) * ncx_ + grid_col(p.x())].push_back(k);
    // Skyline: the new disk tops the columns whose centre it covers (if higher there).
    for_columns(p.x() - r, p.x() + r, [&](int c, Real xc) {
      col_cov_[c] = std::max(col_cov_[c], p.y());
      const Real dx = xc - p.x();
      if (std::abs(dx) >= r) return;
      const Real h = p.y() + std::sqrt(r * r - dx * dx);
      if (!(h > col_h_[c])) return;
      const int old = col_top_[c];
      if (old < 0) --floor_columns_;
      if (old >= 0 && --count_[old] == 0) surface_remove(old);
      col_h_[c] = h;
      col_top_[c] = k;
      if (++count_[k] == 1) surface_add(k);
    });
  }

  void surface_add(int k) {
    const int b = std::clamp(static_cast<int>(std::floor((c_[k].x() - x0_) / sbw_)), 0, nsb_ - 1);
    sbin_[k] = b;
    spos_[k] = static_cast<int>(sbins_[b].size());
    sbins_[b].push_back(k);
  }
  void surface_remove(int k) {
    auto& bin = sbins_[sbin_[k]];
    const int pos = spos_[k];
    bin[pos] = bin.back();
    spos_[bin[pos]] = pos;
    bin.pop_back();
    sbin_[k] = spos_[k] = -1;
  }

  const DepositionSpec& s_;
  bool poly_;        // a polygon box (spec.polygon)
  Outline outline_;  // its floor and (mirrored) lid
  Real x0_, x1_, len_, yf_;
  bool periodic_;
  SplitMix64 rng_;
  Real r_min_ = 0, r_max_ = 0;
  std::vector<Vec2> c_;
  std::vector<Real> rad_;
  // grid of all disks: rows of ncx_ cells, from the floor up
  Real gh_ = 0, gw_ = 0;
  int ncx_ = 1;
  std::vector<std::vector<int>> cells_;
  // skyline columns
  int ncol_ = 1;
  Real cw_ = 0;
  std::vector<Real> col_h_;    // height of the upper envelope at the column centre
  std::vector<int> col_top_;   // disk realising it (-1: the floor)
  std::vector<Real> col_cov_;  // max centre height of the disks whose x-extent meets the column
  std::vector<int> count_;     // per disk: number of columns it tops
  int floor_columns_ = 0;      // columns where the floor is visible
  bool floor_ = true;          // floor candidates for the current disk
  // surface disks, binned in x
  int nsb_ = 1;
  Real sbw_ = 0;
  std::vector<std::vector<int>> sbins_;
  std::vector<int> sbin_, spos_;
  // work buffers
  std::vector<Candidate> heap_, group_;
};

}  // namespace

DepositionResult deposit(const DepositionSpec& spec) {
  std::optional<Outline> outline;
  if (!spec.polygon.empty()) outline = outline_of(spec.polygon);
  validate(spec, outline);
  if (spec.radii.empty()) {
    DepositionResult res;
    res.top = spec.y_floor;
    return res;
  }
  return Depositor(spec, std::move(outline)).run();
}

}  // namespace talus::prep
