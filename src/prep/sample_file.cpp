#include "talus/prep/sample_file.hpp"

#include "prepared_file.hpp"

#include <hdf5.h>

#include <array>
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

/// The root attributes, in the order they are written (h5::AttrsOut / AttrsIn).
template <class A, class S>
void header(const A& a, S& s) {
  a.str("talus_version", s.talus_version);
  a.str("preparation", s.preparation);
  a.str("material", s.material);
  a.f64("density", s.density);
  a.f64("x_left", s.x_left);
  a.f64("x_right", s.x_right);
  a.f64("y_floor", s.y_floor);
  a.f64("y_top", s.y_top);
  a.flag("periodic", s.periodic);
  a.f64("packing_fraction", s.packing_fraction);
  a.f64("coordination", s.coordination);
  a.f64("coordination_nonrattler", s.coordination_nonrattler);
  a.i64("relaxation_steps", s.relaxation_steps);
  a.f64("relaxation_time", s.relaxation_time);
  a.f64("deposition_seconds", s.deposition_seconds);
}

/// The membrane lists, in the order they are written.
constexpr const char* kLists[] = {"membrane_left", "membrane_right", "loose_left", "loose_right"};
template <class S>
auto lists(S& s) {
  return std::array{&s.membrane_left, &s.membrane_right, &s.loose_left, &s.loose_right};
}

}  // namespace

const char* const kMembraneListNames[4] = {"left membrane", "right membrane",
                                           "loose disks of the left wall",
                                           "loose disks of the right wall"};

std::optional<DiskOnTwoLists> disk_on_two_lists(const PreparedSample& s) {
  std::vector<int> owner(s.radius.size(), -1);
  const auto ids = lists(s);
  for (int l = 0; l < static_cast<int>(ids.size()); ++l)
    for (GlobalId g : *ids[static_cast<std::size_t>(l)]) {
      int& o = owner[static_cast<std::size_t>(g)];
      if (o >= 0) return DiskOnTwoLists{g, o, l};
      o = l;
    }
  return std::nullopt;
}

void write_sample(const std::string& path, const PreparedSample& s) {
  TALUS_REQUIRE(s.position.size() == s.radius.size(), "write_sample: positions and radii differ");
  h5::write_file_atomically(path, [&](const Writer& w) {
    w.format(kFormat, kFormatVersion);
    header(h5::AttrsOut{w}, s);
    w.attr_i64(w.file, "n_disks", static_cast<std::int64_t>(s.radius.size()));
    detail::write_disks(w, s.position, s.radius);
    const auto ids = lists(s);
    for (std::size_t l = 0; l < ids.size(); ++l) w.i64(kLists[l], *ids[l], 1);
  });
}

PreparedSample read_sample(const std::string& path) {
  const Id file = detail::open_prepared(path, "prepared sample", "sample", kFormat, kFormatVersion);
  Reader r{file.get(), path, kFormat};
  PreparedSample s;
  header(h5::AttrsIn{r}, s);
  detail::read_disks(r, s.position, s.radius);
  const auto ids = lists(s);
  for (std::size_t l = 0; l < ids.size(); ++l) *ids[l] = r.i64(kLists[l], 1);
  const auto n = static_cast<std::int64_t>(s.radius.size());
  if (!s.periodic && (s.membrane_left.size() < 2 || s.membrane_right.size() < 2))
    r.bad("a membrane chain has fewer than 2 disks");
  for (const auto* chain : ids)
    for (std::int64_t g : *chain)
      if (g < 0 || g >= n) r.bad("membrane disk id " + std::to_string(g) + " out of range");
  if (const auto twice = disk_on_two_lists(s))
    r.bad("disk " + std::to_string(twice->disk) + " is listed twice in the membranes");
  return s;
}

}  // namespace talus::prep
