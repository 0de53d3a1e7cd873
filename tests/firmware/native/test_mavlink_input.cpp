// MAVLink input (issue 15): frames walked by their length (long and unknown frames), unknown vs bad
// CRC, unknown sentinels, source lock, value ages, the unavailable-value rule in modes 1 and 2.
#include <cmath>
#include <cstring>
#include <vector>
#include "app.h"
#include "hostlink.h"
#include "mavlink_fc.h"
#include "mavlink_rx.h"
#include "modes.h"
#include "telemetry.h"
#include "testing.h"

using namespace npulse;

namespace {
typedef std::vector<uint8_t> Bytes;

Bytes packed(const mavlink_message_t& m) {
  uint8_t buf[MAVLINK_MAX_PACKET_LEN];
  uint16_t n = mavlink_msg_to_send_buffer(buf, &m);
  return Bytes(buf, buf + n);
}
// A MAVLink 2 frame by hand: any msgid and payload length (0..255), CRC with crc_extra.
Bytes frame2(uint32_t msgid, const Bytes& payload, uint8_t crc_extra, uint8_t sys = 1, uint8_t comp = 1,
             uint8_t incompat = 0) {
  Bytes f = {0xFD, (uint8_t)payload.size(), incompat, 0, 7, sys, comp, (uint8_t)msgid,
             (uint8_t)(msgid >> 8), (uint8_t)(msgid >> 16)};
  f.insert(f.end(), payload.begin(), payload.end());
  uint16_t crc = 0xFFFF;
  for (size_t i = 1; i < f.size(); ++i) crc_accumulate(f[i], &crc);
  crc_accumulate(crc_extra, &crc);
  f.push_back((uint8_t)crc);
  f.push_back((uint8_t)(crc >> 8));
  if (incompat & MAVLINK_IFLAG_SIGNED)
    for (int i = 0; i < MAVLINK_SIGNATURE_BLOCK_LEN; ++i) f.push_back((uint8_t)(0xFD ^ i));
  return f;
}
Bytes hb(uint8_t autopilot = 3, uint8_t sys = 1, uint8_t comp = 1, uint8_t type = 2) {
  mavlink_message_t m;
  mavlink_msg_heartbeat_pack(sys, comp, &m, type, autopilot, 0, 0, 4);
  return packed(m);
}
Bytes att(float r, float p, float y, uint8_t sys = 1, uint8_t comp = 1) {
  mavlink_message_t m;
  mavlink_msg_attitude_pack(sys, comp, &m, 1234, r, p, y, 0, 0, 0);
  return packed(m);
}
Bytes sys_status(uint16_t mv, int16_t ca, int8_t pct) {
  mavlink_message_t m;
  mavlink_msg_sys_status_pack(1, 1, &m, 0, 0, 0, 0, mv, ca, pct, 0, 0, 0, 0, 0, 0, 0, 0, 0);
  return packed(m);
}
Bytes battery_status(const uint16_t cells[10], int16_t ca, int8_t pct) {
  mavlink_message_t m;
  uint16_t ext[4] = {0, 0, 0, 0};
  mavlink_msg_battery_status_pack(1, 1, &m, 0, 0, 0, 2500, cells, ca, 0, 0, pct, 0, 0, ext, 0, 0);
  return packed(m);
}
void feed(Telemetry& t, const Bytes& b) {
  for (uint8_t c : b) t.on_byte(c);
}
void feed(App& a, const Bytes& b) {
  for (uint8_t c : b) a.on_mavlink_byte(c);
}
bool near(float a, float b) { return std::fabs(a - b) <= 1e-4f * (1 + std::fabs(b)); }

// An app with only the flight-controller source online (mode `mode`, 1 s period), no IMU.
struct FcRig {
  Scheduler s;
  App app;
  explicit FcRig(uint8_t mode, uint8_t sources = SRC_FC) {
    s.init();
    s.start(0);
    rec = {'N', 'P', 1, 0, 7, REC_ONLINE, mode, 0xE8, 0x03, 0, 0, sources, 0, 0};
    uint16_t crc = 0xFFFF;
    for (size_t i = 0; i + 2 < rec.size(); ++i) crc = crc16_ccitt(crc, rec[i]);
    rec[rec.size() - 2] = (uint8_t)crc;
    rec[rec.size() - 1] = (uint8_t)(crc >> 8);
    app.init(&s, &FcRig::read, this, (uint16_t)rec.size(), nullptr);
  }
  static uint8_t read(uint16_t a, const void* ctx) {
    const FcRig* r = (const FcRig*)ctx;
    return a < r->rec.size() ? r->rec[a] : 0;
  }
  void hand_over() {
    for (int i = 0; i < 100000 && s.pending(); ++i) {
      s.on_compare();
      s.refill(s.write_tick());
    }
  }
  // poll at t; the transmission handed to the scheduler (nullptr: none)
  const Transmission* poll(uint32_t t) {
    hand_over();
    Transmission* next = s.submit_buffer();
    app.poll(t);
    if (!s.pending()) return nullptr;
    copy = *next;
    return &copy;
  }
  Bytes rec;
  Transmission copy;
};
}  // namespace

