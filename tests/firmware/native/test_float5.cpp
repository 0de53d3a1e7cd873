#include <cmath>
#include <limits>
#include <random>
#include "float5.h"
#include "testing.h"

using namespace npulse;

static int digits_of(float x, Float5Status* st = nullptr) {
  uint8_t d[5];
  Float5Status s = float5_encode(x, d);
  if (st) *st = s;
  return d[0] * 10000 + d[1] * 1000 + d[2] * 100 + d[3] * 10 + d[4];
}

TEST(float5_examples) {
  CHECK_EQ(digits_of(0.258f), 42581);  // SPEC's example: +2.58e-1
  CHECK_EQ(digits_of(0.0f), 10000);
  CHECK_EQ(digits_of(-0.0f), 10000);
  CHECK_EQ(digits_of(1.0f), 11000);
  CHECK_EQ(digits_of(-1.0f), 21000);
  CHECK_EQ(digits_of(12345.0f), 11234);   // 1.23e4
  CHECK_EQ(digits_of(-0.00123f), 31233);  // -1.23e-3
  CHECK_EQ(digits_of(0.5f), 45001);
  CHECK_EQ(digits_of(9.81f), 19810);
  CHECK_EQ(digits_of(-9.81f), 29810);
  CHECK_EQ(digits_of(101325.0f), 11015);  // 1.01e5 (1.01325 rounds down)
  CHECK_EQ(digits_of(9.996f), 11001);     // rounds into the next decade: 1.00e1
  CHECK_EQ(digits_of(0.99996f), 11000);
  CHECK_EQ(digits_of(1.006f), 11010);
  CHECK_EQ(digits_of(9.99e9f), 19999);
  CHECK_EQ(digits_of(1e-9f), 41009);
  CHECK_EQ(digits_of(-1e-9f), 31009);
}

// SPEC's one rule: the float32's exact value, to nearest, ties to even (as Python's float5.encode)
TEST(float5_ties_to_even_on_the_exact_value) {
  CHECK_EQ(digits_of(1.125f), 11120);     // exact tie: even (was 11130, half-up)
  CHECK_EQ(digits_of(1.375f), 11380);     // exact tie: even upwards
  CHECK_EQ(digits_of(-2.625f), 22620);
  CHECK_EQ(digits_of(45.05f), 14501);     // 45.0499992...: below the tie (was 14511, float product)
  CHECK_EQ(digits_of(1.0049999952f), 11000);  // (was 11010)
  CHECK_EQ(digits_of(0.5625f), 45621);
  CHECK_EQ(digits_of(9995.0f), 11004);    // exact tie 999.5 -> 1000: the next decade
  CHECK_EQ(digits_of(9985.0f), 19983);    // exact tie 998.5 -> 998
}

TEST(float5_range_and_saturation) {
  Float5Status st;
  CHECK_EQ(digits_of(1e10f, &st), 19999);
  CHECK_EQ(st, FLOAT5_SATURATED);
  CHECK_EQ(digits_of(-3e12f, &st), 29999);
  CHECK_EQ(st, FLOAT5_SATURATED);
  CHECK_EQ(digits_of(9.9949e9f, &st), 19999);
  CHECK_EQ(st, FLOAT5_OK);
  CHECK_EQ(digits_of(9.9951e9f, &st), 19999);
  CHECK_EQ(st, FLOAT5_SATURATED);
  CHECK_EQ(digits_of(5e-10f, &st), 10000);
  CHECK_EQ(st, FLOAT5_SATURATED);
  CHECK_EQ(digits_of(-1e-20f, &st), 10000);
  CHECK_EQ(st, FLOAT5_SATURATED);
  CHECK_EQ(digits_of(0.9996e-9f, &st), 41009);  // rounds up into range
  CHECK_EQ(st, FLOAT5_OK);
  CHECK_EQ(digits_of(0.9994e-9f, &st), 10000);
  CHECK_EQ(st, FLOAT5_SATURATED);
  digits_of(std::numeric_limits<float>::quiet_NaN(), &st);
  CHECK_EQ(st, FLOAT5_INVALID);
  digits_of(std::numeric_limits<float>::infinity(), &st);
  CHECK_EQ(st, FLOAT5_INVALID);
  digits_of(-std::numeric_limits<float>::infinity(), &st);
  CHECK_EQ(st, FLOAT5_INVALID);
  CHECK_EQ(digits_of(std::numeric_limits<float>::denorm_min(), &st), 10000);
  CHECK_EQ(st, FLOAT5_SATURATED);
  CHECK_EQ(digits_of(std::numeric_limits<float>::max(), &st), 19999);
  CHECK_EQ(st, FLOAT5_SATURATED);
}

