// Numbers in messages (LensError.h, messageNumber): the value as written,
// without std::to_string's six fixed decimals.
#include "LensError.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace lenssim;

TEST(LensError, MessageNumbersReadAsWritten)
{
  EXPECT_EQ(messageNumber(1e-5), "1e-05"); // std::to_string: 0.000010
  EXPECT_EQ(messageNumber(64), "64");      // 64.000000
  EXPECT_EQ(messageNumber(-0.5), "-0.5");
  EXPECT_EQ(messageNumber(179.999999), "179.999999");
  EXPECT_EQ(messageNumber(1e9), "1000000000");
  EXPECT_EQ(messageNumber(1.5e300), "1.5e+300");
  EXPECT_EQ(messageNumber(std::numeric_limits<double>::quiet_NaN()), "nan");
  EXPECT_EQ(messageNumber(-INFINITY), "-inf");
  // Twelve significant digits: enough to tell a bound from its neighbour.
  EXPECT_EQ(messageNumber(0.1 + 0.2), "0.3");
  EXPECT_EQ(messageNumber(1.00000000001), "1.00000000001");
}
