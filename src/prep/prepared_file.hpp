// What the prepared files (samples, slopes) share, in one place: opening one for reading with
// its format checked, and its disks, `position` [n, 2] and `radius` [n] in metres, with their
// checks on reading (the attribute n_disks, finite positions, radii > 0, no two coincident
// centres). Private to prep.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "talus/core/types.hpp"
#include "talus/h5/hdf5_file.hpp"

namespace talus::prep::detail {

/// Opens the prepared file `path` of kind `what` ("prepared sample"), made by the scene section
/// `section`, and checks its root attributes format and format_version. InputError naming the
/// file when it is missing (how to make it), not HDF5, or of another format or version.
h5::Id open_prepared(const std::string& path, const char* what, const char* section,
                     const char* format, std::int64_t version);

void write_disks(const h5::Writer& w, const std::vector<Vec2>& position,
                 const std::vector<Real>& radius);

/// Reads them; Reader::bad (an InputError naming the file) on the first problem: lengths that
/// differ from each other or from the root attribute n_disks, a non-finite centre or a radius
/// <= 0, two disks with the same centre (both named: the solver would find no normal).
void read_disks(const h5::Reader& r, std::vector<Vec2>& position, std::vector<Real>& radius);

}  // namespace talus::prep::detail
