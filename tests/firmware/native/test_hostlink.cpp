// Host link (src/hostlink.h): COBS frame decoder, CRC, command validation and execution, ACK / STATUS
// encoding. Golden frames: hostlink_golden.h, made by tests/firmware/gen_hostlink_golden.py with the
// protocol's Python implementation (npulse.protocol.hostlink, messages).
#include <cstring>
#include <random>
#include <vector>
#include "app.h"
#include "hostlink.h"
#include "hostlink_golden.h"
#include "script.h"
#include "testing.h"

using namespace npulse;

namespace {

typedef std::vector<uint8_t> Bytes;

// An empty user script: the app runs nothing of its own (only host transmissions).
struct EmptyScript {
  uint8_t b[7];
  EmptyScript() {
    const uint8_t head[5] = {'N', 'P', 1, 0, 0};
    uint16_t crc = 0xFFFF;
    for (int i = 0; i < 5; ++i) {
      b[i] = head[i];
      crc = crc16_ccitt(crc, head[i]);
    }
    b[5] = (uint8_t)crc;
    b[6] = (uint8_t)(crc >> 8);
  }
};
uint8_t rd_empty(uint16_t addr, const void* ctx) {
  return addr < 7 ? static_cast<const EmptyScript*>(ctx)->b[addr] : 0xFF;
}
const EmptyScript kEmpty;

struct Rig {
  Scheduler sched;
  App app;
  explicit Rig(bool empty_script = true) {
    sched.init();
    sched.start(0);
    if (empty_script) {
      app.init(&sched, rd_empty, &kEmpty, 7);
    } else {
      app.init(&sched, nullptr, nullptr, 0);
    }
  }
  void feed(const uint8_t* p, size_t n) {
    for (size_t i = 0; i < n; ++i) app.on_host_byte(p[i]);
  }
  void feed(const Bytes& b) { feed(b.data(), b.size()); }
  Bytes drain() {
    Bytes out;
    while (app.host().tx_available()) out.push_back(app.host().tx_pop());
    return out;
  }
  // let the scheduler take the pending transmission
  void hand_over() {
    for (int i = 0; i < 200000 && sched.pending(); ++i) {
      sched.on_compare();
      sched.refill(sched.write_tick());
    }
  }
};

Bytes wire(const golden::Case& c) { return Bytes(c.wire, c.wire + c.wire_len); }

// A frame as the host encodes it (type, seq, body; CRC and COBS added here with the firmware's own
// encoder, checked against the golden frames below).
Bytes frame(uint8_t type, uint8_t seq, const Bytes& body) {
  Bytes p = {type, seq};
  p.insert(p.end(), body.begin(), body.end());
  uint16_t crc = hl_crc16(p.data(), (uint8_t)p.size());
  p.push_back((uint8_t)crc);
  p.push_back((uint8_t)(crc >> 8));
  Bytes out(p.size() + 2);
  uint8_t n = hl_cobs_encode(p.data(), (uint8_t)p.size(), out.data());
  out.resize(n);
  out.push_back(0);
  return out;
}

Bytes f32(float x) {
  uint8_t b[4];
  std::memcpy(b, &x, 4);
  return Bytes(b, b + 4);
}

Bytes value1(uint8_t seq, float v, uint8_t sensor = 2, uint8_t axis = 1) {
  Bytes body = {sensor, axis};
  Bytes f = f32(v);
  body.insert(body.end(), f.begin(), f.end());
  return frame(hl::SEND_VALUE1, seq, body);
}

Bytes timing(uint8_t seq, uint16_t tp, uint16_t on, uint8_t b, uint8_t g, uint8_t gt, uint8_t r, uint16_t ms) {
  return frame(hl::SET_TIMING, seq,
               {(uint8_t)tp, (uint8_t)(tp >> 8), (uint8_t)on, (uint8_t)(on >> 8), b, g, gt, r, (uint8_t)ms,
                (uint8_t)(ms >> 8)});
}

struct Reply {
  uint8_t type, seq;
  Bytes body;
};

// Split reply bytes into frames with the firmware's decoder (each must be valid).
bool parse(const Bytes& out, std::vector<Reply>& frames) {
  CobsDecoder d;
  d.reset();
  for (uint8_t b : out) {
    CobsDecoder::Event ev = d.feed(b);
    if (ev == CobsDecoder::EV_ERROR) return false;
    if (ev == CobsDecoder::EV_FRAME) {
      const uint8_t* p = d.data();
      uint8_t n = d.size();
      if (n < 4) return false;
      uint16_t crc = (uint16_t)(p[n - 2] | (p[n - 1] << 8));
      if (crc != hl_crc16(p, (uint8_t)(n - 2))) return false;
      frames.push_back(Reply{p[0], p[1], Bytes(p + 2, p + n - 2)});
    }
  }
  return true;
}

uint64_t le(const Bytes& b, size_t at, size_t n) {
  uint64_t v = 0;
  for (size_t i = 0; i < n; ++i) v |= (uint64_t)b[at + i] << (8 * i);
  return v;
}

}  // namespace

