// A flat binary archive for checkpoints: one function per class lists the fields of its state
// once, and the same function saves and loads them (`ar(a, b, c)` writes when saving, reads
// back in the same order when loading). Section tags (`ar.tag("simulation")`) make a checkpoint
// of another layout fail with a message that names the section instead of loading garbage.
// Plain bytes in this machine's representation: a checkpoint is read back by the same build
// on the same kind of machine (the checkpoint file records the build; io/checkpoint.hpp).
#pragma once

#include <cstdint>
#include <cstring>
#include <deque>
#include <string>
#include <type_traits>
#include <vector>

#include "talus/core/error.hpp"
#include "talus/core/types.hpp"

namespace talus::core {

class Archive {
 public:
  /// An empty archive that saves.
  Archive() = default;
  /// An archive that loads from `bytes`.
  explicit Archive(std::vector<char> bytes) : buf_(std::move(bytes)), loading_(true) {}

  bool loading() const { return loading_; }
  const std::vector<char>& bytes() const { return buf_; }
  /// Loading: every byte was read (a shorter layout than the file's is an error too).
  bool at_end() const { return pos_ == buf_.size(); }

  /// Saves, or checks on loading, a section name.
  void tag(const std::string& name) {
    std::string s = name;
    io(s);
    if (loading_ && s != name)
      throw RuntimeError("checkpoint: section '" + name + "' expected, found '" + printable(s) +
                         "' (a checkpoint of another talus version or scene)");
  }

  template <class... T>
  void operator()(T&... xs) {
    (io(xs), ...);
  }

  template <class T>
  std::enable_if_t<std::is_arithmetic_v<T> || std::is_enum_v<T>> io(T& x) {
    raw(&x, sizeof(T));
  }
  void io(Vec2& v) { raw(v.data(), 2 * sizeof(Real)); }
  void io(std::string& s) {
    std::uint64_t n = s.size();
    io(n);
    if (loading_) {
      need(n);
      s.assign(buf_.data() + pos_, static_cast<std::size_t>(n));
      pos_ += static_cast<std::size_t>(n);
    } else {
      buf_.insert(buf_.end(), s.begin(), s.end());
    }
  }
  template <class T>
  void io(std::vector<T>& v) {
    std::uint64_t n = v.size();
    io(n);
    if (loading_) {
      need(n);  // at least one byte per element: a corrupt count fails here, not in resize
      v.resize(static_cast<std::size_t>(n));
    }
    if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
      if (n > 0) raw(v.data(), static_cast<std::size_t>(n) * sizeof(T));
    } else {
      for (auto& x : v) io(x);
    }
  }
  template <class T>
  void io(std::deque<T>& d) {
    std::vector<T> v(d.begin(), d.end());
    io(v);
    if (loading_) d.assign(v.begin(), v.end());
  }
  /// Loading: at least n more bytes must remain (a corrupt count fails here, not in an
  /// allocation). Saving: nothing.
  void expect(std::uint64_t n) const {
    if (loading_) need(n);
  }

  /// Any class with a `checkpoint(Archive&)` member.
  template <class T>
  auto io(T& x) -> decltype(x.checkpoint(*this), void()) {
    x.checkpoint(*this);
  }

 private:
  void need(std::uint64_t n) const {
    if (n > buf_.size() - pos_)
      throw RuntimeError("checkpoint: the state ends early (truncated or of another layout)");
  }
  void raw(void* p, std::size_t n) {
    if (loading_) {
      need(n);
      std::memcpy(p, buf_.data() + pos_, n);
      pos_ += n;
    } else {
      const char* c = static_cast<const char*>(p);
      buf_.insert(buf_.end(), c, c + n);
    }
  }
  static std::string printable(const std::string& s) {
    std::string out;
    for (char c : s.substr(0, 40)) out += (c >= 32 && c < 127) ? c : '?';
    return out;
  }

  std::vector<char> buf_;
  std::size_t pos_ = 0;
  bool loading_ = false;
};

/// 64-bit FNV-1a of a byte range (checkpoint integrity, not security).
inline std::uint64_t fnv1a(const void* data, std::size_t n,
                           std::uint64_t h = 0xcbf29ce484222325ull) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < n; ++k) {
    h ^= p[k];
    h *= 0x100000001b3ull;
  }
  return h;
}

}  // namespace talus::core
