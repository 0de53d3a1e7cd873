// Replays a raw MAVLink byte stream (a file, e.g. a .tlog with its timestamps stripped) through the
// firmware's MAVLink input (src/telemetry.h, src/mavlink_rx.h) and prints what it made of it as one
// JSON object: frames per message id of the dialect (good CRC), the Telemetry counters, the locked
// source and the last values. Built by `make firmware-mavlink-replay`; used by
// tests/firmware/test_mavlink_replay.py, which compares the counts with pymavlink's.
//   mavlink_replay FILE [CHUNK]   (CHUNK: bytes fed between two polls, 1 ms apart; default 64)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>
#include "mavlink_rx.h"
#include "telemetry.h"

using namespace npulse;

static void num(const char* k, double v, bool comma = true) {
  if (std::isnan(v)) std::printf("\"%s\": null", k);
  else std::printf("\"%s\": %.9g", k, v);
  if (comma) std::printf(", ");
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: mavlink_replay FILE [CHUNK]\n");
    return 2;
  }
  FILE* f = std::fopen(argv[1], "rb");
  if (!f) {
    std::fprintf(stderr, "mavlink_replay: cannot open %s\n", argv[1]);
    return 2;
  }
  const long chunk = argc > 2 ? std::atol(argv[2]) : 64;
  std::vector<uint8_t> data;
  for (int c; (c = std::fgetc(f)) != EOF;) data.push_back((uint8_t)c);
  std::fclose(f);
  Telemetry t;
  t.init();
  MavFramer fr;  // a second framer on the same bytes, for the per-message histogram
  fr.reset();
  std::map<uint32_t, unsigned> ok;
  unsigned frames = 0, unknown = 0, bad = 0, garbage = 0;
  uint32_t now = 0;
  t.poll(now);
  for (size_t i = 0; i < data.size(); ++i) {
    t.on_byte(data[i]);
    switch (fr.feed(data[i])) {
      case MavFramer::FRAME_OK: ++ok[fr.msg().msgid]; ++frames; break;
      case MavFramer::FRAME_UNKNOWN: ++unknown; break;
      case MavFramer::FRAME_BAD_CRC: ++bad; break;
      case MavFramer::GARBAGE: ++garbage; break;
      default: break;
    }
    if (chunk > 0 && (long)(i % (size_t)chunk) == chunk - 1) t.poll(++now);
  }
  t.poll(++now);
  std::printf("{\"bytes\": %zu, \"ok\": {", data.size());
  bool first = true;
  for (const auto& kv : ok) {
    std::printf("%s\"%u\": %u", first ? "" : ", ", (unsigned)kv.first, kv.second);
    first = false;
  }
  std::printf("}, \"histogram_frames\": %u, \"histogram_unknown\": %u, \"histogram_bad_crc\": %u, "
              "\"histogram_garbage\": %u, ", frames, unknown, bad, garbage);
  std::printf("\"frames\": %u, \"unknown\": %u, \"bad_crc\": %u, \"garbage\": %u, \"filtered\": %u, "
              "\"heartbeats\": %u, \"locked\": [%u, %u], \"link\": %u, ",
              (unsigned)t.frames(), (unsigned)t.unknown(), (unsigned)t.bad_crc(), (unsigned)t.garbage(),
              (unsigned)t.filtered(), (unsigned)t.heartbeats(), (unsigned)t.locked_sysid(),
              (unsigned)t.locked_compid(), (unsigned)t.link(now));
  const FcValues& v = t.values();
  std::printf("\"values\": {");
  num("roll", v.attitude_ok ? v.attitude[0] : NAN);
  num("voltage", v.battery_ok ? v.battery[0] : NAN);
  num("current", v.battery_ok ? v.battery[1] : NAN);
  num("remaining", v.battery_ok ? v.battery[2] : NAN);
  num("relative_alt", v.altitude_ok ? v.altitude[0] : NAN);
  num("zacc", v.imu_ok ? v.accel[2] : NAN, false);
  std::printf("}}\n");
  return 0;
}