TEST(float5_decode) {
  float v;
  uint8_t d1[5] = {4, 2, 5, 8, 1};
  CHECK(float5_decode(d1, &v));
  CHECK(std::fabs(v - 0.258f) < 1e-7f);
  uint8_t d2[5] = {2, 0, 0, 5, 3};  // non-normalised mantissa accepted: -0.05e3
  CHECK(float5_decode(d2, &v));
  CHECK(std::fabs(v + 50.0f) < 1e-4f);
  uint8_t d3[5] = {3, 1, 0, 0, 9};
  CHECK(float5_decode(d3, &v));
  CHECK(std::fabs(v + 1e-9f) < 1e-15f);
  uint8_t bad0[5] = {0, 1, 0, 0, 0}, bad5[5] = {5, 1, 0, 0, 0}, bad9[5] = {9, 1, 0, 0, 0};
  CHECK(!float5_decode(bad0, &v));
  CHECK(!float5_decode(bad5, &v));
  CHECK(!float5_decode(bad9, &v));
  uint8_t zero[5] = {1, 0, 0, 0, 0};
  CHECK(float5_decode(zero, &v));
  CHECK(v == 0.0f);
}

// Guarantee (SPEC): |decode(encode(x)) - x| <= 0.005 * 10^e; normalised d1 in 1..9; the exponent is
// the decimal exponent of the rounded value. Compared with a double-precision encoding: the two may
// only differ where x lies within float rounding of a tie.
TEST(float5_property_random) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lg(-9.0, 9.9995);
  for (int i = 0; i < 200000; ++i) {
    float x = (float)std::pow(10.0, lg(rng));
    if (rng() & 1) x = -x;
    if (std::fabs(x) < 1e-9f || std::fabs(x) > 9.99e9f) continue;
    uint8_t d[5];
    Float5Status st = float5_encode(x, d);
    CHECK_EQ(st, FLOAT5_OK);
    CHECK(d[0] >= 1 && d[0] <= 4);
    CHECK(d[1] >= 1 && d[1] <= 9);
    CHECK((d[0] == 2 || d[0] == 3) == (x < 0));
    int e = (d[0] >= 3) ? -d[4] : d[4];
    if (d[4] == 0) CHECK(d[0] == 1 || d[0] == 2);
    float v;
    CHECK(float5_decode(d, &v));
    double half = 0.005 * std::pow(10.0, e);
    double err = std::fabs((double)v - (double)x);
    CHECK(err <= half * (1.0 + 1e-5));
    // double reference
    double a = std::fabs((double)x);
    int re = (int)std::floor(std::log10(a));
    double m = std::round(a / std::pow(10.0, re - 2));
    if (m >= 1000) { m = 100; ++re; }
    if (m < 100) { m = std::round(a / std::pow(10.0, re - 3)); --re; }
    int got_m = d[1] * 100 + d[2] * 10 + d[3];
    if (got_m != (int)m || e != re) {
      double frac = a / std::pow(10.0, re - 2);
      frac -= std::floor(frac);
      CHECK(std::fabs(frac - 0.5) < 1e-4);  // only at (near) ties
    }
  }
}