TEST(mavlink_long_unknown_frame_skipped_by_length) {
  // A 255-byte payload of an unknown message that carries a complete ATTITUDE frame inside: the
  // embedded frame is not parsed, the frame after it is (the old 64-byte parser broke off at the
  // length byte and rescanned the payload).
  Telemetry t;
  t.init();
  feed(t, hb());
  Bytes inner = att(9.0f, 9.0f, 9.0f);
  Bytes pay(255, 0x55);
  std::memcpy(pay.data() + 10, inner.data(), inner.size());
  feed(t, frame2(12345, pay, 0x42));
  CHECK(!t.values().attitude_ok);
  feed(t, att(0.25f, 0.5f, 0.75f));
  CHECK(t.values().attitude_ok && near(t.values().attitude[0], 0.25f));
  CHECK_EQ(t.unknown(), 1u);
  CHECK_EQ(t.bad_crc(), 0u);
  CHECK_EQ(t.garbage(), 0u);
  CHECK_EQ(t.frames(), 2u);
  // GPS_INPUT-sized (63) and AUTOPILOT_VERSION-sized (78) unknown frames, back to back
  feed(t, frame2(232, Bytes(63, 0xFD), 151));
  feed(t, frame2(148, Bytes(78, 0xFE), 178));
  feed(t, att(0.125f, 0.5f, 0.75f));
  CHECK(near(t.values().attitude[0], 0.125f));
  CHECK_EQ(t.unknown(), 3u);
  CHECK_EQ(t.frames(), 3u);
}

TEST(mavlink_known_frame_longer_than_buffer_parses) {
  // An ATTITUDE from a newer dialect with 100 payload bytes (extensions we do not know): the CRC
  // covers all of it, the known prefix is used.
  Telemetry t;
  t.init();
  feed(t, hb());
  mavlink_message_t m;
  mavlink_msg_attitude_pack(1, 1, &m, 1, 0.5f, -0.5f, 2.0f, 0, 0, 0);
  Bytes pay((const uint8_t*)_MAV_PAYLOAD(&m), (const uint8_t*)_MAV_PAYLOAD(&m) + MAVLINK_MSG_ID_ATTITUDE_LEN);
  pay.resize(100, 0xA5);
  feed(t, frame2(MAVLINK_MSG_ID_ATTITUDE, pay, MAVLINK_MSG_ID_ATTITUDE_CRC));
  CHECK(t.values().attitude_ok);
  CHECK(near(t.values().attitude[2], 2.0f));
  CHECK_EQ(t.frames(), 2u);
  // the same with a wrong CRC: bad CRC, not unknown
  Bytes bad = frame2(MAVLINK_MSG_ID_ATTITUDE, pay, MAVLINK_MSG_ID_ATTITUDE_CRC ^ 1);
  feed(t, bad);
  CHECK_EQ(t.bad_crc(), 1u);
  CHECK_EQ(t.unknown(), 0u);
}

