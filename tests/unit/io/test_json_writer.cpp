// The JSON of the result files (io/json_writer.hpp): one key per line in the order given, each
// number in its own format, null for what is not finite where asked, strings escaped, and nested
// objects on one line; the layout scripts/golden-check's sed expects of "state_hash".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "io/json_writer.hpp"

namespace flexdem::io {
namespace {

TEST(JsonWriter, writes_one_key_per_line_in_the_order_given) {
  JsonObject j;
  j.real("E_Pa", 1.234567890123e10, 10)
      .fixed("wall_time_s", 2.5, 3)
      .integer("steps", std::int64_t{1200})
      .integer("threads", std::size_t{2})
      .boolean("quasi_static", true)
      .text("state_hash", "00ff00ff00ff00ff");
  EXPECT_EQ(j.str(),
            "{\n  \"E_Pa\": 1.23456789e+10,\n  \"wall_time_s\": 2.500,\n  \"steps\": 1200,\n"
            "  \"threads\": 2,\n  \"quasi_static\": true,\n"
            "  \"state_hash\": \"00ff00ff00ff00ff\"\n}\n");
}

TEST(JsonWriter, null_only_where_asked_for_values_that_are_not_finite) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(json_number(nan, 10), "null");
  EXPECT_EQ(json_number(std::numeric_limits<double>::infinity(), 6), "null");
  EXPECT_EQ(json_number(0.1, 4), "0.1");
  JsonObject j;
  j.real_or_null("a", nan, 10).real("b", 3e-7, 6);
  EXPECT_EQ(j.str(), "{\n  \"a\": null,\n  \"b\": 3e-07\n}\n");
}

TEST(JsonWriter, arrays_nested_objects_and_appended_keys) {
  JsonObject inner;
  inner.fixed("integrate", 0.1234, 3).fixed("bonds", 1.0, 3);
  JsonObject more;
  more.text("solver", "explicit");
  JsonObject j;
  j.reals("box_m", {1e-3, 2.5e-4, 2.5e-4}, 10).object("stage_seconds", inner).append(more);
  EXPECT_EQ(j.str(),
            "{\n  \"box_m\": [0.001, 0.00025, 0.00025],\n"
            "  \"stage_seconds\": {\"integrate\": 0.123, \"bonds\": 1.000},\n"
            "  \"solver\": \"explicit\"\n}\n");
  EXPECT_EQ(JsonObject().str(), "{}\n");
}

TEST(JsonWriter, escapes_quotes_backslashes_and_control_characters) {
  EXPECT_EQ(json_string("a\"b\\c\nd"), "\"a\\\"b\\\\c\\u000ad\"");
}

}  // namespace
}  // namespace flexdem::io
