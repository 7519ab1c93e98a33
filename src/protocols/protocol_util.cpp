#include "protocol_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>

#include "talus/core/build_info.hpp"
#include "talus/core/files.hpp"

namespace talus::protocols::detail {

std::string version_string() {
  return std::string(talus::version()) + "+" + talus::git_hash();
}

const scenes::PairLawSpec* find_law(const scenes::SceneSpec& spec, const std::string& a,
                                    const std::string& b) {
  for (const auto& l : spec.pair_laws)
    if ((l.material_a == a && l.material_b == b) || (l.material_a == b && l.material_b == a))
      return &l;
  return nullptr;
}

SampleDisks distribute_disks(const std::vector<Vec2>& centres, const std::vector<Real>& radii,
                             Real density, int material, int rank, int n_ranks) {
  SampleDisks out;
  Real sum_d = 0;
  if (!radii.empty()) out.r_min = radii[0];
  for (std::size_t k = 0; k < radii.size(); ++k) {
    const Real r = radii[k];
    out.area += kPi * r * r;
    sum_d += 2 * r;
    out.r_min = std::min(out.r_min, r);
    if (static_cast<int>(k % static_cast<std::size_t>(n_ranks)) != rank) continue;
    out.disks.add(static_cast<GlobalId>(k), centres[k], r, density, material);
  }
  out.mean_d = sum_d / static_cast<Real>(radii.size());
  return out;
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string write_text_file(const std::string& path, const std::string& text) {
  try {
    core::write_text_atomically(path, text);
  } catch (const RuntimeError& e) {
    return e.what();
  }
  return "";
}

}  // namespace talus::protocols::detail
