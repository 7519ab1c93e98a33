// The scene reader's schema helpers for a section that another module reads itself: a
// protocol's own section ([biaxial], [shear]) is parsed and validated by its protocol's files
// (protocols/registry.hpp lists them), through a SectionReader that the scene reader hands it.
// The messages are the reader's own (file, line, key; unknown keys with a suggestion), and
// every problem goes into the scene's one InputError with the rest.
//
// Not collective; no MPI. Units: whatever the section's keys are (SI).
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "talus/core/types.hpp"
#include "talus/scenes/scene_spec.hpp"

namespace talus::io {

/// An allowed interval of numbers (open or closed at either end, or unbounded).
struct Range {
  std::optional<double> lo, hi;
  bool lo_open = false, hi_open = false;
  bool contains(double v) const;
  /// "in [a, b)", "> a", ... as the messages say it.
  std::string describe() const;
};
inline Range any() {
  return {};
}
inline Range gt(double v) {
  return {v, std::nullopt, true, false};
}
inline Range ge(double v) {
  return {v, std::nullopt, false, false};
}
inline Range closed(double a, double b) {
  return {a, b, false, false};
}
inline Range open_interval(double a, double b) {
  return {a, b, true, true};
}

/// One table of the scene (a section), read against its schema. Each reading function returns
/// true when the key is present and valid (and sets `out`), false when it is absent (nothing
/// reported) or invalid (reported). Keys are the section's own ("pressure"); messages name
/// them in full ("biaxial.pressure").
class SectionReader {
 public:
  virtual ~SectionReader() = default;
  /// The section's name ("biaxial"), the key prefix of its messages.
  virtual const std::string& path() const = 0;
  /// The line of the section's header in the scene file (0 when made by --set).
  virtual int line() const = 0;

  /// Reports every key not in `allowed`, with the closest allowed one as a suggestion.
  virtual void check_keys(std::initializer_list<std::string_view> allowed) = 0;
  virtual bool has(std::string_view key) const = 0;
  /// Reports "missing required key" when absent.
  virtual bool require(std::string_view key) = 0;
  virtual bool real(std::string_view key, Real& out, const Range& range = any()) = 0;
  virtual bool integer(std::string_view key, std::int64_t& out, const Range& range = any()) = 0;
  virtual bool integer32(std::string_view key, int& out, const Range& range = any()) = 0;
  virtual bool unsigned64(std::string_view key, std::uint64_t& out) = 0;
  virtual bool boolean(std::string_view key, bool& out) = 0;
  virtual bool string(std::string_view key, std::string& out) = 0;
  virtual bool choice(std::string_view key, std::string& out,
                      std::initializer_list<std::string_view> options) = 0;
  /// An array of exactly `count` finite numbers (count 0: of any non-empty length); `what`
  /// describes it in the message ("an array of 2 numbers [from, to]").
  virtual bool numbers(std::string_view key, std::size_t count, std::vector<Real>& out,
                       const char* what) = 0;

  /// The sub-table `key` ("[slope.layers]") as a reader of its own (messages "slope.layers.x"),
  /// or nullptr when it is absent (nothing reported) or not a table (reported).
  virtual std::unique_ptr<SectionReader> table(std::string_view key) = 0;
  /// The section's keys, in key order.
  virtual std::vector<std::string> keys() const = 0;

  /// A problem with a key of the section, at its line (at the section's when it is absent).
  virtual void error(std::string_view key, std::string message) = 0;
  /// A problem with the section as a whole, at its header (key: the section's name).
  virtual void error_here(std::string message) = 0;
  /// Whether the scene has a top-level key (another section, e.g. "sample"), and whether it
  /// is a table.
  virtual bool root_has(std::string_view key) const = 0;
  virtual bool root_is_table(std::string_view key) const = 0;
  /// A problem reported at a top-level key's line, under the key path `key` (e.g. at
  /// "sample", key "sample.periodic").
  virtual void error_at_root(std::string_view root_key, std::string key, std::string message) = 0;

  /// The section's `material` key, resolved as for [[disks]] and [[generate]]: a defined
  /// material (unknown names get the closest one as a suggestion), the only material when the
  /// scene has one and the key is absent; required otherwise. The disks it gives count among
  /// the scene's disk materials for the [[laws]] coverage check (a law with themselves).
  virtual bool disk_material(std::string& out) = 0;
  /// A key naming a defined material (with a suggestion when unknown); `out` cleared when not.
  virtual bool material_name(std::string_view key, std::string& out) = 0;
  /// A [[laws]] entry for materials a and b is needed (used together by user_a and user_b):
  /// checked with the scene's other law needs, after every section is read.
  virtual void need_law(const std::string& a, const std::string& b, const std::string& user_a,
                        const std::string& user_b) = 0;
  /// A diameter (m): > 0 and >= 1e-100 (a smaller disk's area underflows to zero mass).
  virtual bool diameter(std::string_view key, Real& out) = 0;
};

/// The largest disk count a [[generate]] or a prepared sample may ask for: about 4.7 KiB per
/// disk, so 10^8 disks are about 470 GB (docs/input.md).
constexpr double kMaxDisks = 1e8;

/// A section that a protocol reads: its top-level name, its kind and its parser. The parser
/// validates the section through the reader (the scene read so far, with the sections before it
/// in the registry's table, is `scene`) and returns what it resolved; the reader stores it in
/// SceneSpec::protocol_sections and writes its resolved_toml() into the resolved scene. A scene has
/// at most one test section (it runs one test) and at most one preparation section ([sample],
/// [slope]); a second of either kind is reported.
struct SceneSection {
  std::string name;
  bool preparation = false;  ///< made by `talus prepare` (a prepared slope), not a test
  std::function<std::shared_ptr<scenes::ProtocolSection>(SectionReader& reader,
                                                         const scenes::SceneSpec& scene)>
      parse;
};

/// Values as the resolved scene writes them (shortest round-trip reals, quoted strings).
std::string toml_real(Real v);
std::string toml_string(const std::string& s);
std::string toml_integer(std::int64_t v);
std::string toml_bool(bool v);

}  // namespace talus::io
