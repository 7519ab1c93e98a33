#include "talus/detection/cell_list.hpp"

#include <algorithm>
#include <cmath>

#include "talus/core/error.hpp"

namespace talus::detection {

namespace {
inline bool disk_pair_close(const bodies::DiskStore& d, Index i, Index j,
                            const geometry::PeriodicBox& box, Real alert, Vec2& branch) {
  branch = box.minimum_image(d.position()[i] - d.position()[j]);
  const Real reach = d.radius()[i] + d.radius()[j] + alert;
  return branch.squaredNorm() < reach * reach;
}
}  // namespace

void CellList::find_pairs(const bodies::DiskStore& disks, Index n, const geometry::PeriodicBox& box,
                          Real alert, std::vector<DiskPair>& out) {
  out.clear();
  tests_ = 0;
  if (n == 0) {
    nx_ = ny_ = 1;
    cell_start_.assign(2, 0);
    cell_items_.clear();
    return;
  }
  const auto& x = disks.position();
  Real r_max = 0, r_sum = 0;
  Vec2 lo = x[0], hi = x[0];
  for (Index k = 0; k < n; ++k) {
    r_max = std::max(r_max, disks.radius()[k]);
    r_sum += disks.radius()[k];
    lo = lo.cwiseMin(x[k]);
    hi = hi.cwiseMax(x[k]);
  }
  periodic_ = box.periodic();
  r_max_ = r_max;
  // Cells matched to the size distribution: a disk a meets disks within
  // reach_a = r_a + r_max + alert, which for the typical disk of a polydisperse set is far
  // less than the 2 r_max + alert a cell wide enough for the largest pair needs. The cells are
  // 0.7 of the mean reach wide and each disk scans the cells its own reach covers (below), so
  // the tests cover about 3.5 reach_a^2 per disk instead of 4.5 (2 r_max + alert)^2: on the
  // shear scene's 1:4 sizes 2.2 times fewer tests (0.5 to 1.0 of the mean reach gave the same
  // instruction count within 3 %: finer cells trade tests for cell ranges).
  const Real r_mean = r_sum / static_cast<Real>(n);
  cell_size_ = 0.7 * (r_mean + r_max + alert);
  // Keep the grid near 4 n cells even for a sparse, spread-out set.
  const Real area = std::max((hi.x() - lo.x()) * (hi.y() - lo.y()), Real(0));
  if (area > 4.0 * n * cell_size_ * cell_size_) cell_size_ = std::sqrt(area / (4.0 * n));
  // The largest reach, with a margin for the rounding of the cell coordinates.
  const Real reach_pad = 1e-9 * (2 * r_max + alert);
  const Real max_reach = 2 * r_max + alert + reach_pad;
  if (periodic_) {
    x0_ = box.x_min();
    nx_ = std::max(1, static_cast<int>(std::floor(box.length() / cell_size_)));
    // A disk scans up to k = floor(max_reach / width) + 1 columns on either side: with fewer
    // than 2 k + 1 columns it would see a column twice (one column: every disk in it).
    const int k = static_cast<int>(std::floor(max_reach / (box.length() / nx_))) + 1;
    if (nx_ < 2 * k + 1) nx_ = 1;
  } else {
    x0_ = lo.x();
    nx_ = static_cast<int>(std::floor((hi.x() - lo.x()) / cell_size_)) + 1;
  }
  y0_ = lo.y();
  ny_ = static_cast<int>(std::floor((hi.y() - lo.y()) / cell_size_)) + 1;
  const Real col_width = periodic_ ? box.length() / nx_ : cell_size_;
  // Reciprocals for the cell coordinates of the scans below (the rounding of a coordinate near
  // a cell's edge is covered by reach_pad; the pairs found do not depend on the cells).
  const Real inv_col = 1 / col_width, inv_row = 1 / cell_size_;

  // Counting sort of the disks into cells (deterministic order: by index within a cell).
  const std::size_t n_cells = static_cast<std::size_t>(nx_) * ny_;
  cell_start_.assign(n_cells + 1, 0);
  cell_of_.resize(static_cast<std::size_t>(n));
  for (Index k = 0; k < n; ++k) {
    int cx = static_cast<int>(std::floor((x[k].x() - x0_) / col_width));
    int cy = static_cast<int>(std::floor((x[k].y() - y0_) / cell_size_));
    cx = std::clamp(cx, 0, nx_ - 1);
    cy = std::clamp(cy, 0, ny_ - 1);
    cell_of_[k] = cy * nx_ + cx;
    ++cell_start_[cell_of_[k] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(n);
  {
    pair_fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (Index k = 0; k < n; ++k) cell_items_[pair_fill_[cell_of_[k]]++] = k;
  }

  // The disks' centres and radii in cell order, so that the pair tests read contiguous
  // memory (the tests are most of the detection's cost).
  cell_x_.resize(n);
  cell_y_.resize(n);
  cell_r_.resize(n);
  for (Index a = 0; a < n; ++a) {
    const Index k = cell_items_[a];
    cell_x_[a] = x[k].x();
    cell_y_[a] = x[k].y();
    cell_r_[a] = disks.radius()[k];
  }
  const Real length = box.length();
  const Real* __restrict cxs = cell_x_.data();
  const Real* __restrict cys = cell_y_.data();
  const Real* __restrict crs = cell_r_.data();
  const Index* __restrict start = cell_start_.data();
  // One candidate (cell positions a, b).
  auto test = [&](Index a, Index b) {
    Real dx, dy;
    if (pair_within(cxs[a], cys[a], crs[a], cxs[b], cys[b], crs[b], alert, periodic_, length, dx,
                    dy)) {
      const Index i = cell_items_[a], j = cell_items_[b];
      const Vec2 branch(dx, dy);
      out.push_back(i < j ? DiskPair{i, j, branch} : DiskPair{j, i, -branch});
    }
  };
  // Disk a against the disks of cells [c0, c1] of row `row` (c0 <= c1, columns wrapped in a
  // periodic box), each a contiguous run of cell order.
  auto scan = [&](Index a, int row, int c0, int c1) {
    const int base = row * nx_;
    auto run = [&](int from, int to) {
      const Index b0 = start[base + from], b1 = start[base + to + 1];
      tests_ += static_cast<std::int64_t>(b1 - b0);
      for (Index b = b0; b < b1; ++b) test(a, b);
    };
    if (c0 < 0) {
      run(c0 + nx_, nx_ - 1);
      run(0, c1);
    } else if (c1 >= nx_) {
      run(c0, nx_ - 1);
      run(0, c1 - nx_);
    } else {
      run(c0, c1);
    }
  };

  // Each pair once: disk a takes the disks after it in its own cell, the cells to its right in
  // its row (cyclically in a periodic box) and the cells of the rows above, as far as its reach
  // r_a + r_max + alert covers (a partner is nearer than r_a + r_b + alert). A pair in two rows
  // is seen from the lower disk only; one in two cells of a row, from the disk the other is to
  // the right of (nx_ >= 2 k + 1 columns: never from both sides).
  for (int c = 0; c < static_cast<int>(n_cells); ++c) {
    const int cy = c / nx_, cx = c - cy * nx_;
    for (Index a = start[c]; a < start[c + 1]; ++a) {
      tests_ += static_cast<std::int64_t>(start[c + 1] - a - 1);
      for (Index b = a + 1; b < start[c + 1]; ++b) test(a, b);
      const Real reach = crs[a] + r_max + alert + reach_pad;
      const int row_hi =
          std::min(ny_ - 1, static_cast<int>(std::floor((cys[a] + reach - y0_) * inv_row)));
      int c_lo = 0, c_hi = 0;
      if (nx_ > 1) {
        c_lo = static_cast<int>(std::floor((cxs[a] - reach - x0_) * inv_col));
        c_hi = static_cast<int>(std::floor((cxs[a] + reach - x0_) * inv_col));
        if (periodic_) {
          // Never past a column's other image (nx_ >= 2 k + 1 above).
          c_lo = std::max(c_lo, cx - (nx_ - 1) / 2);
          c_hi = std::min(c_hi, cx + (nx_ - 1) / 2);
        } else {
          c_lo = std::max(c_lo, 0);
          c_hi = std::min(c_hi, nx_ - 1);
        }
        c_lo = std::min(c_lo, cx);
        c_hi = std::max(c_hi, cx);
        if (c_hi > cx) scan(a, cy, cx + 1, c_hi);
      }
      for (int row = cy + 1; row <= row_hi; ++row) scan(a, row, c_lo, c_hi);
    }
  }
  sort_pairs(n, out);
}

void CellList::sort_pairs(Index n, std::vector<DiskPair>& pairs) {
  // By (i, j): a counting sort by i, then each i's few pairs by j (pairs are unique, so the
  // order is the one std::sort gives, in linear time).
  pair_start_.assign(static_cast<std::size_t>(n) + 1, 0);
  for (const DiskPair& p : pairs) ++pair_start_[p.i + 1];
  for (Index k = 0; k < n; ++k) pair_start_[k + 1] += pair_start_[k];
  pair_fill_.assign(pair_start_.begin(), pair_start_.end() - 1);
  pair_buffer_.resize(pairs.size());
  for (const DiskPair& p : pairs) pair_buffer_[pair_fill_[p.i]++] = p;
  for (Index k = 0; k < n; ++k) {
    DiskPair* first = pair_buffer_.data() + pair_start_[k];
    DiskPair* last = pair_buffer_.data() + pair_start_[k + 1];
    for (DiskPair* p = first + 1; p < last; ++p) {  // insertion sort: a handful per disk
      const DiskPair v = *p;
      DiskPair* q = p;
      for (; q > first && (q - 1)->j > v.j; --q) *q = *(q - 1);
      *q = v;
    }
  }
  pairs.swap(pair_buffer_);
}

void CellList::find_pairs_brute(const bodies::DiskStore& disks, Index n,
                                const geometry::PeriodicBox& box, Real alert,
                                std::vector<DiskPair>& out) {
  out.clear();
  Vec2 branch;
  for (Index i = 0; i < n; ++i)
    for (Index j = i + 1; j < n; ++j)
      if (disk_pair_close(disks, i, j, box, alert, branch)) out.push_back({i, j, branch});
}

void CellList::cells_of(const Vec2& lo, const Vec2& hi, int& cx0, int& cx1, int& cy0,
                        int& cy1) const {
  cy0 = std::max(0, static_cast<int>(std::floor((lo.y() - y0_) / cell_size_)));
  cy1 = std::min(ny_ - 1, static_cast<int>(std::floor((hi.y() - y0_) / cell_size_)));
  if (periodic_) {
    cx0 = 0;
    cx1 = nx_ - 1;
  } else {
    cx0 = std::max(0, static_cast<int>(std::floor((lo.x() - x0_) / cell_size_)));
    cx1 = std::min(nx_ - 1, static_cast<int>(std::floor((hi.x() - x0_) / cell_size_)));
  }
}

void CellList::find_wall_pairs(const bodies::DiskStore& disks, Index n,
                               const std::vector<bodies::Wall>& walls,
                               const geometry::PeriodicBox& box, Real alert,
                               std::vector<WallPair>& out, Real slack) const {
  out.clear();
  const auto& x = disks.position();
  const auto& r = disks.radius();
  for (Index w = 0; w < static_cast<Index>(walls.size()); ++w) {
    const bodies::Wall& wall = walls[w];
    if (wall.shape() == bodies::Wall::Shape::line) {
      const Vec2 p = wall.line_point();
      const Vec2 nrm = wall.line_normal();
      for (Index k = 0; k < n; ++k) {
        const Real dist = (x[k] - p).dot(nrm);
        // Disks past the line by more than their radius are not in contact (lost).
        if (dist - r[k] < alert && dist > 0) out.push_back({k, w, 0, x[k] - dist * nrm, nrm, dist});
      }
      continue;
    }
    const int pieces = wall.n_segments();
    for (int s = 0; s < pieces; ++s) {
      const bodies::Segment seg = wall.segment(s);
      const Vec2 reach = Vec2::Constant(r_max_ + alert + slack);
      const Vec2 lo = seg.a.cwiseMin(seg.b) - reach, hi = seg.a.cwiseMax(seg.b) + reach;
      int cx0, cx1, cy0, cy1;
      cells_of(lo, hi, cx0, cx1, cy0, cy1);
      for (int cy = cy0; cy <= cy1; ++cy) {
        for (int cx = cx0; cx <= cx1; ++cx) {
          const int c = cy * nx_ + cx;
          for (Index a = cell_start_[c]; a < cell_start_[c + 1]; ++a) {
            const Index k = cell_items_[a];
            Real t;
            const Vec2 q = bodies::closest_point(wall, s, x[k], box, t);
            // An interior vertex of a polyline belongs to the piece that starts there.
            if (t >= 1.0 && s + 1 < pieces) continue;
            const Vec2 d = x[k] - q;
            const Real dist = d.norm();
            if (dist - r[k] < alert && dist > 0) out.push_back({k, w, s, q, d / dist, dist});
          }
        }
      }
    }
  }
  std::sort(out.begin(), out.end(), [](const WallPair& p, const WallPair& q) {
    return p.disk < q.disk ||
           (p.disk == q.disk && (p.wall < q.wall || (p.wall == q.wall && p.piece < q.piece)));
  });
}

}  // namespace talus::detection