TEST(mavlink_valid_unknown_message_is_not_bad_crc) {
  Telemetry t;
  t.init();
  // GPS_RAW_INT (24, CRC_EXTRA 24), VFR_HUD (74, 20), SYSTEM_TIME (2, 137): valid, not in the dialect
  feed(t, frame2(24, Bytes(30, 1), 24));
  feed(t, frame2(74, Bytes(20, 2), 20));
  feed(t, frame2(2, Bytes(12, 3), 137));
  CHECK_EQ(t.unknown(), 3u);
  CHECK_EQ(t.bad_crc(), 0u);
  CHECK_EQ(t.frames(), 0u);
}

TEST(mavlink_signed_and_v1_frames) {
  Telemetry t;
  t.init();
  feed(t, hb());
  mavlink_message_t m;
  mavlink_msg_attitude_pack(1, 1, &m, 1, 0.5f, -0.5f, 1.0f, 0, 0, 0);
  Bytes pay((const uint8_t*)_MAV_PAYLOAD(&m), (const uint8_t*)_MAV_PAYLOAD(&m) + MAVLINK_MSG_ID_ATTITUDE_LEN);
  feed(t, frame2(MAVLINK_MSG_ID_ATTITUDE, pay, MAVLINK_MSG_ID_ATTITUDE_CRC, 1, 1, MAVLINK_IFLAG_SIGNED));
  CHECK(near(t.values().attitude[2], 1.0f));
  feed(t, att(0.1f, 0.2f, 0.3f));  // after the 13 signature bytes (0xFD among them): in sync
  CHECK(near(t.values().attitude[2], 0.3f));
  CHECK_EQ(t.garbage(), 0u);
  // MAVLink 1: FE len seq sys comp id payload crc
  Bytes v1 = {0xFE, (uint8_t)MAVLINK_MSG_ID_ATTITUDE_LEN, 3, 1, 1, (uint8_t)MAVLINK_MSG_ID_ATTITUDE};
  pay[24] = pay[25] = pay[26] = pay[27] = 0;
  mavlink_msg_attitude_pack(1, 1, &m, 1, 0.5f, -0.5f, -1.5f, 0, 0, 0);
  v1.insert(v1.end(), (const uint8_t*)_MAV_PAYLOAD(&m), (const uint8_t*)_MAV_PAYLOAD(&m) + MAVLINK_MSG_ID_ATTITUDE_LEN);
  uint16_t crc = 0xFFFF;
  for (size_t i = 1; i < v1.size(); ++i) crc_accumulate(v1[i], &crc);
  crc_accumulate(MAVLINK_MSG_ID_ATTITUDE_CRC, &crc);
  v1.push_back((uint8_t)crc);
  v1.push_back((uint8_t)(crc >> 8));
  feed(t, v1);
  CHECK(near(t.values().attitude[2], -1.5f));
  CHECK_EQ(t.frames(), 4u);
}

TEST(mavlink_parser_fuzz_never_overruns) {
  // random bytes with start bytes sprinkled in: no crash (ASan), counters account for every frame
  MavFramer f;
  f.reset();
  uint32_t x = 987654321u;
  uint32_t frames = 0;
  for (int i = 0; i < 300000; ++i) {
    x = x * 1664525u + 1013904223u;
    uint8_t c = (uint8_t)(x >> 24);
    if ((x & 0xFF) < 8) c = 0xFD;
    MavFramer::Result r = f.feed(c);
    if (r == MavFramer::FRAME_OK || r == MavFramer::FRAME_BAD_CRC || r == MavFramer::FRAME_UNKNOWN) ++frames;
    if (r == MavFramer::FRAME_OK) CHECK(mavlink_get_msg_entry(f.msg().msgid) != nullptr);
  }
  CHECK(frames > 0);
}

