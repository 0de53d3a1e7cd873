#include <cstring>
#include "testing.h"

int main(int argc, char** argv) {
  int passed = 0, failed = 0;
  const char* filter = argc > 1 ? argv[1] : nullptr;
  for (const t::Case& c : t::registry()) {
    if (filter && !std::strstr(c.name, filter)) continue;
    int before = t::failures();
    c.fn();
    if (t::failures() == before) {
      ++passed;
    } else {
      ++failed;
      std::printf("FAILED %s\n", c.name);
    }
  }
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed ? 1 : 0;
}