TEST(hostlink_crc16_check_value) {
  const char* s = "123456789";
  CHECK_EQ(hl_crc16((const uint8_t*)s, 9), 0x29B1);
}

TEST(hostlink_cobs_decoder_basics) {
  CobsDecoder d;
  d.reset();
  // 11 22 00 33 -> 03 11 22 02 33 00
  const uint8_t w[] = {0x03, 0x11, 0x22, 0x02, 0x33, 0x00};
  for (int i = 0; i < 5; ++i) CHECK_EQ(d.feed(w[i]), CobsDecoder::EV_NONE);
  CHECK_EQ(d.feed(w[5]), CobsDecoder::EV_FRAME);
  CHECK_EQ(d.size(), 4);
  CHECK(d.data()[0] == 0x11 && d.data()[1] == 0x22 && d.data()[2] == 0 && d.data()[3] == 0x33);
  CHECK_EQ(d.feed(0), CobsDecoder::EV_NONE);  // empty frame: delimiter noise
  // trailing zero: 11 00 -> 02 11 01 00
  const uint8_t z[] = {0x02, 0x11, 0x01, 0x00};
  for (int i = 0; i < 3; ++i) d.feed(z[i]);
  CHECK_EQ(d.feed(z[3]), CobsDecoder::EV_FRAME);
  CHECK_EQ(d.size(), 2);
  CHECK(d.data()[1] == 0);
  // block running past the delimiter
  const uint8_t bad[] = {0x05, 0x11, 0x00};
  d.feed(bad[0]);
  d.feed(bad[1]);
  CHECK_EQ(d.feed(bad[2]), CobsDecoder::EV_ERROR);
  CHECK_EQ(d.error(), CobsDecoder::ERR_COBS);
  // 0xFF block (254 data bytes, no implied zero): oversize for the host link
  d.feed(0xFF);
  for (int i = 0; i < 254; ++i) d.feed(0x41);
  CHECK_EQ(d.feed(0), CobsDecoder::EV_ERROR);
  CHECK_EQ(d.error(), CobsDecoder::ERR_OVERSIZE);
  // and the next frame is fine again
  for (int i = 0; i < 5; ++i) d.feed(w[i]);
  CHECK_EQ(d.feed(0), CobsDecoder::EV_FRAME);
}

