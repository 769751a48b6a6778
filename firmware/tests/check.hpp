// A small test runner: TEST(name) { CHECK(...); } and main() in test_main.cpp, which runs every
// test and prints "N passed, N failed" (exit status 1 on any failure).
#pragma once

#include <cmath>
#include <cstdio>

namespace rg::test {

struct Case {
  const char* name;
  void (*body)();
  Case* next;
};

Case*& registry();
bool& current_failed();

struct Register {
  Register(Case* test_case) {
    test_case->next = registry();
    registry() = test_case;
  }
};

inline void fail(const char* file, int line, const char* what) {
  std::printf("  %s:%d: %s\n", file, line, what);
  current_failed() = true;
}

}  // namespace rg::test

#define TEST(name)                                                     \
  static void test_##name();                                           \
  static rg::test::Case case_##name{#name, test_##name, nullptr};      \
  static rg::test::Register register_##name{&case_##name};             \
  static void test_##name()

#define CHECK(condition) \
  ((condition) ? (void)0 : rg::test::fail(__FILE__, __LINE__, "CHECK(" #condition ")"))

#define CHECK_EQ(a, b)                                                                   \
  (((a) == (b)) ? (void)0                                                                \
                : (std::printf("    left %lld, right %lld\n", static_cast<long long>(a), \
                               static_cast<long long>(b)),                               \
                   rg::test::fail(__FILE__, __LINE__, "CHECK_EQ(" #a ", " #b ")")))

#define CHECK_NEAR(a, b, tolerance)                                                     \
  ((std::fabs(static_cast<double>(a) - static_cast<double>(b)) <= (tolerance))          \
       ? (void)0                                                                        \
       : (std::printf("    left %.9g, right %.9g\n", static_cast<double>(a),            \
                      static_cast<double>(b)),                                          \
          rg::test::fail(__FILE__, __LINE__, "CHECK_NEAR(" #a ", " #b ")")))
