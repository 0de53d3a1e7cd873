// Minimal test runner for the firmware's native unit tests: TEST(name) { CHECK(...); }
// The runner prints one line per failure and the closing line "N passed, N failed".
#pragma once
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace t {
struct Case {
  const char* name;
  void (*fn)();
};
inline std::vector<Case>& registry() {
  static std::vector<Case> r;
  return r;
}
inline int& failures() {
  static int f = 0;
  return f;
}
struct Reg {
  Reg(const char* n, void (*f)()) { registry().push_back(Case{n, f}); }
};
}  // namespace t

#define TEST(name)                                  \
  static void test_##name();                        \
  static t::Reg reg_##name(#name, &test_##name);    \
  static void test_##name()

#define CHECK(cond)                                                                 \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      ++t::failures();                                                              \
      std::printf("  FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);                 \
      return;                                                                       \
    }                                                                               \
  } while (0)

#define CHECK_EQ(a, b)                                                              \
  do {                                                                              \
    long long va_ = (long long)(a), vb_ = (long long)(b);                           \
    if (va_ != vb_) {                                                               \
      ++t::failures();                                                              \
      std::printf("  FAIL %s:%d: %s == %s (%lld != %lld)\n", __FILE__, __LINE__, #a, \
                  #b, va_, vb_);                                                    \
      return;                                                                       \
    }                                                                               \
  } while (0)