TEST(hostlink_encoder_matches_python) {
  // the firmware's CRC + COBS of each golden frame's payload give the golden wire bytes
  for (unsigned k = 0; k < golden::kCaseCount; ++k) {
    const golden::Case& c = golden::kCases[k];
    CobsDecoder d;
    d.reset();
    CobsDecoder::Event ev = CobsDecoder::EV_NONE;
    for (uint16_t i = 0; i < c.wire_len; ++i) ev = d.feed(c.wire[i]);
    if (ev != CobsDecoder::EV_FRAME || d.size() < 4) continue;
    uint8_t out[80];
    uint8_t n = hl_cobs_encode(d.data(), d.size(), out);
    out[n++] = 0;
    if (n != c.wire_len || std::memcmp(out, c.wire, n) != 0) {
      std::printf("  case %s\n", c.name);
      CHECK(false);
    }
  }
  // STATUS body layout
  HostStatus s;
  s.mode = (uint8_t)golden::kStatus_mode;
  s.scheme = (uint8_t)golden::kStatus_scheme;
  s.fingerprint = golden::kStatus_fingerprint;
  s.frames_ok = (uint16_t)golden::kStatus_frames_ok;
  s.frames_rejected = (uint16_t)golden::kStatus_frames_rejected;
  s.mavlink_ok = (uint16_t)golden::kStatus_mavlink_ok;
  s.mavlink_bad = (uint16_t)golden::kStatus_mavlink_bad;
  s.queue = (uint8_t)golden::kStatus_queue;
  s.imu_ok = (uint8_t)golden::kStatus_imu_ok;
  s.uptime_ms = (uint32_t)golden::kStatus_uptime_ms;
  s.transmissions = (uint16_t)golden::kStatus_transmissions;
  s.mav_unknown = (uint16_t)golden::kStatus_mav_unknown;
  s.mav_bad_crc = (uint16_t)golden::kStatus_mav_bad_crc;
  s.mav_garbage = (uint16_t)golden::kStatus_mav_garbage;
  s.mav_overrun = (uint16_t)golden::kStatus_mav_overrun;
  s.mav_filtered = (uint16_t)golden::kStatus_mav_filtered;
  s.fc_stale = (uint16_t)golden::kStatus_fc_stale;
  s.fc_sysid = (uint8_t)golden::kStatus_fc_sysid;
  s.fc_compid = (uint8_t)golden::kStatus_fc_compid;
  s.fc_link = (uint8_t)golden::kStatus_fc_link;
  s.imu_addr = (uint8_t)golden::kStatus_imu_addr;
  s.late_aborts = (uint16_t)golden::kStatus_late_aborts;
  s.mag_overflows = (uint16_t)golden::kStatus_mag_overflows;
  uint8_t body[hl::kStatusBody];
  hl_status_body(s, body);
  Bytes w = frame(hl::STATUS, golden::kStatusSeq, Bytes(body, body + sizeof body));
  CHECK_EQ(w.size(), sizeof golden::kStatusWire);
  CHECK(std::memcmp(w.data(), golden::kStatusWire, w.size()) == 0);
  CHECK(golden::kFingerprint == cb::kFingerprint);
}

TEST(hostlink_golden_cases) {
  for (unsigned k = 0; k < golden::kCaseCount; ++k) {
    const golden::Case& c = golden::kCases[k];
    Rig r;
    Transmission* next = r.sched.submit_buffer();
    r.feed(wire(c));
    Bytes out = r.drain();
    bool ok = true;
    if (c.result < 0) {
      ok = out.empty() && r.app.host().frames_rejected() == 1 && r.app.host().frames_ok() == 0;
    } else {
      ok = out.size() == c.reply_len && std::memcmp(out.data(), c.reply, c.reply_len) == 0;
      const bool decoded = c.result == hl::OK || c.result == hl::BAD_VALUE || c.result == hl::BUSY;
      ok = ok && r.app.host().frames_ok() == (decoded ? 1 : 0) &&
           r.app.host().frames_rejected() == (decoded ? 0 : 1);
    }
    ok = ok && r.app.host().queued() == (c.queued ? 1 : 0);
    if (ok && c.queued) {
      r.app.poll(1);
      ok = r.sched.pending() && r.app.host().queued() == 0;
      for (uint8_t l = 0; ok && l < kLeds; ++l) {
        ok = next->n[l] == c.n[l] && std::memcmp(next->sym[l], c.sym[l], c.n[l]) == 0;
      }
      ok = ok && next->min_period_us == 0 && next->link.r == cb::kRedundancy;
    }
    if (!ok) {
      std::printf("  case %s: %zu reply bytes, ok %u rejected %u queued %u\n", c.name, out.size(),
                  r.app.host().frames_ok(), r.app.host().frames_rejected(), r.app.host().queued());
      CHECK(false);
    }
  }
}

TEST(hostlink_stream_with_garbage_resyncs) {
  // every golden frame, in one stream, with garbage between them (each garbage run ends in 0x00):
  // the replies are exactly the expected ACKs in order; counters add up
  Rig r;
  std::mt19937 rng(7);
  Bytes expect;
  unsigned rejected = 0, ok = 0;
  for (unsigned k = 0; k < golden::kCaseCount; ++k) {
    const golden::Case& c = golden::kCases[k];
    Bytes g;
    for (int i = 0, n = (int)(rng() % 40); i < n; ++i) g.push_back((uint8_t)(1 + rng() % 255));
    g.push_back(0);
    if (g.size() > 1) ++rejected;  // a non-empty garbage chunk (a valid CRC by chance: not with this seed)
    r.feed(g);
    r.feed(wire(c));
    while (r.app.host().queued()) r.app.host().pop();
    if (c.result >= 0) expect.insert(expect.end(), c.reply, c.reply + c.reply_len);
    const bool decoded = c.result == hl::OK || c.result == hl::BAD_VALUE || c.result == hl::BUSY;
    if (decoded) {
      ++ok;
    } else {
      ++rejected;
    }
    Bytes out = r.drain();
    if (out.size() != (c.result >= 0 ? c.reply_len : 0u)) {
      std::printf("  case %s after garbage\n", c.name);
      CHECK(false);
    }
  }
  CHECK_EQ(r.app.host().frames_ok(), ok);
  CHECK_EQ(r.app.host().frames_rejected(), rejected);
}