TEST(mavlink_unknown_sentinels_are_nan) {
  Telemetry t;
  t.init();
  feed(t, hb());
  feed(t, sys_status(12600, -1, -1));  // ArduSub: current and remaining not sent
  const FcValues& v = t.values();
  CHECK(v.battery_ok && near(v.battery[0], 12.6f));
  CHECK(std::isnan(v.battery[1]) && std::isnan(v.battery[2]));
  feed(t, sys_status(UINT16_MAX, 250, 40));
  CHECK(std::isnan(v.battery[0]) && near(v.battery[1], 2.5f) && near(v.battery[2], 40.0f));
  Telemetry u;
  u.init();
  feed(u, hb());
  feed(u, sys_status(UINT16_MAX, -1, -1));  // nothing known: no battery at all
  CHECK(!u.values().battery_ok && !u.received(FC_BATTERY));
  uint16_t cells[10];
  for (int i = 0; i < 10; ++i) cells[i] = UINT16_MAX;
  feed(u, battery_status(cells, -1, -1));
  CHECK(!u.values().battery_ok);
  cells[0] = 16000;  // total voltage in cell 0
  feed(u, battery_status(cells, -1, 77));
  CHECK(u.values().battery_ok && near(u.values().battery[0], 16.0f));
  CHECK(std::isnan(u.values().battery[1]) && near(u.values().battery[2], 77.0f));
}

TEST(mavlink_locks_onto_the_autopilot) {
  Telemetry t;
  t.init();
  feed(t, att(1.0f, 1.0f, 1.0f));        // before any autopilot heartbeat: not used
  feed(t, hb(8, 255, 190, 6));            // QGroundControl: autopilot INVALID, type GCS
  feed(t, hb(8, 1, 100, 30));             // a camera of vehicle 1 (autopilot INVALID)
  CHECK(!t.values().attitude_ok);
  CHECK_EQ(t.locked_sysid(), 0u);
  feed(t, hb(3, 1, 1));                   // the autopilot of vehicle 1
  CHECK_EQ(t.locked_sysid(), 1u);
  CHECK_EQ(t.locked_compid(), 1u);
  feed(t, att(0.1f, 0.2f, 0.3f));
  feed(t, att(2.0f, 2.0f, 2.0f, 2, 1));   // vehicle 2: must not overwrite
  feed(t, att(2.5f, 2.5f, 2.5f, 1, 2));   // another component of vehicle 1: neither
  CHECK(near(t.values().attitude[0], 0.1f));
  CHECK_EQ(t.filtered(), 3u);             // the early ATTITUDE and the two foreign ones
  t.poll(0);
  CHECK_EQ(t.link(0), LINK_OK);
  // only the locked autopilot's heartbeats keep the link
  for (uint32_t ms = 1000; ms <= 5000; ms += 1000) {
    feed(t, hb(3, 2, 1));
    t.poll(ms);
  }
  CHECK_EQ(t.link(5000), LINK_LOST);
  CHECK_EQ(t.filtered(), 8u);
  // configured over the host link: vehicle 2, any autopilot component
  t.set_source(2, 0);
  CHECK(!t.values().attitude_ok);
  feed(t, hb(3, 1, 1));
  feed(t, att(0.1f, 0.1f, 0.1f));
  CHECK(!t.values().attitude_ok);
  feed(t, hb(3, 2, 1));
  feed(t, att(2.0f, 2.0f, 2.0f, 2, 1));
  CHECK(t.values().attitude_ok && near(t.values().attitude[0], 2.0f));
  CHECK_EQ(t.locked_sysid(), 2u);
  // fully configured (sysid, compid): locked before any heartbeat
  t.set_source(1, 1);
  feed(t, att(0.75f, 0.1f, 0.1f));
  CHECK(near(t.values().attitude[0], 0.75f));
}

TEST(mavlink_values_older_than_max_age_are_stale) {
  Telemetry t;
  t.init();
  t.poll(0);
  feed(t, hb());
  feed(t, att(0.1f, 0.2f, 0.3f));
  CHECK(t.fresh(FC_ATTITUDE, 0));
  t.poll(100);
  CHECK(t.fresh(FC_ATTITUDE, 100 + kValueMaxAgeMs));
  CHECK(!t.fresh(FC_ATTITUDE, 101 + kValueMaxAgeMs));
  CHECK(!t.fresh(FC_ALTITUDE, 100));  // never received
  // BATTERY_STATUS (id 0) wins over SYS_STATUS only while it is fresh
  uint16_t cells[10] = {4000, 4000, 4000, UINT16_MAX, UINT16_MAX, UINT16_MAX, UINT16_MAX, UINT16_MAX,
                        UINT16_MAX, UINT16_MAX};
  feed(t, battery_status(cells, 100, 50));
  t.poll(200);
  feed(t, sys_status(11000, 100, 50));
  CHECK(near(t.values().battery[0], 12.0f));
  t.poll(201 + kValueMaxAgeMs);
  feed(t, sys_status(11000, 100, 50));
  CHECK(near(t.values().battery[0], 11.0f));
}

