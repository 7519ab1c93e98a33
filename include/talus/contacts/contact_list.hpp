// The contact list: candidates within the alert distance, persistent across steps by body
// pair (warm start, bonds). Two arrays in the same order: `solve` holds what the NLGS sweep
// reads and writes (hot), `info` the rest (key, gap, bond, ...).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "talus/core/archive.hpp"
#include "talus/core/types.hpp"
#include "talus/laws/registry.hpp"

namespace talus::contacts {

/// Key of a contact, the same on every rank: for two disks (min gid, max gid); for a disk
/// and a wall piece (disk gid, -1 - (wall * 2^20 + piece)). Ordered lexicographically.
struct ContactKey {
  std::int64_t a = 0, b = 0;
  friend bool operator<(const ContactKey& x, const ContactKey& y) {
    return x.a < y.a || (x.a == y.a && x.b < y.b);
  }
  friend bool operator==(const ContactKey& x, const ContactKey& y) {
    return x.a == y.a && x.b == y.b;
  }
};

inline std::int64_t wall_key(int wall, int piece) {
  return -1 - (static_cast<std::int64_t>(wall) * (std::int64_t{1} << 20) + piece);
}

/// State of a contact's cement bond.
enum class BondState : std::uint8_t {
  none = 0,            ///< never bonded (or bonds not created yet)
  intact = 1,          ///< bonded
  broken_tension = 2,  ///< broken, normal separation dominated
  broken_sliding = 3,  ///< broken, tangential separation dominated by sliding
  broken_rolling = 4,  ///< broken, tangential separation dominated by rolling
  /// A membrane link: an unbreakable rope between two chain neighbours, so that a chain of
  /// boundary disks stays closed. Its length is Bond::gap0: the gap never exceeds it (the
  /// rope pulls, frictionless and free to roll), and below it the two disks are an ordinary
  /// unbonded contact of their law (they may approach and touch, so the chain can shorten).
  link = 5,
};

inline bool is_broken(BondState s) {
  return s == BondState::broken_tension || s == BondState::broken_sliding ||
         s == BondState::broken_rolling;
}
/// Intact cement bonds and membrane links: kept in the problem beyond the alert distance.
inline bool is_held(BondState s) {
  return s == BondState::intact || s == BondState::link;
}

/// What one NLGS update reads and writes. Body indices are solver indices (disks, then walls).
/// Laid out for the sweep: 64-byte aligned, 192 B (three cache lines), with everything the
/// frictional kernel reads in the first two lines and the rolling row's data in the third,
/// so that a frictional sweep touches 128 B of each record instead of its whole size.
struct alignas(64) ContactSolve {
  // Cache lines 0-1: the frictional and cohesive update, and the W_nt coupling.
  Vec2 n = Vec2::Zero();           ///< unit normal; tangent t = perp_cw(n)
  Real ri = 0, rj = 0;             ///< lever arms of the tangential velocity (rj = 0 on a wall)
  Index i = 0, j = 0;              ///< n points from j to i
  Real shift_n = 0, shift_t = 0;   ///< restitution and gap terms of the formal velocity
  Real inv_wnn = 0, inv_wtt = 0;   ///< 1 / W_nn, 1 / W_tt (solver::set_inverse_diagonal)
  Real mu = 0;                     ///< mu_s
  Real na = 0;                     ///< adhesion impulse Na = f_a dt (N s/m)
  Real rn = 0, rt = 0;             ///< impulses N, T (N s/m)
  Real wnn = 0, wtt = 0, wnt = 0;  ///< local Delassus block (W_nr = 0)
  // Cache line 2: the rolling row.
  Real wtr = 0, wrr = 0;
  /// 1 / W_rr and 1 / (W_tt W_rr - W_tr^2), for the rolling kernel's 2x2 box QP
  /// (solver::set_inverse_diagonal).
  Real inv_wrr = 0, inv_det_tr = 0;
  Real shift_r = 0;  ///< rolling part of the formal velocity's shift
  Real mu_r_l = 0;   ///< mu_r * l (m)
  Real rs = 0;       ///< rolling impulse S (N s)
  /// Impact from an open gap (rho_n > 0, gap > 0 at the start of the step): the contact acts
  /// only if it closes within the step, i.e. when u_n + shift_n + open_shift < 0 with u_n the
  /// relative normal velocity without its own impulse (laws::LocalProblem::open_shift).
  /// -infinity for every other contact: the plain law.
  Real open_shift = -std::numeric_limits<Real>::infinity();
};
static_assert(sizeof(ContactSolve) == 192, "ContactSolve: three cache lines");

/// A contact's history: the law parts' records (laws/registry.hpp), today the cement bond's
/// (laws::BondHistory: the initial contact point as a material point of each body; a membrane
/// link's length).
using Bond = laws::ContactHistory;

/// The rest of a contact: identity, geometry, law and bond.
struct ContactInfo {
  ContactKey key;
  Index wall = -1;             ///< wall index when j is a wall, else -1
  Index piece = 0;             ///< wall piece
  Real gap = 0;                ///< gap at the start of the step (m), < 0 when overlapping
  Real lever = 0;              ///< l: r_i + r_j for two disks, r_i on a wall (m)
  Vec2 branch = Vec2::Zero();  ///< from the centre of j (its periodic image) to the centre of i (m)
  Vec2 point = Vec2::Zero();   ///< contact point (m): middle of the gap on the line of centres
  int law = 0;                 ///< index into the LawTable
  BondState bond = BondState::none;
  Bond bond_data;
  /// Impulses N, T, S summed over the steps of the current force window (since
  /// solver::Simulation::start_force_window): what a contact snapshot averages.
  Real window_rn = 0, window_rt = 0, window_rs = 0;
};

/// Index of a set of contact keys for look-ups by key in O(1): an open-addressing hash table
/// (linear probing, at most half full) rebuilt once per step for the warm start. Keys must be
/// unique. Look-ups only: the result does not depend on the table's layout.
class KeyIndex {
 public:
  /// Indexes keys[k] -> k for every k.
  void build(const std::vector<ContactKey>& keys);
  /// Indexes info[k].key -> k for every k.
  template <class Info>
  void build_from(const std::vector<Info>& info) {
    keys_.resize(info.size());
    for (std::size_t k = 0; k < info.size(); ++k) keys_[k] = info[k].key;
    build(keys_);
  }
  /// Index of `key`, or -1 when absent.
  std::ptrdiff_t find(const ContactKey& key) const {
    if (slots_.empty()) return -1;
    for (std::size_t s = slot_of(key);; s = (s + 1) & mask_) {
      const Slot& slot = slots_[s];
      if (slot.index < 0) return -1;
      if (slot.key == key) return slot.index;
    }
  }

