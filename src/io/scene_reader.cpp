// TOML scene reader with validation (format: docs/input.md).
//
// Flow: parse the file (toml++), apply the --set overrides to the parsed table, walk the table
// against the schema below (every key, type and range; unknown keys with a suggestion; the
// protocols' sections through the parsers the caller hands in, on a SectionReader of the same
// helpers: io/scene_section.hpp), check references (materials, laws), read the disk files,
// check the geometry, and either throw one InputError with every problem or return the
// resolved SceneSpec with its TOML text.
#include "talus/io/scene_reader.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "scene_checks.hpp"
#include "talus/core/error.hpp"
#include "talus/laws/registry.hpp"
#include "talus/solver/methods.hpp"

namespace talus::io {

namespace {

namespace fs = std::filesystem;
using scenes::SceneSpec;

constexpr std::string_view kSetFile = "--set";

// ---- small utilities ------------------------------------------------------------------------

/// The reader's Range of a law part's parameter range.
Range range_of(const laws::ParameterRange& r) {
  Range out;
  if (std::isfinite(r.lo)) out.lo = r.lo;
  if (std::isfinite(r.hi)) out.hi = r.hi;
  out.lo_open = r.lo_open;
  out.hi_open = r.hi_open;
  return out;
}

/// The keys of a [[laws]] entry: its two materials, then every law part's parameters.
const std::vector<std::string_view>& law_keys() {
  static const std::vector<std::string_view> keys = [] {
    std::vector<std::string_view> k{"a", "b"};
    laws::PairLawParams law;
    laws::for_each_parameter(law, [&](const auto& p, Real&) { k.push_back(p.key); });
    return k;
  }();
  return keys;
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

/// Optimal string alignment distance (Levenshtein with transpositions), case-insensitive.
std::size_t edit_distance(std::string_view a_in, std::string_view b_in) {
  const std::string a = lower(a_in), b = lower(b_in);
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

/// The closest candidate to `word`, if close enough to be a likely misspelling.
template <class Range>
std::optional<std::string> closest(std::string_view word, const Range& candidates) {
  std::optional<std::string> best;
  std::size_t best_d = SIZE_MAX;
  for (const auto& c : candidates) {
    const std::string_view cv(c);
    const std::size_t d = edit_distance(word, cv);
    const std::size_t len = std::max(word.size(), cv.size());
    const std::size_t limit = len <= 4 ? 1 : (len <= 8 ? 2 : 3);
    if (d <= limit && d < best_d) {
      best_d = d;
      best = std::string(cv);
    }
  }
  return best;
}

template <class Range>
std::string suggestion(std::string_view word, const Range& candidates) {
  if (auto c = closest(word, candidates)) return " (did you mean '" + *c + "'?)";
  return "";
}

std::string join_path(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

std::string format_number(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15) {
    return std::to_string(static_cast<long long>(v));
  }
  return detail::format_real(v);
}

/// Where a node came from: the scene file and line, or "--set" for override values (their
/// source is the override string, or none for tables created on the way).
struct Loc {
  std::string file;
  int line = 0;
};

Loc loc_of(const toml::source_region& s) {
  if (!s.path || *s.path == kSetFile) return {std::string(kSetFile), 0};
  return {*s.path, static_cast<int>(s.begin.line)};
}

// ---- the reader -----------------------------------------------------------------------------

class Reader {
 public:
  Reader(std::string scene_name, fs::path base_dir, const std::vector<SceneSection>& sections)
      : scene_(std::move(scene_name)), base_dir_(std::move(base_dir)), sections_(sections) {}

  std::vector<Diagnostic> diags;

  void apply_override(toml::table& root, const std::string& text);
  SceneSpec read(const toml::table& root);

  // Reporting.
  void error(const Loc& l, std::string key, std::string message) {
    diags.push_back(Diagnostic{l.file, l.line, std::move(key), std::move(message)});
  }
  void error_at(const toml::node& n, std::string key, std::string message) {
    error(loc_of(n.source()), std::move(key), std::move(message));
  }

  // Schema helpers: each returns true when the key is present and valid (and sets `out`).
  // (Public: the SectionReader of a protocol's section calls them.)
  template <class Names>
  void check_keys(const toml::table& t, const std::string& path, const Names& allowed);
  void check_keys(const toml::table& t, const std::string& path,
                  std::initializer_list<std::string_view> allowed) {
    check_keys<std::initializer_list<std::string_view>>(t, path, allowed);
  }
  bool require(const toml::table& t, std::string_view key, const std::string& path);
  bool real(const toml::table& t, std::string_view key, const std::string& path, Real& out,
            const Range& range = any());
  bool integer(const toml::table& t, std::string_view key, const std::string& path,
               std::int64_t& out, const Range& range = any());
  bool integer32(const toml::table& t, std::string_view key, const std::string& path, int& out,
                 const Range& range = any());
  bool unsigned64(const toml::table& t, std::string_view key, const std::string& path,
                  std::uint64_t& out);
  bool boolean(const toml::table& t, std::string_view key, const std::string& path, bool& out);
  bool string(const toml::table& t, std::string_view key, const std::string& path,
              std::string& out);
  bool choice(const toml::table& t, std::string_view key, const std::string& path, std::string& out,
              std::initializer_list<std::string_view> options);
  bool vec2(const toml::table& t, std::string_view key, const std::string& path, Vec2& out);
  bool numbers(const toml::node& n, const std::string& key, std::size_t count,
               std::vector<Real>& out, const char* what);
  const toml::table* table(const toml::table& t, std::string_view key, const std::string& path);
  template <class F>
  void entries(const toml::table& root, std::string_view key, F&& f);
  bool material_ref(const toml::table& t, const std::string& path, std::string& out, bool required,
                    std::map<std::string, std::string>* users);
  /// A [[disks]]-like material ref that counts among the disk materials.
  bool disk_material_ref(const toml::table& t, const std::string& path, std::string& out) {
    return material_ref(t, path, out, true, &disk_users_);
  }
  bool check_small_diameter(const toml::table& t, const std::string& path, const char* key, Real d);
  bool known_material(const std::string& name) const { return material_names_.count(name) > 0; }
  std::string material_suggestion(const std::string& name) const {
    return suggestion(name, material_names_);
  }
  /// A law a section needs (SectionReader::need_law), checked by check_law_coverage.
  struct LawNeed {
    std::string a, b, user_a, user_b;
    Loc where;
  };
  std::vector<LawNeed> section_law_needs;

 private:
  // Sections.
  void read_materials(const toml::table& root, SceneSpec& s);
  void read_laws(const toml::table& root, SceneSpec& s);
  void read_disks(const toml::table& root, SceneSpec& s);
  void read_generators(const toml::table& root, SceneSpec& s);
  void read_disk_files(const toml::table& root, SceneSpec& s);
  void read_disk_file(const scenes::DiskFileSpec& f, const std::string& key, SceneSpec& s);
  void read_walls(const toml::table& root, SceneSpec& s);
  void read_drive(const toml::table& wall, const std::string& path, std::string_view axis,
                  scenes::AxisDriveSpec& out);
  void read_loads(const toml::table& root, SceneSpec& s);
  void read_solver(const toml::table& root, SceneSpec& s);
  void read_misc(const toml::table& root, SceneSpec& s);
  void read_protocol_sections(const toml::table& root, SceneSpec& s);
  void check_law_coverage(const SceneSpec& s);

  std::string scene_;
  fs::path base_dir_;
  const std::vector<SceneSection>& sections_;
  std::set<std::string> material_names_;
  /// First user (description) of each material, by disks and by walls.
  std::map<std::string, std::string> disk_users_, wall_users_;
  std::map<std::string, Loc> disk_user_locs_;
  std::vector<detail::DiskRef> known_disks_;
  bool disk_files_ok_ = true;
  std::int64_t file_disk_count_ = 0;
};

// ---- overrides ------------------------------------------------------------------------------

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

bool is_index(std::string_view s) {
  return !s.empty() && s.size() < 10 &&
         std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

void Reader::apply_override(toml::table& root, const std::string& text) {
  const Loc set{std::string(kSetFile), 0};
  const auto eq = text.find('=');
  if (eq == std::string::npos) {
    error(set, trim(text), "expected key=value, e.g. solver.dt=1e-4");
    return;
  }
  const std::string key = trim(std::string_view(text).substr(0, eq));
  const std::string value = trim(std::string_view(text).substr(eq + 1));
  if (key.empty()) {
    error(set, "", "missing key before '=' in '" + text + "'");
    return;
  }
  // The value, in TOML syntax; a bare word that is not TOML (a.h5) is taken as a string.
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value, kSetFile);
  } catch (const toml::parse_error& e) {
    const bool bare = !value.empty() && value.find_first_of("\"'[]{}=#") == std::string::npos;
    if (!bare) {
      error(set, key,
            "cannot parse value '" + value + "' as TOML: " + std::string(e.description()));
      return;
    }
    parsed = toml::table{};
    parsed.insert("v", value);
  }
  toml::node* new_value = parsed.get("v");
  if (!new_value) return;

  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const auto dot = key.find('.', start);
    parts.push_back(trim(std::string_view(key).substr(start, dot - start)));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (std::any_of(parts.begin(), parts.end(), [](const std::string& p) { return p.empty(); })) {
    error(set, key, "malformed key (empty part between dots)");
    return;
  }
  toml::node* current = &root;
  std::string done;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const std::string& part = parts[k];
    const bool last = k + 1 == parts.size();
    if (toml::table* t = current->as_table()) {
      if (last) {
        new_value->visit([&](auto& v) { t->insert_or_assign(part, std::move(v)); });
        return;
      }
      toml::node* child = t->get(part);
      if (!child) {
        // Intermediate tables are created; the reader reports them if they are not valid keys.
        child = &t->insert_or_assign(part, toml::table{}).first->second;
      }
      current = child;
    } else if (toml::array* a = current->as_array()) {
      if (!is_index(part)) {
        error(set, join_path(done, part),
              "'" + done + "' is an array: address its entries by index, e.g. " + done + ".0");
        return;
      }
      const std::size_t index = std::stoul(part);
      if (index >= a->size()) {
        error(set, join_path(done, part),
              "index " + part + " is out of range ('" + done + "' has " +
                  std::to_string(a->size()) + " entries)");
        return;
      }
      if (last) {
        new_value->visit(
            [&](auto& v) { a->replace(a->cbegin() + static_cast<long>(index), std::move(v)); });
        return;
      }
      current = a->get(index);
    } else {
      error(set, join_path(done, part),
            "'" + done + "' is " + type_name(*current) + ", not a table or an array");
      return;
    }
    done = join_path(done, part);
  }
}

// ---- schema helpers -------------------------------------------------------------------------

template <class Names>
void Reader::check_keys(const toml::table& t, const std::string& path, const Names& allowed) {
  for (auto&& [k, v] : t) {
    const std::string_view name = k.str();
    if (std::find(allowed.begin(), allowed.end(), name) != allowed.end()) continue;
    Loc l = loc_of(k.source());
    if (l.file == kSetFile) l = loc_of(v.source());
    error(l, join_path(path, name),
          "unknown key '" + std::string(name) + "'" + suggestion(name, allowed));
  }
}

bool Reader::require(const toml::table& t, std::string_view key, const std::string& path) {
  if (t.contains(key)) return true;
  error(loc_of(t.source()), join_path(path, key),
        "missing required key '" + std::string(key) + "'");
  return false;
}

bool Reader::real(const toml::table& t, std::string_view key, const std::string& path, Real& out,
                  const Range& range) {
  const toml::node* n = t.get(key);
  if (!n) return false;
  const std::string k = join_path(path, key);
  double v = 0;
  if (const auto* f = n->as_floating_point()) {
    v = f->get();
  } else if (const auto* i = n->as_integer()) {
    v = static_cast<double>(i->get());
  } else {
    error_at(*n, k, "expected a number, got " + type_name(*n));
    return false;
  }
  if (!std::isfinite(v)) {
    error_at(*n, k, "expected a finite number, got " + detail::format_real(v));
    return false;
  }
  if (!range.contains(v)) {
    error_at(*n, k, "must be " + range.describe() + " (got " + format_number(v) + ")");
    return false;
  }
  out = v;
  return true;
}

bool Reader::integer(const toml::table& t, std::string_view key, const std::string& path,
                     std::int64_t& out, const Range& range) {
  const toml::node* n = t.get(key);
  if (!n) return false;
  const std::string k = join_path(path, key);
  const auto* i = n->as_integer();
  if (!i) {
    error_at(*n, k, "expected an integer, got " + type_name(*n));
    return false;
  }
  const std::int64_t v = i->get();
  if (!range.contains(static_cast<double>(v))) {
    error_at(*n, k, "must be " + range.describe() + " (got " + std::to_string(v) + ")");
    return false;
  }
  out = v;
  return true;
}

bool Reader::integer32(const toml::table& t, std::string_view key, const std::string& path,
                       int& out, const Range& range) {
  std::int64_t v = 0;
  if (!integer(t, key, path, v, range)) return false;
  if (v > INT_MAX || v < INT_MIN) {
    error_at(*t.get(key), join_path(path, key), "is too large (got " + std::to_string(v) + ")");
    return false;
  }
  out = static_cast<int>(v);
  return true;
}

bool Reader::unsigned64(const toml::table& t, std::string_view key, const std::string& path,
                        std::uint64_t& out) {
  std::int64_t v = 0;
  if (!integer(t, key, path, v, ge(0))) return false;
  out = static_cast<std::uint64_t>(v);
  return true;
}

bool Reader::boolean(const toml::table& t, std::string_view key, const std::string& path,
                     bool& out) {
  const toml::node* n = t.get(key);
  if (!n) return false;
  if (const auto* b = n->as_boolean()) {
    out = b->get();
    return true;
  }
  error_at(*n, join_path(path, key), "expected a boolean (true or false), got " + type_name(*n));
  return false;
}

bool Reader::string(const toml::table& t, std::string_view key, const std::string& path,
                    std::string& out) {
  const toml::node* n = t.get(key);
  if (!n) return false;
  if (const auto* s = n->as_string()) {
    out = s->get();
    return true;
  }
  error_at(*n, join_path(path, key), "expected a string, got " + type_name(*n));
  return false;
}

bool Reader::choice(const toml::table& t, std::string_view key, const std::string& path,
                    std::string& out, std::initializer_list<std::string_view> options) {
  std::string v;
  if (!string(t, key, path, v)) return false;
  if (std::find(options.begin(), options.end(), v) != options.end()) {
    out = v;
    return true;
  }
  std::string list;
  for (auto o : options) list += (list.empty() ? "\"" : ", \"") + std::string(o) + "\"";
  error_at(*t.get(key), join_path(path, key),
           "unknown value \"" + v + "\" (expected one of " + list + ")" + suggestion(v, options));
  return false;
}

bool Reader::numbers(const toml::node& n, const std::string& key, std::size_t count,
                     std::vector<Real>& out, const char* what) {
  const auto* a = n.as_array();
  bool ok = a && (count == 0 ? !a->empty() : a->size() == count);  // 0: any non-empty length
  out.clear();
  if (ok) {
    for (const toml::node& e : *a) {
      if (const auto* f = e.as_floating_point()) {
        out.push_back(f->get());
      } else if (const auto* i = e.as_integer()) {
        out.push_back(static_cast<double>(i->get()));
      } else {
        ok = false;
        break;
      }
      if (!std::isfinite(out.back())) ok = false;
    }
  }
  if (!ok) {
    std::string got = type_name(n);
    if (a) got = "an array of " + std::to_string(a->size()) + " elements";
    if (a && (count == 0 ? !a->empty() : a->size() == count))
      got = "an array with a non-number or non-finite element";
    error_at(n, key, std::string("expected ") + what + ", got " + got);
  }
  return ok;
}

bool Reader::vec2(const toml::table& t, std::string_view key, const std::string& path, Vec2& out) {
  const toml::node* n = t.get(key);
  if (!n) return false;
  std::vector<Real> v;
  if (!numbers(*n, join_path(path, key), 2, v, "an array of 2 numbers [x, y]")) return false;
  out = Vec2(v[0], v[1]);
  return true;
}

const toml::table* Reader::table(const toml::table& t, std::string_view key,
                                 const std::string& path) {
  const toml::node* n = t.get(key);
  if (!n) return nullptr;
  if (const auto* sub = n->as_table()) return sub;
  error_at(*n, join_path(path, key), "expected a table, got " + type_name(*n));
  return nullptr;
}

template <class F>
void Reader::entries(const toml::table& root, std::string_view key, F&& f) {
  const toml::node* n = root.get(key);
  if (!n) return;
  const auto* a = n->as_array();
  if (!a) {
    error_at(*n, std::string(key),
             "expected an array of tables ([[" + std::string(key) + "]] sections), got " +
                 type_name(*n));
    return;
  }
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::node& e = *a->get(i);
    const std::string path = std::string(key) + "." + std::to_string(i);
    if (const auto* t = e.as_table()) {
      f(*t, path);
    } else {
      error_at(e, path, "expected a table, got " + type_name(e));
    }
  }
}

// ---- sections -------------------------------------------------------------------------------

void Reader::read_materials(const toml::table& root, SceneSpec& s) {
  std::map<std::string, int> first_line;
  entries(root, "materials", [&](const toml::table& t, const std::string& path) {
    check_keys(t, path, {"name", "density"});
    scenes::MaterialSpec m;
    if (require(t, "name", path) && string(t, "name", path, m.name)) {
      if (m.name.empty()) {
        error_at(*t.get("name"), join_path(path, "name"), "must not be empty");
      } else if (auto [it, fresh] =
                     first_line.emplace(m.name, loc_of(t.get("name")->source()).line);
                 !fresh) {
        error_at(*t.get("name"), join_path(path, "name"),
                 "duplicate material '" + m.name + "' (first defined at line " +
                     std::to_string(it->second) + ")");
      }
    }
    real(t, "density", path, m.density, gt(0));
    if (!m.name.empty()) material_names_.insert(m.name);
    s.materials.push_back(std::move(m));
  });
}

bool Reader::material_ref(const toml::table& t, const std::string& path, std::string& out,
                          bool required, std::map<std::string, std::string>* users) {
  out.clear();
  if (t.contains("material")) {
    std::string name;
    if (!string(t, "material", path, name)) return false;
    if (!material_names_.count(name)) {
      error_at(*t.get("material"), join_path(path, "material"),
               "unknown material '" + name + "'" +
                   (material_names_.empty() ? std::string(" (no [[materials]] are defined)")
                                            : suggestion(name, material_names_)));
      return false;
    }
    out = name;
  } else if (material_names_.size() == 1) {
    out = *material_names_.begin();
  } else {
    if (required) {
      error(loc_of(t.source()), join_path(path, "material"),
            material_names_.empty()
                ? "missing required key 'material' (and no [[materials]] are defined)"
                : "missing required key 'material' (needed when several materials exist)");
    }
    return false;
  }
  if (users) {
    users->emplace(out, path);
    if (users == &disk_users_) disk_user_locs_.emplace(out, loc_of(t.source()));
  }
  return true;
}

void Reader::read_laws(const toml::table& root, SceneSpec& s) {
  std::map<std::pair<std::string, std::string>, int> seen;
  entries(root, "laws", [&](const toml::table& t, const std::string& path) {
    check_keys(t, path, law_keys());
    scenes::PairLawSpec law;
    law.line = loc_of(t.source()).line;
    // `a` and `b`: a material, or an array of them (the law of every pair of one from each).
    bool names_ok = true;
    std::vector<std::string> sides[2];
    for (int side = 0; side < 2; ++side) {
      const char* key = side == 0 ? "a" : "b";
      if (!require(t, key, path)) {
        names_ok = false;
        continue;
      }
      const toml::node& node = *t.get(key);
      const std::string where = join_path(path, key);
      if (const toml::array* arr = node.as_array()) {
        if (arr->empty()) {
          error_at(node, where, "must be a material name or a non-empty array of them");
          names_ok = false;
        }
        for (const toml::node& e : *arr) {
          if (!e.is_string()) {
            error_at(e, where, "must be a material name or a non-empty array of them");
            names_ok = false;
            continue;
          }
          sides[side].push_back(e.as_string()->get());
        }
      } else if (std::string name; string(t, key, path, name)) {
        sides[side].push_back(name);
      } else {
        names_ok = false;
      }
      for (const std::string& name : sides[side])
        if (!material_names_.count(name)) {
          error_at(node, where,
                   "unknown material '" + name + "'" + suggestion(name, material_names_));
          names_ok = false;
        }
    }
    // Every law part's parameters (laws/registry.hpp), in the registry's order.
    laws::for_each_parameter(
        law, [&](const auto& p, Real& value) { real(t, p.key, path, value, range_of(p.range)); });
    if (!names_ok) {
      s.pair_laws.push_back(std::move(law));
      return;
    }
    // This entry's pairs, each once (a-b and b-a are one pair), in the order written.
    std::vector<std::pair<std::string, std::string>> pairs;
    std::set<std::pair<std::string, std::string>> unordered;
    for (const std::string& a : sides[0])
      for (const std::string& b : sides[1])
        if (unordered.insert(std::minmax(a, b)).second) pairs.emplace_back(a, b);
    for (const auto& [a, b] : pairs) {
      scenes::PairLawSpec one = law;
      one.material_a = a;
      one.material_b = b;
      auto [it, fresh] = seen.emplace(std::minmax(a, b), law.line);
      if (!fresh) {
        error(loc_of(t.source()), path,
              "duplicate law for the materials '" + a + "' and '" + b + "' (first given at line " +
                  std::to_string(it->second) + ")");
      }
      s.pair_laws.push_back(std::move(one));
    }
  });
}

void Reader::read_disks(const toml::table& root, SceneSpec& s) {
  entries(root, "disks", [&](const toml::table& t, const std::string& path) {
    check_keys(t, path, {"x", "y", "radius", "material", "angle", "vx", "vy", "omega"});
    scenes::DiskSpec d;
    const Loc l = loc_of(t.source());
    d.line = l.line;
    bool ok = require(t, "x", path) && real(t, "x", path, d.position.x());
    ok = (require(t, "y", path) && real(t, "y", path, d.position.y())) && ok;
    ok = (require(t, "radius", path) && real(t, "radius", path, d.radius, gt(0))) && ok;
    material_ref(t, path, d.material, true, &disk_users_);
    real(t, "angle", path, d.angle);
    real(t, "vx", path, d.velocity.x());
    real(t, "vy", path, d.velocity.y());
    real(t, "omega", path, d.omega);
    if (ok) known_disks_.push_back({d.position, d.radius, l.file, l.line, path});
    s.disks.push_back(std::move(d));
  });
}

/// A diameter below 1e-100 m has an area (d^2) that underflows, so a disk of zero mass: false
/// (reported) for such a d_min.
bool Reader::check_small_diameter(const toml::table& t, const std::string& path, const char* key,
                                  Real d) {
  if (d >= 1e-100) return true;
  error_at(*t.get(key), join_path(path, key),
           "must be >= 1e-100 m (got " + detail::format_real(d) +
               "): a smaller disk's area underflows to zero mass");
  return false;
}

void Reader::read_generators(const toml::table& root, SceneSpec& s) {
  entries(root, "generate", [&](const toml::table& t, const std::string& path) {
    check_keys(
        t, path,
        {"box", "count", "d_min", "d_max", "distribution", "material", "seed", "max_attempts"});
    scenes::DiskGeneratorSpec g;
    g.line = loc_of(t.source()).line;
    if (require(t, "box", path)) {
      std::vector<Real> b;
      const std::string key = join_path(path, "box");
      if (numbers(*t.get("box"), key, 4, b, "an array of 4 numbers [x_min, x_max, y_min, y_max]")) {
        g.x_min = b[0], g.x_max = b[1], g.y_min = b[2], g.y_max = b[3];
        if (!(g.x_min < g.x_max) || !(g.y_min < g.y_max)) {
          error_at(*t.get("box"), key, "needs x_min < x_max and y_min < y_max");
        }
      }
    }
    const bool has_count =
        require(t, "count", path) && integer(t, "count", path, g.count, closed(0, kMaxDisks));
    const bool has_min = require(t, "d_min", path) && real(t, "d_min", path, g.d_min, gt(0)) &&
                         check_small_diameter(t, path, "d_min", g.d_min);
    // Before any memory is taken: more disks of d_min than the box's area holds never fit.
    if (has_count && has_min && g.x_min < g.x_max && g.y_min < g.y_max) {
      const double capacity =
          (g.x_max - g.x_min) * (g.y_max - g.y_min) / (kPi * 0.25 * g.d_min * g.d_min);
      if (static_cast<double>(g.count) > capacity)
        error_at(*t.get("count"), join_path(path, "count"),
                 "cannot fit: " + std::to_string(g.count) + " disks of d_min = " +
                     detail::format_real(g.d_min) + " m cover more than the box's " +
                     detail::format_real((g.x_max - g.x_min) * (g.y_max - g.y_min)) +
                     " m² (at most " + std::to_string(static_cast<long long>(capacity)) + ")");
    }
    if (t.contains("d_max")) {
      if (real(t, "d_max", path, g.d_max, gt(0)) && has_min && g.d_max < g.d_min) {
        error_at(*t.get("d_max"), join_path(path, "d_max"),
                 "must be >= d_min = " + detail::format_real(g.d_min) + " (got " +
                     detail::format_real(g.d_max) + ")");
      }
    } else {
      g.d_max = g.d_min;
    }
    choice(t, "distribution", path, g.distribution, {"uniform_volume", "uniform"});
    material_ref(t, path, g.material, true, &disk_users_);
    unsigned64(t, "seed", path, g.seed);
    integer32(t, "max_attempts", path, g.max_attempts, ge(1));
    s.disk_generators.push_back(std::move(g));
  });
}

void Reader::read_disk_files(const toml::table& root, SceneSpec& s) {
  entries(root, "disk_file", [&](const toml::table& t, const std::string& path) {
    check_keys(t, path, {"path", "material", "max_overlap"});
    scenes::DiskFileSpec f;
    f.line = loc_of(t.source()).line;
    if (real(t, "max_overlap", path, f.max_overlap) && (f.max_overlap < 0 || f.max_overlap >= 1))
      error_at(*t.get("max_overlap"), join_path(path, "max_overlap"),
               "must be in [0, 1) (a fraction of the smaller radius), got " +
                   detail::format_real(f.max_overlap));
    material_ref(t, path, f.material, false, nullptr);
    if (require(t, "path", path) && string(t, "path", path, f.path)) {
      fs::path p(f.path);
      if (p.is_relative()) p = base_dir_ / p;
      f.path = p.lexically_normal().string();
      std::error_code dir_ec;
      std::ifstream probe(f.path);
      if (fs::is_directory(f.path, dir_ec)) {  // an ifstream opens a folder and reads nothing
        error_at(*t.get("path"), join_path(path, "path"),
                 "'" + f.path + "' is a folder, not a disk file");
        disk_files_ok_ = false;
      } else if (!probe) {
        error_at(*t.get("path"), join_path(path, "path"), "cannot open disk file '" + f.path + "'");
        disk_files_ok_ = false;
      } else {
        probe.close();
        const std::size_t before = diags.size();
        read_disk_file(f, path, s);
        if (diags.size() != before) disk_files_ok_ = false;
      }
    } else {
      disk_files_ok_ = false;
    }
    s.disk_files.push_back(std::move(f));
  });
}

std::optional<double> parse_double(const std::string& s) {
  double v = 0;
  const char* end = s.data() + s.size();
  const char* begin = s.data();
  if (begin != end && *begin == '+') ++begin;
  const auto res = std::from_chars(begin, end, v);
  if (res.ec != std::errc() || res.ptr != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

void Reader::read_disk_file(const scenes::DiskFileSpec& f, const std::string& key, SceneSpec& s) {
  std::ifstream in(f.path);
  std::string text;
  int line_no = 0, errors = 0;
  auto bad = [&](std::string message) {
    if (errors++ < detail::kMaxListed) diags.push_back(Diagnostic{f.path, line_no, key, message});
  };
  while (std::getline(in, text)) {
    ++line_no;
    if (const auto hash = text.find('#'); hash != std::string::npos) text.resize(hash);
    std::istringstream is(text);
    std::vector<std::string> tokens;
    for (std::string tok; is >> tok;) tokens.push_back(tok);
    if (tokens.empty()) continue;
    if (tokens.size() < 3 || tokens.size() > 4) {
      bad("expected 'x y radius [material]', got " + std::to_string(tokens.size()) + " fields");
      continue;
    }
    Real v[3];
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      if (auto d = parse_double(tokens[k])) {
        v[k] = *d;
      } else {
        bad("'" + tokens[k] + "' is not a number (expected 'x y radius [material]')");
        ok = false;
      }
    }
    if (!ok) continue;
    if (!(v[2] > 0)) {
      bad("radius must be > 0 (got " + tokens[2] + ")");
      continue;
    }
    std::string material = f.material;
    if (tokens.size() == 4) {
      material = tokens[3];
      if (!material_names_.count(material)) {
        bad("unknown material '" + material + "'" + suggestion(material, material_names_));
        continue;
      }
    } else if (material.empty()) {
      bad("no material on this line and no default 'material' in [[disk_file]]");
      continue;
    }
    disk_users_.emplace(material, key);
    disk_user_locs_.emplace(material, Loc{f.path, line_no});
    known_disks_.push_back({Vec2(v[0], v[1]), v[2], f.path, line_no, key, f.max_overlap});
    ++file_disk_count_;
    scenes::DiskSpec disk;
    disk.position = Vec2(v[0], v[1]);
    disk.radius = v[2];
    disk.material = material;
    disk.line = line_no;
    s.file_disks.push_back(disk);
  }
  if (errors > detail::kMaxListed) {
    diags.push_back(
        Diagnostic{f.path, 0, key,
                   "... and " + std::to_string(errors - detail::kMaxListed) + " more bad lines"});
  }
}

void Reader::read_drive(const toml::table& wall, const std::string& wall_path,
                        std::string_view axis, scenes::AxisDriveSpec& out) {
  const std::string path = join_path(wall_path, axis);
  const toml::table* t = table(wall, axis, wall_path);
  if (!t) return;
  check_keys(*t, path, {"kind", "value", "ramp_time"});
  std::string kind = "fixed";
  if (choice(*t, "kind", path, kind, {"fixed", "velocity", "force", "pressure"})) {
    using K = scenes::AxisDriveSpec::Kind;
    out.kind = kind == "velocity"   ? K::velocity
               : kind == "force"    ? K::force
               : kind == "pressure" ? K::pressure
                                    : K::fixed;
  }
  real(*t, "value", path, out.value);
  real(*t, "ramp_time", path, out.ramp_time, ge(0));
}

void Reader::read_walls(const toml::table& root, SceneSpec& s) {
  std::map<std::string, int> names;
  int index = 0;
  entries(root, "walls", [&](const toml::table& t, const std::string& path) {
    using scenes::WallSpec;
    check_keys(t, path,
               {"name", "shape", "points", "normal", "material", "mass", "drive_x", "drive_y"});
    WallSpec w;
    const Loc l = loc_of(t.source());
    w.line = l.line;
    w.name = "wall_" + std::to_string(index++);
    if (string(t, "name", path, w.name) && w.name.empty()) {
      error_at(*t.get("name"), join_path(path, "name"), "must not be empty");
    }
    if (auto [it, fresh] = names.emplace(w.name, l.line); !fresh) {
      error(l, join_path(path, "name"),
            "duplicate wall name '" + w.name + "' (first used at line " +
                std::to_string(it->second) + ")");
    }
    std::string shape = "segment";
    const bool shape_ok =
        choice(t, "shape", path, shape, {"line", "segment", "polyline"}) || !t.contains("shape");
    w.shape = shape == "line"       ? WallSpec::Shape::line
              : shape == "polyline" ? WallSpec::Shape::polyline
                                    : WallSpec::Shape::segment;
    if (require(t, "points", path)) {
      const toml::node& n = *t.get("points");
      const std::string key = join_path(path, "points");
      const auto* a = n.as_array();
      if (!a) {
        error_at(n, key, "expected an array of points [[x, y], ...], got " + type_name(n));
      } else {
        bool ok = true;
        for (std::size_t k = 0; k < a->size(); ++k) {
          std::vector<Real> v;
          if (!numbers(*a->get(k), key + "." + std::to_string(k), 2, v,
                       "a point [x, y] of 2 numbers")) {
            ok = false;
            continue;
          }
          w.points.emplace_back(v[0], v[1]);
        }
        const std::size_t np = a->size();
        if (ok && shape_ok) {
          if (w.shape == WallSpec::Shape::line && np != 1) {
            error_at(
                n, key,
                "a 'line' wall needs exactly 1 point (a point on it), got " + std::to_string(np));
          } else if (w.shape == WallSpec::Shape::segment && np != 2) {
            error_at(n, key, "a 'segment' wall needs exactly 2 points, got " + std::to_string(np));
          } else if (w.shape == WallSpec::Shape::polyline && np < 2) {
            error_at(n, key,
                     "a 'polyline' wall needs at least 2 points, got " + std::to_string(np));
          }
        }
        if (ok && w.shape != WallSpec::Shape::line) {
          for (std::size_t k = 0; k + 1 < w.points.size(); ++k) {
            const Vec2 &p = w.points[k], &q = w.points[k + 1];
            if ((q - p).norm() <= 1e-12 * (1 + p.norm() + q.norm())) {
              error_at(n, key,
                       "degenerate segment: points " + std::to_string(k) + " and " +
                           std::to_string(k + 1) + " coincide");
            }
          }
        }
      }
    }
    if (t.contains("normal")) {
      if (w.shape != WallSpec::Shape::line) {
        error_at(*t.get("normal"), join_path(path, "normal"),
                 "only a 'line' wall has a normal (this wall is a '" + shape + "')");
      } else if (vec2(t, "normal", path, w.normal)) {
        if (w.normal.norm() == 0) {
          error_at(*t.get("normal"), join_path(path, "normal"), "must not be the zero vector");
          w.normal = Vec2(0, 1);
        } else {
          w.normal.normalize();
        }
      }
    }
    material_ref(t, path, w.material, true, &wall_users_);
    real(t, "mass", path, w.mass, gt(0));
    read_drive(t, path, "drive_x", w.drive_x);
    read_drive(t, path, "drive_y", w.drive_y);
    using K = scenes::AxisDriveSpec::Kind;
    for (auto [axis, d] : {std::pair{"drive_x", &w.drive_x}, std::pair{"drive_y", &w.drive_y}}) {
      if ((d->kind == K::force || d->kind == K::pressure) && !(w.mass > 0) && !t.contains("mass")) {
        error(l, join_path(path, "mass"),
              std::string("missing: a wall needs a mass > 0 when ") + axis + " is " +
                  (d->kind == K::force ? "'force'" : "'pressure'") + "-driven");
      }
      if (d->kind == K::pressure && w.shape == WallSpec::Shape::line) {
        error(l, join_path(join_path(path, axis), "kind"),
              "a 'pressure' drive needs a segment or polyline wall (a line has no length)");
      }
    }
    s.walls.push_back(std::move(w));
  });
}

void Reader::read_loads(const toml::table& root, SceneSpec& s) {
  std::int64_t total = static_cast<std::int64_t>(s.disks.size()) + file_disk_count_;
  for (const auto& g : s.disk_generators) total += g.count;
  entries(root, "loads", [&](const toml::table& t, const std::string& path) {
    check_keys(t, path, {"first", "last", "force", "torque"});
    scenes::DiskLoadSpec load;
    load.line = loc_of(t.source()).line;
    bool ok = require(t, "first", path) && integer(t, "first", path, load.first, ge(0));
    ok = require(t, "last", path) && integer(t, "last", path, load.last, ge(0)) && ok;
    vec2(t, "force", path, load.force);
    real(t, "torque", path, load.torque);
    if (ok && load.last < load.first) {
      error_at(*t.get("last"), join_path(path, "last"),
               "must be >= first = " + std::to_string(load.first) + " (got " +
                   std::to_string(load.last) + ")");
    } else if (ok && disk_files_ok_ && load.last >= total) {
      error_at(*t.get("last"), join_path(path, "last"),
               "disk range [" + std::to_string(load.first) + ", " + std::to_string(load.last) +
                   "] leaves the scene's disks [0, " + std::to_string(total) + ")");
    }
    s.loads.push_back(std::move(load));
  });
}

void Reader::read_solver(const toml::table& root, SceneSpec& s) {
  // A protocol ends by itself (at a strain, a settled state) or says what it needs of the
  // solver (the landslide: a duration): steps and duration are then a cap.
  bool protocol = false;
  for (const SceneSection& section : sections_) protocol = protocol || root.contains(section.name);
  const toml::table* t = table(root, "solver", "");
  if (!t) {
    if (!root.contains("solver") && !protocol)
      error(Loc{scene_, 0}, "solver", "missing: set solver.steps > 0 or solver.duration > 0");
    return;
  }
  const std::string path = "solver";
  check_keys(
      *t, path,
      {"dt", "theta", "steps", "duration", "method", "tolerance", "criterion", "residual_guard",
       "max_sweeps", "min_sweeps", "check_every", "order", "seed", "relaxation", "alert_distance",
       "kernel", "lost_disks", "detection_skin", "reorder_every"});
  auto& v = s.solver;
  real(*t, "dt", path, v.dt, gt(0));
  real(*t, "theta", path, v.theta, closed(0.5, 1));
  const bool steps_ok = integer(*t, "steps", path, v.steps, ge(0)) || !t->contains("steps");
  const bool duration_ok =
      real(*t, "duration", path, v.duration, ge(0)) || !t->contains("duration");
  if (steps_ok && duration_ok && v.steps == 0 && !(v.duration > 0) && !protocol) {
    error(loc_of(t->source()), path, "set steps > 0 or duration > 0 (the run has no length)");
  }
  if (std::string m; string(*t, "method", path, m)) {
    if (solver::find_method(m)) {
      v.method = m;
    } else {
      std::string list;
      for (const solver::MethodEntry& e : solver::kMethods)
        list += (list.empty() ? "\"" : ", \"") + std::string(e.name) + "\"";
      error_at(*t->get("method"), join_path(path, "method"),
               "unknown value \"" + m + "\" (expected one of " + list + ")");
    }
  }
  real(*t, "tolerance", path, v.tolerance, gt(0));
  choice(*t, "criterion", path, v.criterion, {"sum_n", "quad", "residual", "lmgc90"});
  if (v.method == "apgd") {
    // APGD stops on the contact-law residual only; NLGS's sweep options do not apply to it.
    if (t->contains("criterion") && v.criterion != "residual")
      error_at(*t->get("criterion"), join_path(path, "criterion"),
               "solver.method = \"apgd\" stops on the residual only (got \"" + v.criterion +
                   "\"): set criterion = \"residual\" or method = \"nlgs\"");
  }
  real(*t, "residual_guard", path, v.residual_guard, ge(0));
  const bool max_ok = integer32(*t, "max_sweeps", path, v.max_sweeps, ge(1));
  if (integer32(*t, "min_sweeps", path, v.min_sweeps, ge(1)) && v.min_sweeps > v.max_sweeps &&
      (max_ok || !t->contains("max_sweeps"))) {
    error_at(*t->get("min_sweeps"), join_path(path, "min_sweeps"),
             "must be <= max_sweeps = " + std::to_string(v.max_sweeps) + " (got " +
                 std::to_string(v.min_sweeps) + ")");
  }
  integer32(*t, "check_every", path, v.check_every, ge(1));
  choice(*t, "order", path, v.order, {"fixed", "shuffled"});
  unsigned64(*t, "seed", path, v.seed);
  real(*t, "relaxation", path, v.relaxation, open_interval(0, 2));
  real(*t, "alert_distance", path, v.alert_distance);
  choice(*t, "kernel", path, v.kernel, {"auto", "full"});
  choice(*t, "lost_disks", path, v.lost_disks, {"stop", "ignore"});
  if (v.method == "apgd") {
    // NLGS's sweep settings that would change what an APGD run means (the residual guard,
    // with criterion "residual", is unused by either method).
    const bool shuffled = v.order == "shuffled", relaxed = v.relaxation != 1.0,
               full = v.kernel == "full";
    for (const auto& [key, bad] : {std::pair{"order", shuffled}, std::pair{"relaxation", relaxed},
                                   std::pair{"kernel", full}})
      if (bad && t->contains(key))
        error_at(*t->get(key), join_path(path, key),
                 "is a setting of NLGS's sweeps; solver.method = \"apgd\" has none: remove it "
                 "or set method = \"nlgs\"");
  }
  real(*t, "detection_skin", path, v.detection_skin);
  integer(*t, "reorder_every", path, v.reorder_every, ge(-1));
}

void Reader::read_misc(const toml::table& root, SceneSpec& s) {
  string(root, "title", "", s.title);
  vec2(root, "gravity", "", s.gravity);
  if (const toml::table* t = table(root, "periodic", "")) {
    check_keys(*t, "periodic", {"x_min", "x_max"});
    const bool a =
        require(*t, "x_min", "periodic") && real(*t, "x_min", "periodic", s.periodic.x_min);
    const bool b =
        require(*t, "x_max", "periodic") && real(*t, "x_max", "periodic", s.periodic.x_max);
    if (a && b) {
      if (s.periodic.x_min < s.periodic.x_max) {
        s.periodic.enabled = true;
      } else {
        error_at(*t->get("x_max"), "periodic.x_max",
                 "must be > x_min = " + detail::format_real(s.periodic.x_min) + " (got " +
                     detail::format_real(s.periodic.x_max) + ")");
      }
    }
  }
  if (const toml::table* t = table(root, "bonds", "")) {
    check_keys(*t, "bonds", {"create", "at_step"});
    boolean(*t, "create", "bonds", s.bonds.enabled);
    if (integer(*t, "at_step", "bonds", s.bonds.at_step, ge(0)) && s.solver.steps > 0 &&
        s.bonds.at_step > s.solver.steps) {
      error_at(*t->get("at_step"), "bonds.at_step",
               "is after the last step (solver.steps = " + std::to_string(s.solver.steps) + ")");
    }
  }
  if (const toml::table* t = table(root, "parallel", "")) {
    check_keys(*t, "parallel", {"imbalance_threshold", "check_every"});
    real(*t, "imbalance_threshold", "parallel", s.parallel.imbalance_threshold, ge(1.0));
    integer(*t, "check_every", "parallel", s.parallel.check_every, ge(1));
  }
  if (const toml::table* t = table(root, "output", "")) {
    const std::string path = "output";
    check_keys(*t, path,
               {"file", "frame_every", "contacts_every", "contacts_average", "observables_every",
                "progress_seconds"});
    if (string(*t, "file", path, s.output.file)) {
      if (s.output.file.empty()) {
        error_at(*t->get("file"), "output.file", "must not be empty");
      } else if (const fs::path f(s.output.file); f.is_absolute() || f.has_parent_path() ||
                                                  f.filename() != f || f == "." || f == "..") {
        // The run writes into the -o folder only (its .tmp, lock and checkpoints live there).
        error_at(*t->get("file"), "output.file",
                 "must be a file name inside the output folder (talus run -o DIR), without "
                 "folders, got '" +
                     s.output.file + "'");
      }
    }
    integer(*t, "frame_every", path, s.output.frame_every, ge(0));
    integer(*t, "contacts_every", path, s.output.contacts_every, ge(0));
    real(*t, "contacts_average", path, s.output.contacts_average, ge(0));
    integer(*t, "observables_every", path, s.output.observables_every, ge(1));
    real(*t, "progress_seconds", path, s.output.progress_seconds, ge(0));
  }
}

// ---- the protocols' sections ---------------------------------------------------------------

/// The schema helpers on one protocol section, for its parser.
class TableSectionReader final : public SectionReader {
 public:
  TableSectionReader(Reader& reader, const toml::table& root, const toml::table& table,
                     std::string path)
      : r_(reader), root_(root), t_(table), path_(std::move(path)) {}

  const std::string& path() const override { return path_; }
  int line() const override { return loc_of(t_.source()).line; }
  void check_keys(std::initializer_list<std::string_view> allowed) override {
    r_.check_keys(t_, path_, allowed);
  }
  bool has(std::string_view key) const override { return t_.contains(key); }
  bool require(std::string_view key) override { return r_.require(t_, key, path_); }
  bool real(std::string_view key, Real& out, const Range& range) override {
    return r_.real(t_, key, path_, out, range);
  }
  bool integer(std::string_view key, std::int64_t& out, const Range& range) override {
    return r_.integer(t_, key, path_, out, range);
  }
  bool integer32(std::string_view key, int& out, const Range& range) override {
    return r_.integer32(t_, key, path_, out, range);
  }
  bool unsigned64(std::string_view key, std::uint64_t& out) override {
    return r_.unsigned64(t_, key, path_, out);
  }
  bool boolean(std::string_view key, bool& out) override { return r_.boolean(t_, key, path_, out); }
  bool string(std::string_view key, std::string& out) override {
    return r_.string(t_, key, path_, out);
  }
  bool choice(std::string_view key, std::string& out,
              std::initializer_list<std::string_view> options) override {
    return r_.choice(t_, key, path_, out, options);
  }
  bool numbers(std::string_view key, std::size_t count, std::vector<Real>& out,
               const char* what) override {
    const toml::node* n = t_.get(key);
    if (!n) return false;
    return r_.numbers(*n, join_path(path_, key), count, out, what);
  }
  void error(std::string_view key, std::string message) override {
    if (const toml::node* n = t_.get(key))
      r_.error_at(*n, join_path(path_, key), std::move(message));
    else
      r_.error_at(t_, join_path(path_, key), std::move(message));
  }
  std::unique_ptr<SectionReader> table(std::string_view key) override {
    const toml::node* n = t_.get(key);
    if (!n) return nullptr;
    if (!n->is_table()) {
      r_.error_at(*n, join_path(path_, key), "must be a table");
      return nullptr;
    }
    return std::make_unique<TableSectionReader>(r_, root_, *n->as_table(), join_path(path_, key));
  }
  std::vector<std::string> keys() const override {
    std::vector<std::string> out;
    for (const auto& [k, v] : t_) out.emplace_back(k.str());
    return out;
  }
  void error_here(std::string message) override { r_.error_at(t_, path_, std::move(message)); }
  bool root_has(std::string_view key) const override { return root_.contains(key); }
  bool root_is_table(std::string_view key) const override {
    const toml::node* n = root_.get(key);
    return n && n->is_table();
  }
  void error_at_root(std::string_view root_key, std::string key, std::string message) override {
    if (const toml::node* n = root_.get(root_key))
      r_.error_at(*n, std::move(key), std::move(message));
    else
      r_.error_at(root_, std::move(key), std::move(message));
  }
  bool disk_material(std::string& out) override { return r_.disk_material_ref(t_, path_, out); }
  bool material_name(std::string_view key, std::string& out) override {
    if (!string(key, out)) return false;
    if (r_.known_material(out)) return true;
    error(key, "unknown material '" + out + "'" + r_.material_suggestion(out));
    out.clear();
    return false;
  }
  void need_law(const std::string& a, const std::string& b, const std::string& user_a,
                const std::string& user_b) override {
    r_.section_law_needs.push_back({a, b, user_a, user_b, loc_of(t_.source())});
  }
  bool diameter(std::string_view key, Real& out) override {
    return real(key, out, gt(0)) &&
           r_.check_small_diameter(t_, path_, std::string(key).c_str(), out);
  }

 private:
  Reader& r_;
  const toml::table& root_;
  const toml::table& t_;
  std::string path_;
};

void Reader::read_protocol_sections(const toml::table& root, SceneSpec& s) {
  // "[biaxial] or [shear]": the sections a scene chooses its one test (or its one
  // preparation) from.
  const auto names = [&](bool preparation) {
    std::vector<std::string> all;
    for (const SceneSection& section : sections_)
      if (section.preparation == preparation) all.push_back(section.name);
    std::string out;
    for (std::size_t k = 0; k < all.size(); ++k)
      out += (k == 0 ? "" : k + 1 == all.size() ? " or " : ", ") + ("[" + all[k] + "]");
    return std::pair(out, all.size());
  };
  bool have[2] = {false, false};  // a test, a preparation
  for (const SceneSection& section : sections_) {
    const toml::table* t = table(root, section.name, "");
    if (!t) continue;
    bool& seen = have[section.preparation ? 1 : 0];
    if (seen) {
      const auto [list, count] = names(section.preparation);
      error_at(*t, section.name,
               std::string(section.preparation ? "a scene makes one preparation: "
                                               : "a scene has one test: ") +
                   list + (count == 2 ? ", not both" : ", only one of them"));
    }
    seen = true;
    TableSectionReader reader(*this, root, *t, section.name);
    std::shared_ptr<scenes::ProtocolSection> spec = section.parse(reader, s);
    if (!spec) continue;
    spec->name = section.name;
    spec->line = reader.line();
    s.protocol_sections.push_back(std::move(spec));
  }
}

void Reader::check_law_coverage(const SceneSpec& s) {
  std::set<std::pair<std::string, std::string>> laws;
  for (const auto& l : s.pair_laws) laws.insert(std::minmax(l.material_a, l.material_b));
  auto need = [&](const std::string& a, const std::string& b, const std::string& user_a,
                  const std::string& user_b, const Loc& where) {
    if (laws.count(std::minmax(a, b))) return;
    error(where, "laws",
          "no [[laws]] entry for the materials '" + a + "' and '" + b + "' (used together by " +
              user_a + (user_a == user_b ? "" : " and " + user_b) + "); add [[laws]] a = \"" + a +
              "\" b = \"" + b + "\"");
    laws.insert(std::minmax(a, b));  // once per pair
  };
  for (auto i = disk_users_.begin(); i != disk_users_.end(); ++i) {
    for (auto j = i; j != disk_users_.end(); ++j) {
      need(i->first, j->first, i->second, j->second, disk_user_locs_[j->first]);
    }
  }
  for (const LawNeed& n : section_law_needs) need(n.a, n.b, n.user_a, n.user_b, n.where);
  for (const auto& [dm, duser] : disk_users_) {
    for (std::size_t w = 0; w < s.walls.size(); ++w) {
      const auto& wall = s.walls[w];
      if (wall.material.empty()) continue;
      need(dm, wall.material, duser, "walls." + std::to_string(w),
           Loc{wall.line > 0 ? scene_ : std::string(kSetFile), wall.line});
    }
  }
}

SceneSpec Reader::read(const toml::table& root) {
  SceneSpec s;
  s.source_file = scene_;
  std::vector<std::string_view> keys = {
      "title", "materials", "laws",    "disks",  "generate", "disk_file", "walls",
      "loads", "periodic",  "gravity", "solver", "bonds",    "parallel",  "output"};
  for (const SceneSection& section : sections_) keys.push_back(section.name);
  check_keys(root, "", keys);
  read_materials(root, s);
  read_laws(root, s);
  read_disks(root, s);
  read_generators(root, s);
  read_disk_files(root, s);
  read_walls(root, s);
  read_loads(root, s);
  read_solver(root, s);
  read_misc(root, s);
  read_protocol_sections(root, s);
  check_law_coverage(s);
  detail::check_geometry(s, known_disks_, diags);
  return s;
}

SceneSpec read_table(toml::table root, const std::string& name, const fs::path& base_dir,
                     const std::vector<std::string>& overrides,
                     const std::vector<SceneSection>& sections) {
  Reader reader(name, base_dir, sections);
  for (const std::string& o : overrides) reader.apply_override(root, o);
  SceneSpec spec = reader.read(root);
  if (!reader.diags.empty()) throw InputError(std::move(reader.diags));
  spec.resolved_text = detail::emit_scene_toml(spec);
  return spec;
}

SceneSpec read_text(const std::string& text, const std::string& name, const fs::path& base_dir,
                    const std::vector<std::string>& overrides,
                    const std::vector<SceneSection>& sections) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw InputError({Diagnostic{name, static_cast<int>(e.source().begin.line), "",
                                 "TOML syntax error: " + std::string(e.description())}});
  }
  return read_table(std::move(root), name, base_dir, overrides, sections);
}

}  // namespace

