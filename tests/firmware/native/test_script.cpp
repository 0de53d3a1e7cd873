#include <cstring>
#include <vector>
#include "app.h"
#include "modes.h"
#include "script.h"
#include "testing.h"

using namespace npulse;

namespace {
struct Bytes {
  std::vector<uint8_t> b;
};
uint8_t rd(uint16_t a, const void* ctx) {
  const Bytes* x = (const Bytes*)ctx;
  return a < x->b.size() ? x->b[a] : 0xFF;
}
Bytes make_script(const std::vector<uint8_t>& rec, uint8_t flags = 0, bool good_crc = true) {
  Bytes s;
  s.b = {'N', 'P', 1, flags, (uint8_t)rec.size()};
  s.b.insert(s.b.end(), rec.begin(), rec.end());
  uint16_t crc = 0xFFFF;
  for (uint8_t c : s.b) crc = crc16_ccitt(crc, c);
  if (!good_crc) crc ^= 1;
  s.b.push_back((uint8_t)crc);
  s.b.push_back((uint8_t)(crc >> 8));
  return s;
}
void put_f32(std::vector<uint8_t>& v, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  for (int i = 0; i < 4; ++i) v.push_back((uint8_t)(u >> (8 * i)));
}
std::vector<uint8_t> led(const Transmission& tx, int l) {
  return std::vector<uint8_t>(tx.sym[l], tx.sym[l] + tx.n[l]);
}
}  // namespace

TEST(crc16_ccitt_false_check_value) {
  uint16_t crc = 0xFFFF;
  for (const char* c = "123456789"; *c; ++c) crc = crc16_ccitt(crc, (uint8_t)*c);
  CHECK_EQ(crc, 0x29B1);
}

TEST(script_records) {
  std::vector<uint8_t> rec = {REC_ALL, 2, 10, 11, REC_MODE3, REC_REDUNDANCY, 5, REC_SCHEME, 1,
                              REC_PER_LED, 1, 20, 0, 2, 30, 31, 1, 40, REC_PERIOD};
  rec.push_back(0xC0); rec.push_back(0xC6); rec.push_back(0x2D); rec.push_back(0x00);  // 3e6
  rec.push_back(REC_VALUE1); rec.push_back(cb::SENSOR_BATTERY); rec.push_back(0);
  put_f32(rec, 0.258f);
  rec.push_back(REC_VALUE2); rec.push_back(cb::SENSOR_GYROSCOPE);
  put_f32(rec, 1.0f); put_f32(rec, -2.5f); put_f32(rec, 0.0f);
  Bytes s = make_script(rec);
  Script sc;
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  LinkParams base = default_link_params();
  Transmission tx;
  CHECK(sc.next(tx, base));
  for (int l = 0; l < kLeds; ++l) CHECK(led(tx, l) == (std::vector<uint8_t>{10, 11}));
  CHECK_EQ(tx.link.r, base.r);
  CHECK(sc.next(tx, base));
  for (int l = 0; l < kLeds; ++l) CHECK(led(tx, l) == (std::vector<uint8_t>{cb::kLedIdSymbol[l]}));
  CHECK(sc.next(tx, base));
  CHECK_EQ(tx.link.r, 5);
  CHECK_EQ(tx.link.scheme, SCHEME_FIXED);
  CHECK(led(tx, 0) == (std::vector<uint8_t>{20}));
  CHECK(led(tx, 1).empty());
  CHECK(led(tx, 2) == (std::vector<uint8_t>{30, 31}));
  CHECK(led(tx, 3) == (std::vector<uint8_t>{40}));
  CHECK_EQ(tx.min_period_us, 0u);
  CHECK(sc.next(tx, base));  // mode 1 value: sensor axis 4 2 5 8 1
  CHECK_EQ(tx.min_period_us, 3000000u);
  std::vector<uint8_t> want = {digit_symbol(cb::SENSOR_BATTERY), digit_symbol(0), digit_symbol(4),
                               digit_symbol(2), digit_symbol(5), digit_symbol(8), digit_symbol(1)};
  CHECK(led(tx, 0) == want);
  CHECK(led(tx, 3) == want);
  CHECK(sc.next(tx, base));  // mode 2 value
  CHECK(led(tx, 0) == (std::vector<uint8_t>{digit_symbol(1), digit_symbol(1), digit_symbol(1),
                                            digit_symbol(0), digit_symbol(0), digit_symbol(0)}));
  CHECK(led(tx, 1) == (std::vector<uint8_t>{digit_symbol(2), digit_symbol(2), digit_symbol(2),
                                            digit_symbol(5), digit_symbol(0), digit_symbol(0)}));
  CHECK(led(tx, 2) == (std::vector<uint8_t>{digit_symbol(3), digit_symbol(1), digit_symbol(0),
                                            digit_symbol(0), digit_symbol(0), digit_symbol(0)}));
  CHECK(led(tx, 3) == (std::vector<uint8_t>{digit_symbol(cb::SENSOR_GYROSCOPE)}));
  CHECK(!sc.next(tx, base));  // no repeat
  CHECK_EQ(sc.errors(), 0);
}

