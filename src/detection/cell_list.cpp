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
  if (n == 0) {
    nx_ = ny_ = 1;
    cell_start_.assign(2, 0);
    cell_items_.clear();
    return;
  }
  const auto& x = disks.position();
  Real r_max = 0;
  Vec2 lo = x[0], hi = x[0];
  for (Index k = 0; k < n; ++k) {
    r_max = std::max(r_max, disks.radius()[k]);
    lo = lo.cwiseMin(x[k]);
    hi = hi.cwiseMax(x[k]);
  }
  periodic_ = box.periodic();
  r_max_ = r_max;
  cell_size_ = 2 * r_max + alert;
  // Keep the grid near n cells even for a sparse, spread-out set.
  const Real area = std::max((hi.x() - lo.x()) * (hi.y() - lo.y()), Real(0));
  if (area > 4.0 * n * cell_size_ * cell_size_) cell_size_ = std::sqrt(area / (4.0 * n));
  if (periodic_) {
    x0_ = box.x_min();
    nx_ = std::max(1, static_cast<int>(std::floor(box.length() / cell_size_)));
    if (nx_ < 3) nx_ = 1;  // with 1 or 2 columns the half stencil would see a column twice
  } else {
    x0_ = lo.x();
    nx_ = static_cast<int>(std::floor((hi.x() - lo.x()) / cell_size_)) + 1;
  }
  y0_ = lo.y();
  ny_ = static_cast<int>(std::floor((hi.y() - lo.y()) / cell_size_)) + 1;
  const Real col_width = periodic_ ? box.length() / nx_ : cell_size_;

  // Counting sort of the disks into cells (deterministic order: by index within a cell).
  const std::size_t n_cells = static_cast<std::size_t>(nx_) * ny_;
  cell_start_.assign(n_cells + 1, 0);
  std::vector<int> cell_of(n);
  for (Index k = 0; k < n; ++k) {
    int cx = static_cast<int>(std::floor((x[k].x() - x0_) / col_width));
    int cy = static_cast<int>(std::floor((x[k].y() - y0_) / cell_size_));
    cx = std::clamp(cx, 0, nx_ - 1);
    cy = std::clamp(cy, 0, ny_ - 1);
    cell_of[k] = cy * nx_ + cx;
    ++cell_start_[cell_of[k] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(n);
  {
    std::vector<Index> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (Index k = 0; k < n; ++k) cell_items_[fill[cell_of[k]]++] = k;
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
  // One candidate (cell positions a, b): the same arithmetic as disk_pair_close.
  auto test = [&](Index a, Index b) {
    Real dx = cxs[a] - cxs[b];
    if (periodic_) dx = minimum_image_x(dx, length);
    const Real dy = cys[a] - cys[b];
    const Real reach = crs[a] + crs[b] + alert;
    if (dx * dx + dy * dy < reach * reach) {
      const Index i = cell_items_[a], j = cell_items_[b];
      const Vec2 branch(dx, dy);
      out.push_back(i < j ? DiskPair{i, j, branch} : DiskPair{j, i, -branch});
    }
  };

  // Half stencil: same cell (j after i), then 4 of the 8 neighbours.
  static const int kStencil[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  for (int cy = 0; cy < ny_; ++cy) {
    for (int cx = 0; cx < nx_; ++cx) {
      const int c = cy * nx_ + cx;
      int neighbours[4];
      int n_neighbours = 0;
      for (const auto& s : kStencil) {
        int nx = cx + s[0];
        const int ny = cy + s[1];
        if (ny >= ny_) continue;
        if (nx_ == 1 && s[0] != 0) continue;  // single column: only vertical neighbours
        if (periodic_) {
          nx = (nx + nx_) % nx_;
        } else if (nx < 0 || nx >= nx_) {
          continue;
        }
        neighbours[n_neighbours++] = ny * nx_ + nx;
      }
      for (Index a = cell_start_[c]; a < cell_start_[c + 1]; ++a) {
        for (Index b = a + 1; b < cell_start_[c + 1]; ++b) test(a, b);
        for (int q = 0; q < n_neighbours; ++q) {
          const int d = neighbours[q];
          for (Index b = cell_start_[d]; b < cell_start_[d + 1]; ++b) test(a, b);
        }
      }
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
                               std::vector<WallPair>& out) const {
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
      const Vec2 reach = Vec2::Constant(r_max_ + alert);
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
