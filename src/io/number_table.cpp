#include "talus/io/number_table.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include "talus/core/error.hpp"

namespace talus::io {

namespace {

/// The line's words (separated by commas, blanks, tabs).
std::vector<std::string> words(const std::string& line) {
  std::vector<std::string> out;
  std::string w;
  for (char c : line) {
    if (c == ',' || c == ' ' || c == '\t' || c == '\r') {
      if (!w.empty()) out.push_back(w);
      w.clear();
    } else {
      w += c;
    }
  }
  if (!w.empty()) out.push_back(w);
  return out;
}

/// The word as a finite number, or false.
bool number(const std::string& w, Real& out) {
  errno = 0;
  char* end = nullptr;
  out = std::strtod(w.c_str(), &end);
  return end != w.c_str() && *end == '\0' && errno != ERANGE && std::isfinite(out);
}

}  // namespace

NumberTable read_number_table(const std::string& path, std::size_t width,
                              const std::string& shown) {
  std::ifstream in(path);
  if (!in) throw InputError({Diagnostic{shown, 0, "", "cannot open the file (" + path + ")"}});
  NumberTable t;
  t.columns.assign(width, {});
  std::vector<Diagnostic> problems;
  std::string line;
  bool first = true;
  for (int n = 1; std::getline(in, line); ++n) {
    const auto start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    const std::vector<std::string> ws = words(line);
    std::vector<Real> row;
    std::string bad;
    for (const std::string& w : ws) {
      Real v = 0;
      if (number(w, v))
        row.push_back(v);
      else if (bad.empty())
        bad = w;
    }
    if (first && !bad.empty() && row.empty()) {  // a header
      first = false;
      continue;
    }
    first = false;
    if (!bad.empty())
      problems.push_back({shown, n, "", "'" + bad + "' is not a finite number"});
    else if (row.size() != width)
      problems.push_back({shown, n, "",
                          "has " + std::to_string(row.size()) + " numbers; each row has " +
                              std::to_string(width)});
    else {
      for (std::size_t c = 0; c < width; ++c) t.columns[c].push_back(row[c]);
      t.lines.push_back(n);
    }
    if (problems.size() >= 20) {
      problems.push_back({shown, n, "", "more problems not shown"});
      break;
    }
  }
  if (!problems.empty()) throw InputError(std::move(problems));
  return t;
}

}  // namespace talus::io
