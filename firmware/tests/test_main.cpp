#include <cstdio>
#include <cstring>

#include "check.hpp"

namespace rg::test {

Case*& registry() {
  static Case* head = nullptr;
  return head;
}

bool& current_failed() {
  static bool failed = false;
  return failed;
}

}  // namespace rg::test

// Runs every test, or those whose name contains argv[1].
int main(int argc, char** argv) {
  int passed = 0;
  int failed = 0;
  for (rg::test::Case* c = rg::test::registry(); c != nullptr; c = c->next) {
    if (argc > 1 && std::strstr(c->name, argv[1]) == nullptr) continue;
    rg::test::current_failed() = false;
    c->body();
    if (rg::test::current_failed()) {
      std::printf("FAIL %s\n", c->name);
      ++failed;
    } else {
      ++passed;
    }
  }
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