bool Range::contains(double v) const {
  if (lo && !(lo_open ? v > *lo : v >= *lo)) return false;
  if (hi && !(hi_open ? v < *hi : v <= *hi)) return false;
  return true;
}

std::string Range::describe() const {
  const auto format_real = format_number;
  if (lo && hi) {
    return std::string("in ") + (lo_open ? "(" : "[") + format_real(*lo) + ", " + format_real(*hi) +
           (hi_open ? ")" : "]");
  }
  if (lo) return (lo_open ? "> " : ">= ") + format_real(*lo);
  if (hi) return (hi_open ? "< " : "<= ") + format_real(*hi);
  return "a number";
}

scenes::SceneSpec read_scene(const std::string& path, const std::vector<std::string>& overrides,
                             const std::vector<SceneSection>& sections) {
  std::error_code dir_ec;
  if (fs::is_directory(path, dir_ec)) {
    throw InputError({Diagnostic{path, 0, "", "'" + path + "' is a folder, not a scene file"}});
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::error_code ec;
    const bool exists = fs::exists(path, ec);
    throw InputError({Diagnostic{path, 0, "",
                                 std::string("cannot open scene file '") + path + "'" +
                                     (exists ? " (permission denied?)" : " (no such file)")}});
  }
  std::ostringstream os;
  os << in.rdbuf();
  return read_text(os.str(), path, fs::path(path).parent_path(), overrides, sections);
}

scenes::SceneSpec read_scene_string(const std::string& text, const std::string& name,
                                    const std::vector<std::string>& overrides,
                                    const std::vector<SceneSection>& sections) {
  const std::string file = name.empty() ? std::string("<string>") : name;
  return read_text(text, file, fs::path(file).parent_path(), overrides, sections);
}

}  // namespace talus::io
