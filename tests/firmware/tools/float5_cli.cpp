// The firmware's float5_encode (src/float5.cpp) as a native filter, for the comparison with Python's
// float5.encode (tests/firmware/test_float5_native.py). stdin: float32 bit patterns, 4 bytes each,
// little-endian; stdout: 6 bytes per value, the five digits then the Float5Status (0 OK, 1
// SATURATED, 2 INVALID). Built by `make float5-cli` (build/firmware-native/float5_cli).
#include <cstdio>
#include <cstring>

#include "float5.h"

int main() {
  unsigned char in[4];
  while (std::fread(in, 1, 4, stdin) == 4) {
    const unsigned bits = in[0] | in[1] << 8 | in[2] << 16 | (unsigned)in[3] << 24;
    float x;
    std::memcpy(&x, &bits, 4);
    unsigned char out[6];
    out[5] = (unsigned char)npulse::float5_encode(x, out);
    if (std::fwrite(out, 1, 6, stdout) != 6) return 1;
  }
  return std::ferror(stdin) ? 1 : 0;
}