TEST(app_stale_flight_controller_values_not_sent) {
  FcRig r(2);
  r.poll(0);  // the online record
  feed(r.app, hb());
  feed(r.app, att(0.1f, 0.2f, 0.3f));
  const Transmission* tx = r.poll(3000);  // link known (heartbeat), attitude fresh
  CHECK(tx && tx->n[3] == 1 && tx->sym[3][0] == digit_symbol(cb::SENSOR_ATTITUDE));
  // heartbeats go on, ATTITUDE stopped at 3000: readings after 6000 skip it
  uint32_t t = 3000;
  int att_sent = 0;
  for (int k = 0; k < 20; ++k) {
    t += 500;
    feed(r.app, hb());
    tx = r.poll(t);
    if (tx && tx->n[3] == 1 && tx->sym[3][0] == digit_symbol(cb::SENSOR_ATTITUDE)) ++att_sent;
  }
  CHECK(att_sent <= 3);  // readings at ~3.8, 4.8, 5.8 s; none after 6.0 s
  CHECK(r.app.stale_skipped() > 0);
}

TEST(app_unavailable_values_mode2_dark_led) {
  FcRig r(2);
  r.poll(0);
  feed(r.app, hb());
  feed(r.app, sys_status(12600, -1, -1));  // the real ArduSub log: current and remaining unknown
  const Transmission* tx = r.poll(3000);
  CHECK(tx != nullptr);
  CHECK(tx->n[3] == 1 && tx->sym[3][0] == digit_symbol(cb::SENSOR_BATTERY));
  CHECK_EQ(tx->n[0], 6u);  // voltage
  CHECK_EQ(tx->n[1], 0u);  // current: dark (not "0 A")
  CHECK_EQ(tx->n[2], 0u);  // remaining: dark (not "0 %")
  // a NaN attitude axis (ATTITUDE floats) follows the same rule
  FcRig q(2);
  q.poll(0);
  feed(q.app, hb());
  feed(q.app, att(0.1f, NAN, 0.3f));
  tx = q.poll(3000);
  CHECK(tx && tx->n[0] == 6 && tx->n[1] == 0 && tx->n[2] == 6 && tx->n[3] == 1);
  // nothing available at all: the reading is skipped
  FcRig z(2);
  z.poll(0);
  feed(z.app, hb());
  feed(z.app, att(NAN, NAN, NAN));
  CHECK(z.poll(3000) == nullptr);
  CHECK(z.app.unavailable_skipped() >= 1u);
}

TEST(app_unavailable_values_mode1_skipped) {
  FcRig r(1);
  r.poll(0);
  feed(r.app, hb());
  feed(r.app, sys_status(12600, -1, -1));
  feed(r.app, att(0.1f, NAN, 0.3f));
  // mode 1 cycle: attitude roll, (pitch unavailable: skipped), yaw, battery voltage, (current,
  // remaining: skipped), attitude roll ...; never "Telemetry link lost" for a NaN
  uint8_t want_axis[] = {1, 3, 1, 1};
  uint8_t want_sensor[] = {cb::SENSOR_ATTITUDE, cb::SENSOR_ATTITUDE, cb::SENSOR_BATTERY, cb::SENSOR_ATTITUDE};
  uint32_t t = 3000;
  for (int k = 0; k < 4; ++k, t += 1000) {
    feed(r.app, hb());
    feed(r.app, sys_status(12600, -1, -1));
    feed(r.app, att(0.1f, NAN, 0.3f));
    const Transmission* tx = r.poll(t);
    CHECK(tx != nullptr);
    CHECK_EQ(tx->n[0], 7u);
    CHECK_EQ(tx->sym[0][0], digit_symbol(want_sensor[k]));
    CHECK_EQ(tx->sym[0][1], digit_symbol(want_axis[k]));
  }
  CHECK_EQ(r.app.link_lost_sent(), 0u);
  CHECK(r.app.unavailable_skipped() >= 3u);
}

