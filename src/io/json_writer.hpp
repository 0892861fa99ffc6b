#pragma once
// The JSON of flexdem's result files (result.json, summary.json, weibull.json): one object, one
// key per line with a two-space indent, the keys in the order they are added, each number in the
// format its key asks for (significant digits, or fixed decimals for wall times). Scripts read
// these files (the plot scripts with json.load, scripts/golden-check its "state_hash" line with
// sed), so a file keeps its bytes as long as its keys and formats stay.
//
//   io::JsonObject j;
//   j.real("E_Pa", E, 10).fixed("wall_time_s", wall, 3).text("state_hash", hash);
//   write_text_atomic(dir + "/result.json", j.str());
#include <concepts>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace flexdem::io {

/// `v` with `digits` significant digits, or null when it is not finite (JSON has no NaN).
std::string json_number(double v, int digits);
/// [a, b, ...], each with `digits` significant digits.
std::string json_reals(const std::vector<double>& v, int digits);
/// A JSON string: `s` quoted, with quotes, backslashes and control characters escaped.
std::string json_string(std::string_view s);

class JsonObject {
 public:
  /// A value already written as JSON (an array of arrays, null, a number formatted elsewhere).
  JsonObject& put(std::string_view key, std::string json);
  JsonObject& text(std::string_view key, std::string_view s) { return put(key, json_string(s)); }
  /// `v` with `digits` significant digits, as fmt writes "{:.{digits}g}" (nan and inf too).
  JsonObject& real(std::string_view key, double v, int digits);
  /// As real, but null when `v` is not finite: for values a run may be unable to compute.
  JsonObject& real_or_null(std::string_view key, double v, int digits) {
    return put(key, json_number(v, digits));
  }
  /// `v` with `decimals` digits after the point (times in seconds: "12.345").
  JsonObject& fixed(std::string_view key, double v, int decimals);
  template <std::integral T>
    requires(!std::same_as<T, bool>)
  JsonObject& integer(std::string_view key, T v) {
    return put(key, std::to_string(v));
  }
  JsonObject& boolean(std::string_view key, bool v) { return put(key, v ? "true" : "false"); }
  JsonObject& reals(std::string_view key, const std::vector<double>& v, int digits) {
    return put(key, json_reals(v, digits));
  }
  /// `o` as the value of `key`, on one line: {"a": 1, "b": 2}.
  JsonObject& object(std::string_view key, const JsonObject& o) { return put(key, o.inline_str()); }
  /// `o`'s keys after these.
  JsonObject& append(const JsonObject& o);

  /// The object as a file: "{\n  \"a\": 1,\n  \"b\": 2\n}\n".
  std::string str() const;
  /// The object on one line: {"a": 1, "b": 2}.
  std::string inline_str() const;

 private:
  std::vector<std::pair<std::string, std::string>> entries_;  // key, value as JSON
};

}  // namespace flexdem::io
