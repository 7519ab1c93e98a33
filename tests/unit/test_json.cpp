// core::Json, the writer of the run summaries: the layout of <stem>.summary.json (one
// top-level key per line, values compact), numbers to 17 digits with non-finite ones as null,
// integers as integers, keys in the order set, escapes, and the errors of misuse.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "talus/core/json.hpp"

using talus::core::Json;

TEST(Json, SummaryDocumentLayout) {
  Json doc = Json::object();
  doc.set("name", "a \"quoted\"\\path\n")
      .set("done", true)
      .set("params", Json::object().set("p", 4e6).set("n", std::int64_t{5000}).set("x", 0.1))
      .set("window", Json::numbers({0.25, 1.0 / 3.0}))
      .set("peak", Json())
      .set("empty", Json::object());
  EXPECT_EQ(doc.document(),
            "{\n"
            "  \"name\": \"a \\\"quoted\\\"\\\\path\\u000a\",\n"
            "  \"done\": true,\n"
            "  \"params\": {\"p\": 4000000, \"n\": 5000, \"x\": 0.10000000000000001},\n"
            "  \"window\": [0.25, 0.33333333333333331],\n"
            "  \"peak\": null,\n"
            "  \"empty\": {}\n"
            "}\n");
}

TEST(Json, NonFiniteNumbersAreNullAndIntegersStayExact) {
  Json a = Json::array();
  a.push(std::numeric_limits<double>::quiet_NaN())
      .push(std::numeric_limits<double>::infinity())
      .push(std::size_t{18446744073709551u})
      .push(-3)
      .push(false);
  EXPECT_EQ(a.compact(), "[null, null, 18446744073709551, -3, false]");
}

TEST(Json, AppendKeepsTheOrderAndRefusesATwiceSetKey) {
  Json head = Json::object();
  head.set("talus_version", "1").set("scene", "s.toml");
  Json tail = Json::object();
  tail.set("completed", false).set("rows", 3);
  head.append(tail);
  EXPECT_EQ(head.compact(),
            "{\"talus_version\": \"1\", \"scene\": \"s.toml\", \"completed\": false, \"rows\": 3}");
  ASSERT_NE(head.find("rows"), nullptr);
  EXPECT_EQ(head.find("missing"), nullptr);
  EXPECT_THROW(head.set("scene", 1), std::logic_error);
  EXPECT_THROW(head.append(Json::object().set("rows", 4)), std::logic_error);
  EXPECT_THROW(head.push(1), std::logic_error);
  Json number = 1.5;
  EXPECT_THROW(number.set("k", 1), std::logic_error);
  EXPECT_THROW(Json::object().append(Json::array()), std::logic_error);
}