TEST(hostlink_truncated_and_oversize_frames) {
  Rig r;
  Bytes good = value1(1, 1.5f);
  // truncated, then a delimiter (the host gave up mid-frame): rejected, the next frame is fine
  r.feed(good.data(), good.size() / 2);
  r.feed(Bytes{0});
  r.feed(value1(2, 2.5f));
  std::vector<Reply> f;
  CHECK(parse(r.drain(), f));
  CHECK_EQ(f.size(), 1u);
  CHECK(f[0].type == hl::ACK && f[0].seq == 2 && f[0].body[2] == hl::OK);
  CHECK_EQ(r.app.host().frames_rejected(), 1);
  // truncated without a delimiter: it swallows the next frame (as npulse.protocol.hostlink.FrameReader
  // does), and the one after that is fine
  r.feed(good.data(), good.size() - 3);
  r.feed(value1(3, 3.5f));
  r.feed(value1(4, 4.5f));
  f.clear();
  CHECK(parse(r.drain(), f));
  CHECK_EQ(f.size(), 1u);
  CHECK_EQ(f[0].seq, 4);
  CHECK_EQ(r.app.host().frames_rejected(), 2);
  // 1000 bytes without a delimiter: one rejection; the decoder's buffer stays bounded (ASan)
  Bytes junk(1000, 0x55);
  junk.push_back(0);
  r.feed(junk);
  CHECK_EQ(r.app.host().frames_rejected(), 3);
  r.feed(frame(hl::QUERY_STATUS, 9, {}));
  f.clear();
  CHECK(parse(r.drain(), f));
  CHECK_EQ(f.size(), 2u);
  CHECK(f[0].type == hl::STATUS && f[1].type == hl::ACK && f[1].seq == 9);
  CHECK_EQ(le(f[0].body, 12, 2), 3u);  // frames_rejected
  CHECK_EQ(le(f[0].body, 10, 2), 3u);  // frames_ok: values 2 and 4, this query
}

TEST(hostlink_random_garbage_fuzz) {
  // random bytes (zeros included) with valid frames spliced in after a delimiter: no crash, no
  // overflow (ASan/UBSan), every spliced frame answered in order
  for (unsigned seed = 1; seed <= 4; ++seed) {
    Rig r;
    std::mt19937 rng(seed);
    std::vector<uint8_t> seqs;
    Bytes out;
    for (int i = 0; i < 30000; ++i) {
      uint8_t b = (uint8_t)rng();
      if (seed & 1) b = (uint8_t)(b | (rng() % 8 == 0 ? 0 : 1));  // odd seeds: fewer zeros
      r.app.on_host_byte(b);
      if (rng() % 500 == 0) {
        uint8_t seq = (uint8_t)rng();
        r.app.on_host_byte(0);
        r.feed(frame(hl::SET_MODE, seq, {2, 0}));
        seqs.push_back(seq);
      }
      while (r.app.host().tx_available()) out.push_back(r.app.host().tx_pop());
    }
    std::vector<Reply> f;
    CHECK(parse(out, f));
    std::vector<uint8_t> got;
    for (const Reply& x : f)
      if (x.type == hl::ACK && x.body[0] == hl::SET_MODE && x.body[2] == hl::OK) got.push_back(x.seq);
    CHECK(got == seqs);
    CHECK(r.app.host().frames_rejected() > 0);
  }
}