TEST(script_rejects_bad_input) {
  Script sc;
  Bytes s = make_script({REC_MODE3}, 0, false);
  CHECK(!sc.open(rd, &s, (uint16_t)s.b.size()));
  s = make_script({REC_MODE3});
  s.b[2] = 2;  // version
  CHECK(!sc.open(rd, &s, (uint16_t)s.b.size()));
  s = make_script({REC_MODE3});
  CHECK(!sc.open(rd, &s, 6));  // longer than the memory
  Bytes erased;
  erased.b.assign(64, 0xFF);  // blank EEPROM
  CHECK(!sc.open(rd, &erased, 64));
  // truncated record / unknown record: the script stops with an error
  s = make_script({REC_MODE3, REC_ALL, 5, 1});
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  Transmission tx;
  CHECK(sc.next(tx, default_link_params()));
  CHECK(!sc.next(tx, default_link_params()));
  CHECK_EQ(sc.errors(), 1);
  s = make_script({0x77});
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  CHECK(!sc.next(tx, default_link_params()));
  s = make_script({REC_PER_LED, 1, 3, 1, 3});  // only 2 of 4 lists
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  CHECK(!sc.next(tx, default_link_params()));
}

TEST(script_repeat_and_empty_repeat) {
  Script sc;
  Bytes s = make_script({REC_MODE3}, kScriptRepeat);
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  Transmission tx;
  for (int i = 0; i < 5; ++i) CHECK(sc.next(tx, default_link_params()));
  s = make_script({REC_SCHEME, 1}, kScriptRepeat);  // no transmission at all: must not spin
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  CHECK(!sc.next(tx, default_link_params()));
}

TEST(app_default_script_when_no_user_script) {
  Scheduler sched;
  sched.init();
  App app;
  Bytes erased;
  erased.b.assign(4096, 0xFF);
  app.init(&sched, rd, &erased, 4096);
  CHECK(!app.user_script());
  app.poll(0);
  CHECK(sched.pending());
  // the default script: LED IDs, then the online scheme (mode 2, 3000 ms)
  Script sc;
  CHECK(sc.open(read_default_script, nullptr, kDefaultScriptLen, false));
  Transmission tx;
  CHECK(sc.next(tx, default_link_params()));
  CHECK(led(tx, 2) == (std::vector<uint8_t>{cb::kLedIdSymbol[2]}));
  CHECK_EQ(sc.step(tx, default_link_params()), STEP_ONLINE);
  CHECK_EQ(sc.online_mode(), 2);
  CHECK_EQ(sc.online_period_ms(), 3000u);
  CHECK_EQ(sc.online_sources(), SRC_IMU | SRC_FC);
  CHECK_EQ(sc.step(tx, default_link_params()), STEP_END);
}

TEST(script_online_record) {
  Script sc;
  Bytes s = make_script({REC_REDUNDANCY, 2, REC_ONLINE, 1, 0x10, 0x27, 0, 0, SRC_FC, REC_MODE3});
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  Transmission tx;
  CHECK_EQ(sc.step(tx, default_link_params()), STEP_ONLINE);
  CHECK_EQ(sc.online_mode(), 1);
  CHECK_EQ(sc.online_period_ms(), 10000u);
  CHECK_EQ(sc.online_sources(), SRC_FC);
  CHECK_EQ(sc.link(default_link_params()).r, 2);
  CHECK_EQ(sc.step(tx, default_link_params()), STEP_END);  // the online scheme takes over for good
  s = make_script({REC_ONLINE, 3, 0x10, 0x27, 0, 0, SRC_IMU});  // mode 3 is no online mode
  CHECK(sc.open(rd, &s, (uint16_t)s.b.size()));
  CHECK_EQ(sc.step(tx, default_link_params()), STEP_END);
  CHECK_EQ(sc.errors(), 1);
}

TEST(app_user_script) {
  Scheduler sched;
  sched.init();
  App app;
  Bytes s = make_script({REC_ALL, 1, 42});
  app.init(&sched, rd, &s, (uint16_t)s.b.size());
  CHECK(app.user_script());
  app.poll(0);
  CHECK(sched.pending());
}

TEST(modes_builders) {
  LinkParams p = default_link_params();
  Transmission tx;
  build_text(tx, p, "Ok 1!");
  CHECK(led(tx, 1) == (std::vector<uint8_t>{cb::SYM_LETTER_O, cb::SYM_LETTER_K}));
  uint8_t msgs[4] = {cb::SYM_MSG_LOW_BATTERY, cb::SYM_MSG_IMU_FAULT, cb::SYM_MSG_TARGET_DETECTED,
                     cb::SYM_MSG_COLLISION_WARNING};
  build_predefined(tx, p, 2, msgs, 4);
  CHECK(led(tx, 3) == (std::vector<uint8_t>{cb::SYM_MSG_COLLISION_WARNING}));
  build_predefined(tx, p, 1, msgs, 1);
  CHECK(led(tx, 3) == (std::vector<uint8_t>{cb::SYM_MSG_LOW_BATTERY}));
  CHECK_EQ(build_mode1_value(tx, p, 1, 1, 1.0f / 0.0f), FLOAT5_INVALID);
  CHECK_EQ(build_mode1_value(tx, p, 1, 1, 2e10f), FLOAT5_SATURATED);
  CHECK_EQ(tx.n[0], 7);
  float xyz[3] = {1e-12f, 1.0f, 2.0f};
  CHECK_EQ(build_mode2_value(tx, p, 2, xyz), FLOAT5_SATURATED);
  CHECK_EQ(tx.n[3], 1);
}
