// The JSON number writer of large arrays (server/common/json_number.h): every finite double reads
// back bit for bit, negative zero as -0.0, the non-finite values as their strings, and the
// pieces of one array written in several calls join into the same text as one call.

#include "server/common/json_number.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace wmrlab {
namespace {

std::string Text(double value) {
  char buffer[kMaxJsonNumberChars];
  return std::string(buffer, WriteJsonNumber(buffer, value));
}

TEST(JsonNumberTest, EveryFiniteDoubleReadsBackBitForBit) {
  std::mt19937_64 random(17);
  std::vector<double> values = {0.0, 1.0, -1.5, 0.1, 1e-3 * 3, std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::lowest(), std::numeric_limits<double>::min(),
                                -std::numeric_limits<double>::denorm_min(), -2.2250738585072014e-308, 123456789012345680.0};
  for (int i = 0; i < 20000; ++i) {
    const double value = std::bit_cast<double>(random());
    if (std::isfinite(value)) values.push_back(value);
  }
  for (const double value : values) {
    const std::string text = Text(value);
    ASSERT_LE(text.size(), kMaxJsonNumberChars);
    const double back = nlohmann::json::parse(text).get<double>();
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(value)) << text;
  }
}

TEST(JsonNumberTest, NegativeZeroAndNonFiniteValues) {
  EXPECT_EQ(Text(-0.0), "-0.0");
  EXPECT_EQ(Text(0.0), "0");
  EXPECT_EQ(Text(std::nan("")), "\"NaN\"");
  EXPECT_EQ(Text(HUGE_VAL), "\"Infinity\"");
  EXPECT_EQ(Text(-HUGE_VAL), "\"-Infinity\"");
  EXPECT_TRUE(std::signbit(nlohmann::json::parse(Text(-0.0)).get<double>()));
}

TEST(JsonNumberTest, PiecesJoinIntoTheTextOfOneCall) {
  const std::vector<double> values = {1.0, -0.0, std::nan(""), 0.25, -HUGE_VAL, 1e300, 7.0};
  std::string whole = "[";
  bool first = true;
  AppendJsonNumberText(whole, values, first);
  whole += ']';
  EXPECT_EQ(whole, "[1,-0.0,\"NaN\",0.25,\"-Infinity\",1e+300,7]");
  std::string pieces = "[";
  first = true;
  AppendJsonNumberText(pieces, std::span<const double>(values).first(3), first);
  AppendJsonNumberText(pieces, std::span<const double>(values).subspan(3, 0), first);
  AppendJsonNumberText(pieces, std::span<const double>(values).subspan(3), first);
  pieces += ']';
  EXPECT_EQ(pieces, whole);
  EXPECT_FALSE(first);
}

}  // namespace
}  // namespace wmrlab
