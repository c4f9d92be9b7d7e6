#pragma once
// Little-endian encoding and bounded decoding of MCAP record fields (internal to ls_record).
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>

namespace ls::record::detail {

inline void putU8(std::string& s, std::uint8_t v) { s.push_back(static_cast<char>(v)); }
template <class T>
inline void putLe(std::string& s, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    s.push_back(static_cast<char>(static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i))));
  }
}
inline void putStr(std::string& s, std::string_view v) {
  putLe<std::uint32_t>(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
inline void putMap(std::string& s, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    putStr(body, k);
    putStr(body, v);
  }
  putStr(s, body);
}
/// opcode + u64 length + content.
inline std::string recordOf(std::uint8_t op, const std::string& content) {
  std::string r;
  r.reserve(9 + content.size());
  putU8(r, op);
  putLe<std::uint64_t>(r, content.size());
  r.append(content);
  return r;
}

/// A bounded cursor over untrusted bytes: every get checks the remaining size and sets ok=false
/// (and returns 0 / empty) instead of reading past the end.
class Cursor {
 public:
  Cursor(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  bool ok() const { return ok_; }
  std::size_t left() const { return n_ - pos_; }
  std::size_t pos() const { return pos_; }
  template <class T>
  T get() {
    if (!ok_ || left() < sizeof(T)) {
      ok_ = false;
      return T{};
    }
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<std::uint64_t>(p_[pos_ + i]) << (8 * i);
    pos_ += sizeof(T);
    return static_cast<T>(v);
  }
  std::string_view bytes(std::uint64_t len) {
    if (!ok_ || left() < len) {
      ok_ = false;
      return {};
    }
    std::string_view v(reinterpret_cast<const char*>(p_ + pos_), static_cast<std::size_t>(len));
    pos_ += static_cast<std::size_t>(len);
    return v;
  }
  std::string str() { return std::string(bytes(get<std::uint32_t>())); }
  std::map<std::string, std::string> strMap() {
    std::map<std::string, std::string> m;
    const std::string_view body = bytes(get<std::uint32_t>());
    Cursor c(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
    while (c.ok() && c.left() > 0) {  // bounded: every entry consumes >= 8 bytes
      std::string k = c.str();
      std::string v = c.str();
      if (c.ok()) m.emplace(std::move(k), std::move(v));
    }
    if (!c.ok()) ok_ = false;
    return m;
  }
  /// An MCAP Map<uint16, uint64> (channel id -> count or offset): a body of whole 10-byte
  /// entries, else ok() turns false.
  std::map<std::uint16_t, std::uint64_t> u16u64Map() {
    std::map<std::uint16_t, std::uint64_t> m;
    const std::string_view body = bytes(get<std::uint32_t>());
    Cursor c(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
    while (c.ok() && c.left() >= 10) {
      const auto key = c.get<std::uint16_t>();
      m[key] = c.get<std::uint64_t>();
    }
    if (!c.ok() || c.left() != 0) ok_ = false;
    return m;
  }
  const std::uint8_t* here() const { return p_ + pos_; }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace ls::record::detail
