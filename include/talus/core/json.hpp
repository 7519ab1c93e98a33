// A small ordered JSON value for the files talus writes as JSON (the run summaries
// <stem>.summary.json): objects keep their keys in the order they were set, numbers are
// written with 17 significant digits (a non-finite number as null), integers as integers.
// document() is the summaries' layout: the top-level object one key per line, every value on
// that line in compact form ({"a": 1, "b": [1, 2]}).
#pragma once

#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace talus::core {

class Json {
 public:
  Json() = default;  ///< null
  Json(std::nullptr_t) {}
  Json(bool b) : kind_(Kind::boolean), b_(b) {}
  template <class T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>, int> = 0>
  Json(T v) : kind_(Kind::integer), i_(static_cast<std::int64_t>(v)) {}
  template <class T, std::enable_if_t<std::is_floating_point_v<T>, int> = 0>
  Json(T v) : kind_(Kind::number), d_(static_cast<double>(v)) {}
  Json(const char* s) : kind_(Kind::string), s_(s) {}
  Json(std::string s) : kind_(Kind::string), s_(std::move(s)) {}

  static Json object();
  static Json array();
  /// An array of numbers.
  static Json numbers(std::initializer_list<double> values);

  /// Object: appends the key (a key set twice is an error: std::logic_error).
  Json& set(const std::string& key, Json value);
  /// Object: appends every key of the object `other`, in its order (as set() does).
  Json& append(Json other);
  /// Array: appends the value.
  Json& push(Json value);

  bool is_null() const { return kind_ == Kind::null; }
  /// Object: the value of `key`, or nullptr.
  const Json* find(const std::string& key) const;

  /// The value on one line: {"a": 1, "b": [1, 2]}.
  std::string compact() const;
  /// An object as a file: "{\n  \"a\": ...,\n  \"b\": ...\n}\n" (values compact).
  std::string document() const;

 private:
  enum class Kind { null, boolean, integer, number, string, array, object };
  void write(std::string& out) const;
  Kind kind_ = Kind::null;
  bool b_ = false;
  std::int64_t i_ = 0;
  double d_ = 0;
  std::string s_;
  std::vector<std::string> keys_;  ///< object keys, in order
  std::vector<Json> items_;        ///< object values or array items
};

/// A JSON number's text: 17 significant digits, "null" when not finite.
std::string json_number(double v);
/// A JSON string literal (quotes, backslashes and control characters escaped).
std::string json_string(const std::string& s);

}  // namespace talus::core