TEST(hostlink_duplicate_send_is_acked_not_queued_twice) {
  Rig r;
  Bytes v = value1(5, 0.258f);
  r.feed(v);
  r.feed(v);  // the host's retry (its ACK was lost)
  std::vector<Reply> f;
  CHECK(parse(r.drain(), f));
  CHECK_EQ(f.size(), 2u);
  CHECK(f[0].body[2] == hl::OK && f[1].body[2] == hl::OK && f[1].seq == 5);
  CHECK_EQ(r.app.host().queued(), 1);
  CHECK_EQ(r.app.host().duplicates(), 1);
  r.feed(value1(6, 0.258f));  // same body, new seq: a new command
  CHECK_EQ(r.app.host().queued(), 2);
  r.feed(value1(6, 0.259f));  // same seq, new body: a new command
  CHECK_EQ(r.app.host().queued(), 3);
}

TEST(hostlink_busy_when_queue_full) {
  Rig r;
  for (uint8_t s = 0; s < kHostQueueLen; ++s) r.feed(value1(s, 1.0f + s));
  r.feed(value1(100, 9.0f));
  std::vector<Reply> f;
  CHECK(parse(r.drain(), f));
  CHECK_EQ(f.size(), kHostQueueLen + 1u);
  CHECK_EQ(f.back().body[2], hl::BUSY);
  CHECK_EQ(r.app.host().frames_ok(), kHostQueueLen + 1u);  // BUSY frames decoded fine
  // the app hands one to the scheduler: room again; the retry of the BUSY one is accepted
  r.app.poll(1);
  CHECK(r.sched.pending());
  CHECK_EQ(r.app.host().queued(), kHostQueueLen - 1u);
  r.feed(value1(100, 9.0f));
  f.clear();
  CHECK(parse(r.drain(), f));
  CHECK(f.size() == 1 && f[0].body[2] == hl::OK);
  // BAD_VALUE wins over BUSY
  r.feed(value1(101, 1.0f, 0));
  f.clear();
  CHECK(parse(r.drain(), f));
  CHECK(f.size() == 1 && f[0].body[2] == hl::BAD_VALUE);
}

TEST(hostlink_tx_ring_keeps_whole_frames) {
  Rig r;
  for (uint8_t s = 0; s < 10; ++s) r.feed(frame(hl::QUERY_STATUS, s, {}));  // nobody drains
  CHECK(r.app.host().replies_dropped() > 0);
  CHECK(r.app.host().tx_available() <= kHostTxRing);
  std::vector<Reply> f;
  CHECK(parse(r.drain(), f));  // only whole, valid frames
  CHECK(f.size() >= 3);
  CHECK(f[0].type == hl::STATUS && f[1].type == hl::ACK);
  // drained: replies flow again
  r.feed(frame(hl::QUERY_STATUS, 77, {}));
  f.clear();
  CHECK(parse(r.drain(), f));
  CHECK(f.size() == 2 && f[1].seq == 77);
}

TEST(hostlink_status_fields) {
  Rig r;
  r.app.poll(1234);
  r.feed(frame(hl::SET_MODE, 1, {1, 1}));
  r.feed(value1(2, 3.0f));
  Bytes bad = value1(3, 1.0f);
  bad[2] ^= 0x40;
  r.feed(bad);
  r.feed(frame(hl::QUERY_STATUS, 4, {}));
  std::vector<Reply> f;
  CHECK(parse(r.drain(), f));
  CHECK_EQ(f.size(), 4u);  // ACK, ACK, STATUS, ACK
  const Reply& s = f[2];
  CHECK(s.type == hl::STATUS && s.seq == 4 && s.body.size() == hl::kStatusBody);
  CHECK(f[3].type == hl::ACK && f[3].body[0] == hl::QUERY_STATUS && f[3].seq == 4);
  CHECK_EQ(s.body[0], 1);                        // mode
  CHECK_EQ(s.body[1], SCHEME_FIXED);             // scheme
  CHECK(le(s.body, 2, 8) == cb::kFingerprint);   // fingerprint
  CHECK_EQ(le(s.body, 10, 2), 3u);               // frames_ok (this query included)
  CHECK_EQ(le(s.body, 12, 2), 1u);               // frames_rejected
  CHECK_EQ(le(s.body, 14, 2), 0u);               // mavlink_ok
  CHECK_EQ(s.body[18], 1);                       // queue
  CHECK_EQ(s.body[19], 0);                       // imu_ok (no IMU)
  CHECK_EQ(le(s.body, 20, 4), 1234u);            // uptime_ms
  CHECK_EQ(le(s.body, 24, 2), 0u);               // transmissions
  for (int k = 26; k < 38; k += 2) CHECK_EQ(le(s.body, k, 2), 0u);  // no MAVLink input
  CHECK_EQ(s.body[38], 0);                       // fc_sysid: not locked
  CHECK_EQ(s.body[39], 0);                       // fc_compid
  CHECK_EQ(s.body[40], LINK_UNKNOWN);            // fc_link (1234 ms after boot)
  CHECK_EQ(s.body[41], 0);                       // imu_addr (no IMU)
  CHECK_EQ(le(s.body, 42, 2), 0u);               // late_aborts
  CHECK_EQ(le(s.body, 44, 2), 0u);               // mag_overflows
}

