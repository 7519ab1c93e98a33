#include "talus/core/json.hpp"

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace talus::core {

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

Json Json::object() {
  Json j;
  j.kind_ = Kind::object;
  return j;
}

Json Json::array() {
  Json j;
  j.kind_ = Kind::array;
  return j;
}

Json Json::numbers(std::initializer_list<double> values) {
  Json j = array();
  for (double v : values) j.push(v);
  return j;
}

Json& Json::set(const std::string& key, Json value) {
  if (kind_ != Kind::object) throw std::logic_error("Json::set on a value that is not an object");
  if (find(key)) throw std::logic_error("Json::set: the key \"" + key + "\" is set twice");
  keys_.push_back(key);
  items_.push_back(std::move(value));
  return *this;
}

Json& Json::append(Json other) {
  if (other.kind_ != Kind::object)
    throw std::logic_error("Json::append of a value that is not an object");
  for (std::size_t k = 0; k < other.keys_.size(); ++k)
    set(other.keys_[k], std::move(other.items_[k]));
  return *this;
}

Json& Json::push(Json value) {
  if (kind_ != Kind::array) throw std::logic_error("Json::push on a value that is not an array");
  items_.push_back(std::move(value));
  return *this;
}

const Json* Json::find(const std::string& key) const {
  for (std::size_t k = 0; k < keys_.size(); ++k)
    if (keys_[k] == key) return &items_[k];
  return nullptr;
}

void Json::write(std::string& out) const {
  switch (kind_) {
    case Kind::null:
      out += "null";
      break;
    case Kind::boolean:
      out += b_ ? "true" : "false";
      break;
    case Kind::integer:
      out += std::to_string(i_);
      break;
    case Kind::number:
      out += json_number(d_);
      break;
    case Kind::string:
      out += json_string(s_);
      break;
    case Kind::array:
      out += '[';
      for (std::size_t k = 0; k < items_.size(); ++k) {
        if (k) out += ", ";
        items_[k].write(out);
      }
      out += ']';
      break;
    case Kind::object:
      out += '{';
      for (std::size_t k = 0; k < items_.size(); ++k) {
        if (k) out += ", ";
        out += json_string(keys_[k]);
        out += ": ";
        items_[k].write(out);
      }
      out += '}';
      break;
  }
}

std::string Json::compact() const {
  std::string out;
  write(out);
  return out;
}

std::string Json::document() const {
  if (kind_ != Kind::object) return compact() + "\n";
  std::string out = "{";
  for (std::size_t k = 0; k < items_.size(); ++k) {
    out += k ? ",\n  " : "\n  ";
    out += json_string(keys_[k]);
    out += ": ";
    items_[k].write(out);
  }
  out += items_.empty() ? "}\n" : "\n}\n";
  return out;
}

}  // namespace talus::core