 private:
  struct Slot {
    ContactKey key;
    std::int64_t index = -1;
  };
  std::size_t slot_of(const ContactKey& key) const {
    const std::uint64_t h = static_cast<std::uint64_t>(key.a) * 0x9E3779B97F4A7C15ull ^
                            static_cast<std::uint64_t>(key.b) * 0xC2B2AE3D27D4EB4Full;
    return static_cast<std::size_t>(h ^ (h >> 29)) & mask_;
  }
  std::vector<Slot> slots_;
  std::vector<ContactKey> keys_;
  std::size_t mask_ = 0;
};

class ContactList {
 public:
  std::vector<ContactSolve>& solve() { return solve_; }
  const std::vector<ContactSolve>& solve() const { return solve_; }
  std::vector<ContactInfo>& info() { return info_; }
  const std::vector<ContactInfo>& info() const { return info_; }
  std::size_t size() const { return solve_.size(); }
  void clear() {
    solve_.clear();
    info_.clear();
  }
  /// Applies the same permutation to both arrays: new k-th = old perm[k].
  void permute(const std::vector<std::size_t>& perm);

  /// Saves or loads the list in its order, every field (the next step's warm start, bonds and
  /// the order of bonds held beyond the alert distance depend on it).
  void checkpoint(core::Archive& ar) {
    ar.tag("contacts-2");  // 2: with the force window's sums
    std::uint64_t n = solve_.size();
    ar(n);
    ar.expect(n * 8);
    if (ar.loading()) {
      solve_.assign(static_cast<std::size_t>(n), ContactSolve{});
      info_.assign(static_cast<std::size_t>(n), ContactInfo{});
    }
    for (ContactSolve& c : solve_)
      ar(c.n, c.ri, c.rj, c.i, c.j, c.shift_n, c.shift_t, c.inv_wnn, c.inv_wtt, c.mu, c.na, c.rn,
         c.rt, c.wnn, c.wtt, c.wnt, c.wtr, c.wrr, c.inv_wrr, c.inv_det_tr, c.shift_r, c.mu_r_l,
         c.rs, c.open_shift);
    for (ContactInfo& c : info_) {
      Bond& b = c.bond_data;
      ar(c.key.a, c.key.b, c.wall, c.piece, c.gap, c.lever, c.branch, c.point, c.law, c.bond, b,
         c.window_rn, c.window_rt, c.window_rs);
    }
  }

 private:
  std::vector<ContactSolve> solve_;
  std::vector<ContactInfo> info_;
};

}  // namespace talus::contacts