TEST(hostlink_commands_take_effect_in_order) {
  Rig r;
  r.feed(value1(1, 1.0f));
  r.feed(timing(2, 1200, 600, 4, 12, 40, 2, 1000));
  r.feed(frame(hl::SET_MODE, 3, {1, 1}));
  r.feed(value1(4, 2.0f));
  r.feed(frame(hl::SET_MODE, 5, {3, 0}));  // LED IDs, dynamic (the stored scheme stays fixed)
  std::vector<Reply> f;
  CHECK(parse(r.drain(), f));
  CHECK_EQ(f.size(), 5u);
  for (const Reply& x : f) CHECK_EQ(x.body[2], hl::OK);
  CHECK_EQ(r.app.host().queued(), 3);
  CHECK_EQ(r.app.link.t_on, 600u);
  CHECK_EQ(r.app.link.t_off, 600u);
  CHECK_EQ(r.app.link.b, 4800u);
  CHECK_EQ(r.app.link.g, 14400u);
  CHECK_EQ(r.app.link.g_t, 48000u);
  CHECK_EQ(r.app.link.r, 2);
  CHECK_EQ(r.app.link.scheme, SCHEME_FIXED);
  CHECK_EQ(r.app.mode(), 1);
  CHECK_EQ(r.app.online_period_ms(), 1000u);
  Transmission* t = r.sched.submit_buffer();
  r.app.poll(1);
  CHECK(t->link.t_on == cb::kPulseOnUs && t->link.r == cb::kRedundancy && t->link.scheme == SCHEME_DYNAMIC);
  CHECK_EQ(t->n[0], 7);
  r.hand_over();
  t = r.sched.submit_buffer();
  r.app.poll(2);
  CHECK(t->link.t_on == 600 && t->link.r == 2 && t->link.scheme == SCHEME_FIXED);
  r.hand_over();
  t = r.sched.submit_buffer();
  r.app.poll(3);
  CHECK(t->link.t_on == 600 && t->link.scheme == SCHEME_DYNAMIC);
  CHECK(t->n[2] == 1 && t->sym[2][0] == cb::kLedIdSymbol[2]);
  CHECK_EQ(r.app.host_transmissions(), 3u);
  CHECK_EQ(r.app.host().queued(), 0);
}

TEST(hostlink_host_transmissions_go_before_the_script) {
  Rig r(false);  // the default script: LED IDs, then the online scheme
  r.feed(frame(hl::SEND_PREDEFINED, 1, {1, 1, cb::SYM_MSG_ARMED}));
  Transmission* t = r.sched.submit_buffer();
  r.app.poll(0);
  CHECK(r.sched.pending());
  CHECK(t->n[0] == 1 && t->sym[0][0] == cb::SYM_MSG_ARMED);
  r.hand_over();
  t = r.sched.submit_buffer();
  r.app.poll(1);  // then the script's LED IDs
  CHECK(t->n[1] == 1 && t->sym[1][0] == cb::kLedIdSymbol[1]);
}

TEST(hostlink_host_mode_and_timing_win_over_the_script) {
  Rig r(false);  // default script: LED IDs, then online mode 2 every 3000 ms
  r.feed(frame(hl::SET_MODE, 1, {1, 0}));
  r.feed(timing(2, 2000, 1000, 5, 15, 50, 1, 1500));
  r.app.poll(0);  // LED IDs
  r.hand_over();
  r.app.poll(1);  // online from here on: mode 1 (the host's), 1500 ms
  CHECK_EQ(r.app.mode(), 1);
  CHECK_EQ(r.app.online_period_ms(), 1500u);
}
