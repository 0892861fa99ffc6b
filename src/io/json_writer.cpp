#include "io/json_writer.hpp"

#include <cmath>

#include <fmt/format.h>

namespace flexdem::io {

std::string json_number(double v, int digits) {
  return std::isfinite(v) ? fmt::format("{:.{}g}", v, digits) : "null";
}

std::string json_reals(const std::vector<double>& v, int digits) {
  std::string s = "[";
  for (std::size_t k = 0; k < v.size(); ++k)
    s += fmt::format("{}{:.{}g}", k ? ", " : "", v[k], digits);
  return s + "]";
}

std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      out += fmt::format("\\u{:04x}", static_cast<unsigned>(ch));
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

JsonObject& JsonObject::put(std::string_view key, std::string json) {
  entries_.emplace_back(std::string(key), std::move(json));
  return *this;
}

JsonObject& JsonObject::real(std::string_view key, double v, int digits) {
  return put(key, fmt::format("{:.{}g}", v, digits));
}

JsonObject& JsonObject::fixed(std::string_view key, double v, int decimals) {
  return put(key, fmt::format("{:.{}f}", v, decimals));
}

JsonObject& JsonObject::append(const JsonObject& o) {
  entries_.insert(entries_.end(), o.entries_.begin(), o.entries_.end());
  return *this;
}

std::string JsonObject::str() const {
  if (entries_.empty()) return "{}\n";
  std::string s = "{\n";
  for (std::size_t k = 0; k < entries_.size(); ++k)
    s += fmt::format("{}  {}: {}", k ? ",\n" : "", json_string(entries_[k].first),
                     entries_[k].second);
  return s + "\n}\n";
}

std::string JsonObject::inline_str() const {
  std::string s = "{";
  for (std::size_t k = 0; k < entries_.size(); ++k)
    s += fmt::format("{}{}: {}", k ? ", " : "", json_string(entries_[k].first), entries_[k].second);
  return s + "}";
}

}  // namespace flexdem::io