TEST(mavlink_false_start_in_garbage) {
  // A 0xFE (MAVLink 1 start) in garbage, with a length byte of 200: the parser walks the frame it
  // claims (6 + 200 + 2 bytes), counts it (unknown id here), and the frames it covered are lost;
  // the first frame that starts after it parses again. The documented cost of walking frames by
  // their length instead of buffering and rescanning them (firmware/README.md "MAVLink input").
  Telemetry t;
  t.init();
  feed(t, hb());
  Bytes s = {0x11, 0xFE, 200, 0x00, 0x01, 0x01, 0x99};  // garbage byte, then a false v1 header
  const size_t false_end = 1 + 6 + 200 + 2;
  std::vector<size_t> starts;
  for (int k = 0; k < 20; ++k) {
    starts.push_back(s.size());
    Bytes a = att(0.01f * (float)k, 0.5f, 0.5f);  // 28 bytes each (zero rates truncated)
    s.insert(s.end(), a.begin(), a.end());
  }
  feed(t, s);
  CHECK_EQ(t.unknown(), 1u);
  unsigned after = 0;
  for (size_t st : starts) after += st >= false_end;
  CHECK(after >= 5);
  CHECK_EQ(t.frames(), 1u + after);  // the heartbeat and every frame that starts after the false one
  CHECK(near(t.values().attitude[0], 0.19f));
}

namespace {
// A host-link frame (COBS, CRC) as the host sends it
Bytes host_frame(uint8_t type, uint8_t seq, const Bytes& body) {
  Bytes p = {type, seq};
  p.insert(p.end(), body.begin(), body.end());
  uint16_t crc = hl_crc16(p.data(), (uint8_t)p.size());
  p.push_back((uint8_t)crc);
  p.push_back((uint8_t)(crc >> 8));
  uint8_t out[80];
  uint8_t n = hl_cobs_encode(p.data(), (uint8_t)p.size(), out);
  Bytes f(out, out + n);
  f.push_back(0);
  return f;
}
}  // namespace

TEST(app_set_mavlink_source_over_the_host_link) {
  FcRig r(2);
  r.poll(0);
  for (uint8_t c : host_frame(hl::SET_MAVLINK_SOURCE, 1, {2, 0})) r.app.on_host_byte(c);
  feed(r.app, hb(3, 1, 1));
  feed(r.app, att(0.1f, 0.1f, 0.1f, 1, 1));
  feed(r.app, hb(3, 2, 1));
  feed(r.app, att(1.5f, 1.5f, 1.5f, 2, 1));
  CHECK_EQ(r.app.telemetry().locked_sysid(), 2u);
  CHECK(near(r.app.telemetry().values().attitude[0], 1.5f));
  for (uint8_t c : host_frame(hl::QUERY_STATUS, 2, {})) r.app.on_host_byte(c);
  Bytes out;
  while (r.app.host().tx_available()) out.push_back(r.app.host().tx_pop());
  // ACK(SET_MAVLINK_SOURCE) then STATUS: decode the STATUS frame (the second) and read the tail
  size_t end1 = 0;
  while (end1 < out.size() && out[end1] != 0) ++end1;
  Bytes enc(out.begin() + (long)end1 + 1, out.end());
  Bytes dec;
  for (size_t i = 0; i < enc.size() && enc[i] != 0;) {  // COBS decode
    uint8_t code = enc[i++];
    for (uint8_t k = 1; k < code && i < enc.size(); ++k) dec.push_back(enc[i++]);
    if (code != 0xFF && i < enc.size() && enc[i] != 0) dec.push_back(0);
  }
  CHECK_EQ(dec.size(), 2u + hl::kStatusBody + 2u);
  CHECK_EQ(dec[0], hl::STATUS);
  const uint8_t* b = dec.data() + 2;
  CHECK_EQ(b[38], 2u);  // fc_sysid
  CHECK_EQ(b[39], 1u);  // fc_compid
  CHECK_EQ(b[34] | (b[35] << 8), 2u);  // mav_filtered: vehicle 1's heartbeat and attitude
}
