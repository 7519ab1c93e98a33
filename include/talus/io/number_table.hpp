// A table of numbers in a text file (an accelerogram: t, a_x, a_y), one row per line:
// numbers separated by commas and/or blanks; blank lines and lines starting with '#' are
// skipped, and so is a first non-blank line that is not numbers (a header such as
// "t,ax,ay"). Every problem (a missing file, a row of the wrong width, a word that is not a
// finite number) is reported at once, naming the file and the line.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "talus/core/types.hpp"

namespace talus::io {

struct NumberTable {
  std::vector<std::vector<Real>> columns;  ///< columns[c][row]
  std::vector<int> lines;                  ///< each row's line in the file (1-based)
  std::size_t rows() const { return lines.size(); }
};

/// Reads `path` (as given by the user: `shown` names it in the messages) as a table of exactly
/// `width` columns; throws InputError with every problem found.
NumberTable read_number_table(const std::string& path, std::size_t width, const std::string& shown);

}  // namespace talus::io
