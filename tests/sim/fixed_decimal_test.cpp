// The trace's number form (sim::fixed_decimal, what TraceWriter writes for
// every value) against an oracle built from the definition in docs/trace.md:
// std::llround of v * 10^d, printed by std::to_string with the point put in.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>

#include "pivot/sim/trace.hpp"

namespace {

using pivot::sim::fixed_decimal;

std::string oracle(double v, int decimals) {
  const long long n = std::llround(v * std::pow(10.0, decimals));
  std::string digits = std::to_string(n < 0 ? -n : n);
  if (decimals > 0) {
    if (digits.size() <= static_cast<size_t>(decimals))
      digits.insert(0, static_cast<size_t>(decimals) + 1 - digits.size(), '0');
    digits.insert(digits.size() - static_cast<size_t>(decimals), ".");
  }
  return n < 0 ? "-" + digits : digits;
}

TEST(FixedDecimal, RandomValuesOfEveryMagnitudeMatchTheDefinition) {
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-14, 11);
  for (int k = 0; k < 200000; ++k) {
    const int d = k % 13;
    const double v = mantissa(rng) * std::pow(10.0, exponent(rng));
    if (!(std::abs(v * std::pow(10.0, d)) < 9.0e15)) continue;
    ASSERT_EQ(fixed_decimal(v, d), oracle(v, d)) << "v " << v << " decimals " << d;
  }
}

TEST(FixedDecimal, HalfWaysRoundAwayFromZeroAndTheirNeighboursDoNot) {
  for (int d = 0; d <= 6; ++d)
    for (long long n = -2000; n <= 2000; ++n) {
      const double half = (static_cast<double>(n) + 0.5) / std::pow(10.0, d);
      for (const double v : {half, std::nextafter(half, 0.0), std::nextafter(half, 1e300), -half})
        ASSERT_EQ(fixed_decimal(v, d), oracle(v, d)) << "v " << v << " decimals " << d;
    }
  EXPECT_EQ(fixed_decimal(0.5, 0), "1");
  EXPECT_EQ(fixed_decimal(-0.5, 0), "-1");
  EXPECT_EQ(fixed_decimal(2.5, 0), "3");
  EXPECT_EQ(fixed_decimal(0.49999999999999994, 0), "0");  // the largest double below 0.5
  EXPECT_EQ(fixed_decimal(-1.25, 1), "-1.3");
}

TEST(FixedDecimal, NeverPrintsANegativeZero) {
  EXPECT_EQ(fixed_decimal(-0.0, 4), "0.0000");
  EXPECT_EQ(fixed_decimal(-0.00004999, 4), "0.0000");
  EXPECT_EQ(fixed_decimal(-1e-300, 8), "0.00000000");
  EXPECT_EQ(fixed_decimal(-0.4, 0), "0");
  EXPECT_EQ(fixed_decimal(-0.00005, 4), "-0.0001");  // -0.5 scaled rounds away from zero
}

TEST(FixedDecimal, LargeAndNonFiniteValuesArePrintedInFull) {
  // Beyond 9e15 once scaled, the value is printed as "{:.Nf}" prints it.
  EXPECT_EQ(fixed_decimal(1e12, 4), "1000000000000.0000");
  EXPECT_EQ(fixed_decimal(-123456789012.5, 4), "-123456789012.5000");
  EXPECT_EQ(fixed_decimal(1e300, 2).size(), 301u + 3u);
  EXPECT_EQ(fixed_decimal(-1.7976931348623157e308, 12).size(), 1u + 309u + 1u + 12u);
  EXPECT_EQ(fixed_decimal(std::nan(""), 4), "nan");
  EXPECT_EQ(fixed_decimal(-INFINITY, 4), "-inf");
}

TEST(FixedDecimal, DecimalsOutsideTheTraceRangeAreRefused) {
  EXPECT_THROW(fixed_decimal(1.0, 13), std::invalid_argument);
  EXPECT_THROW(fixed_decimal(1.0, -1), std::invalid_argument);
  EXPECT_EQ(fixed_decimal(1.0, 12), "1.000000000000");
}

TEST(FixedDecimal, TheWidestCommonValuesKeepEveryDigit) {
  EXPECT_EQ(fixed_decimal(899999999999.9999, 4), oracle(899999999999.9999, 4));
  EXPECT_EQ(fixed_decimal(-8999.99999999999, 12), oracle(-8999.99999999999, 12));
  EXPECT_EQ(fixed_decimal(1234567.891, 9), "1234567.891000000");
  EXPECT_EQ(fixed_decimal(0.000001, 12), "0.000001000000");
}

}  // namespace
