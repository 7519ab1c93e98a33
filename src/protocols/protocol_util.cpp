#include "protocol_util.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "talus/core/build_info.hpp"

namespace talus::protocols::detail {

namespace fs = std::filesystem;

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
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return "cannot write " + tmp;
    out << text;
    if (!out.flush()) {
      std::remove(tmp.c_str());
      return "cannot write " + tmp;
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    return "cannot rename " + tmp + " to " + path + ": " + ec.message();
  }
  return "";
}

}  // namespace talus::protocols::detail
