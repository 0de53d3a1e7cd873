// AVR glue: LED port, Timer1 compare interrupt, EEPROM script, the I2C bus (Wire) and the IMU.
// Registers only, no Arduino.h.
// LEDs: PORTA bits 0..3 = Mega pins 22..25 (LED 1..4). The whole of PORTA is written by the timer
// interrupt: pins 26..29 (PA4..PA7) are driven low and must not be used for anything else.
#if defined(__AVR__)
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>

#include "app.h"
#include "board.h"
#include "byte_ring.h"
#include "i2c_wire.h"
#include "icm20948.h"
#include "scheduler.h"

#if F_CPU != 16000000UL
#error "npulse timing assumes F_CPU = 16 MHz (Timer1 at F_CPU/8 = 2 ticks per microsecond)"
#endif

namespace npulse {
Scheduler g_sched;
App g_app;
WireBus g_i2c;
Icm20948 g_imu;
ByteRing<kHostRxRing> g_host_rx;  // UART0 -> main loop
ByteRing<kMavRxRing> g_mav_rx;    // UART1 -> main loop
// UART0 replies, main loop -> UDRE interrupt. Its indices stay below 256 (high byte always 0), so
// the interrupt never sees half of a 16-bit index write and push/pop need no atomic block here.
ByteRing<kHostTxRingUart> g_host_tx;
static_assert(kHostTxRingUart <= 256, "the UART0 transmit ring relies on 8-bit indices");
}  // namespace npulse

// The receive interrupts: the byte into its ring (a full ring drops and counts it; a hardware data
// overrun, DORn, is counted the same way). ~40 cycles with interrupts off, like the core's.
ISR(USART0_RX_vect) {
  const uint8_t lost = UCSR0A & (1 << DOR0);
  const uint8_t b = UDR0;
  if (lost) npulse::g_host_rx.note_lost();
  npulse::g_host_rx.push(b);
}
ISR(USART1_RX_vect) {
  const uint8_t lost = UCSR1A & (1 << DOR1);
  const uint8_t b = UDR1;
  if (lost) npulse::g_mav_rx.note_lost();
  npulse::g_mav_rx.push(b);
}
// UART0 data register empty: the next reply byte, or the interrupt off when the ring is empty
ISR(USART0_UDRE_vect) {
  if (npulse::g_host_tx.available()) {
    UDR0 = npulse::g_host_tx.pop();
  } else {
    UCSR0B &= (uint8_t)~(1 << UDRIE0);
  }
}

// The value the next compare interrupt writes to PORTA and the low byte of its tick (read by the
// naked interrupt below), and the state it shares with compare B.
extern "C" {
volatile uint8_t npulse_port_next = 0;
volatile uint8_t npulse_spin_lo = 0;
volatile uint8_t npulse_refilling = 0;  // a refill runs (compare B's second part)
volatile uint8_t npulse_slow = 0;       // the compare's slow part is due (compare B runs it)
volatile uint16_t npulse_slow_tcnt = 0; // TCNT1 right after that compare's port write
}

// Compare match A, kEarlyTicks (16 µs) before the edge. Assembly (issue 14: every port write pays
// it; firmware/README.md "How the edges are made exact" has the cycle counts):
//  - entered with at least NPULSE_PRE_TICKS to spare (the normal case), it runs its fast part
//    first (Scheduler::compare_fast: the next ring entry, its compare, the refill raise), then
//    waits for the exact tick (low byte of TCNT1 reaching the target; 5-cycle loop, the timer ticks
//    every 8) and writes PORTA: the fast part costs nothing beyond the early wait;
//  - entered later (another interrupt held it off), it waits, writes, then runs the fast part.
// When the fast part cannot arm the next write (a wake-up, an empty ring, a late write or entry) it
// leaves it to the slow part, and when the ring has room it raises the refill: both run in compare
// B, armed 3 ticks ahead (a software interrupt: next priority after compare A, above the UARTs,
// run right after this one returns). Its interrupt runs the slow part with interrupts off, then
// re-enables them and runs the edge generator into the ring (generation decoupled from output).
// A refill is never nested: a compare during one does not raise another. Reading TCNT1L alone uses
// Timer1's TEMP register: nothing else may access Timer1's 16-bit registers outside these
// interrupts (the refill touches none after its interrupts-off part). r24, r25, SREG saved on
// entry; the fast part saves what else it uses; r1 is not assumed zero.
#define NPULSE_PRE_TICKS 21  // the fast part before the write: up to ~155 cycles with its call (19.4 ticks)
#define NPULSE_STR2(x) #x
#define NPULSE_STR(x) NPULSE_STR2(x)
static_assert(NPULSE_PRE_TICKS + 4 <= npulse::kEarlyTicks, "the early path must fit kEarlyTicks");
#if defined(NPULSE_ISR_PROBE)  // debug build: PB7 (pin 13) high during the fast part, PB6 (12) refill
#define NPULSE_PROBE_FAST_ON "sbi %[portb], 7\n\t"
#define NPULSE_PROBE_FILL "out %[portc], r25\n\t"  // PORTC = the ring's fill after taking an entry
#define NPULSE_PROBE_FAST_OFF "cbi %[portb], 7\n\t"
#else
#define NPULSE_PROBE_FAST_ON
#define NPULSE_PROBE_FILL
#define NPULSE_PROBE_FAST_OFF
#endif

using npulse::g_sched;
ISR(TIMER1_COMPA_vect, ISR_NAKED) {
  __asm__ __volatile__(
      "push r24\n\t"
      "in r24, __SREG__\n\t"
      "push r24\n\t"
      "push r25\n\t"
      "lds r25, npulse_spin_lo\n\t"
      "lds r24, %[tcntl]\n\t"
      "sub r24, r25\n\t"  // (int8_t)(TCNT1L - target): negative while early
      "cpi r24, lo8(-" NPULSE_STR(NPULSE_PRE_TICKS) ")\n\t"
      "brlt 2f\n\t"
      // late path: wait, write, then the fast part
      "1: lds r24, %[tcntl]\n\t"
      "sub r24, r25\n\t"
      "brmi 1b\n\t"
      "lds r24, npulse_port_next\n\t"
      "out %[port], r24\n\t"
      "rcall 10f\n\t"
      "rjmp 9f\n\t"
      // early path: the fast part, then wait and write (target r18, value r19)
      "2: push r18\n\t"
      "push r19\n\t"
      "mov r18, r25\n\t"
      "lds r19, npulse_port_next\n\t"
      "rcall 10f\n\t"
      "3: lds r24, %[tcntl]\n\t"
      "sub r24, r18\n\t"
      "brmi 3b\n\t"
      "out %[port], r19\n\t"
      "pop r19\n\t"
      "pop r18\n\t"
      "9: pop r25\n\t"
      "pop r24\n\t"
      "out __SREG__, r24\n\t"
      "pop r24\n\t"
      "reti\n\t"
      // ---- the fast part (Scheduler::compare_fast, then the refill raise); uses r24, r25 and
      // saves r20..r23, r30, r31. tcnt: r23:r22, the entry's tick e: r21:r20
      "10: push r20\n\t"
      NPULSE_PROBE_FAST_ON
      "push r21\n\t"
      "push r22\n\t"
      "push r23\n\t"
      "push r30\n\t"
      "push r31\n\t"
      "lds r22, %[tcntl]\n\t"
      "lds r23, %[tcnth]\n\t"
      "lds r24, %[armed]\n\t"
      "tst r24\n\t"
      "brne 31f\n\t"
      "rjmp 20f\n\t"
      "31: lds r24, %[w16]\n\t"
      "lds r25, %[w16]+1\n\t"
      "movw r30, r22\n\t"
      "sub r30, r24\n\t"
      "sbc r31, r25\n\t"  // lag = tcnt - w16 (negative in the early path)
      "cpi r30, lo8(%[late1])\n\t"
      "ldi r25, hi8(%[late1])\n\t"
      "cpc r31, r25\n\t"
      "brlt 32f\n\t"
      "rjmp 20f\n\t"
      "32: lds r24, %[head]\n\t"
      "lds r25, %[tail]\n\t"
      "cp r24, r25\n\t"
      "brne 33f\n\t"
      "rjmp 20f\n\t"
      "33: mov r30, r24\n\t"
      "andi r30, %[mask]\n\t"
      "ldi r31, 0\n\t"
      "lsl r30\n\t"
      "rol r31\n\t"
      "subi r30, lo8(-(%[qtick]))\n\t"
      "sbci r31, hi8(-(%[qtick]))\n\t"
      "ld r20, Z\n\t"
      "ldd r21, Z+1\n\t"  // e
      "movw r30, r20\n\t"
      "sub r30, r22\n\t"
      "sbc r31, r23\n\t"
      "subi r30, lo8(%[minahead])\n\t"  // e - tcnt - kMinAheadTicks
      "sbci r31, hi8(%[minahead])\n\t"
      "cpi r30, lo8(%[range1])\n\t"
      "ldi r25, hi8(%[range1])\n\t"
      "cpc r31, r25\n\t"
      "brlo 34f\n\t"
      "rjmp 20f\n\t"
      "34: sts %[w16]+1, r21\n\t"
      "sts %[w16], r20\n\t"
      "sts npulse_spin_lo, r20\n\t"
      "mov r30, r24\n\t"
      "andi r30, %[mask]\n\t"
      "ldi r31, 0\n\t"
      "subi r30, lo8(-(%[qport]))\n\t"
      "sbci r31, hi8(-(%[qport]))\n\t"
      "ld r25, Z\n\t"
      "andi r25, %[portmask]\n\t"
      "sts %[pnext], r25\n\t"
      "sts npulse_port_next, r25\n\t"
      "subi r20, lo8(%[early])\n\t"
      "sbci r21, hi8(%[early])\n\t"
      "sts %[ocr1ah], r21\n\t"  // 16-bit write: high byte first
      "sts %[ocr1al], r20\n\t"
      "inc r24\n\t"
      "sts %[head], r24\n\t"
      // the refill raise: ring fill <= kRingCap - kRefillBatch, no refill running, not raised yet
      "lds r25, %[tail]\n\t"
      "sub r25, r24\n\t"
      NPULSE_PROBE_FILL
      "cpi r25, %[fill1]\n\t"
      "brsh 29f\n\t"
      "lds r25, npulse_refilling\n\t"
      "tst r25\n\t"
      "brne 29f\n\t"
      "lds r25, %[timsk]\n\t"
      "sbrc r25, %[ocie1b]\n\t"
      "rjmp 29f\n\t"
      "rjmp 25f\n\t"
      "20: ldi r24, 1\n\t"  // slow: compare B runs it
      "sts npulse_slow, r24\n\t"
      "sts npulse_slow_tcnt+1, r23\n\t"
      "sts npulse_slow_tcnt, r22\n\t"
      "25: lds r30, %[tcntl]\n\t"  // raise compare B: a match 3 ticks from now, its old flag cleared
      "lds r31, %[tcnth]\n\t"
      "adiw r30, 3\n\t"
      "sts %[ocr1bh], r31\n\t"
      "sts %[ocr1bl], r30\n\t"
      "ldi r25, %[ocf1b]\n\t"
      "out %[tifr], r25\n\t"
      "lds r25, %[timsk]\n\t"
      "ori r25, %[ocie1bm]\n\t"
      "sts %[timsk], r25\n\t"
      "29: pop r31\n\t"
      "pop r30\n\t"
      "pop r23\n\t"
      "pop r22\n\t"
      "pop r21\n\t"
      NPULSE_PROBE_FAST_OFF
      "pop r20\n\t"
      "ret\n\t" ::[port] "I"(_SFR_IO_ADDR(PORTA)), [portb] "I"(_SFR_IO_ADDR(PORTB)), [portc] "I"(_SFR_IO_ADDR(PORTC)),
      [tcntl] "i"(_SFR_MEM_ADDR(TCNT1L)), [tcnth] "i"(_SFR_MEM_ADDR(TCNT1H)),
      [ocr1al] "i"(_SFR_MEM_ADDR(OCR1AL)), [ocr1ah] "i"(_SFR_MEM_ADDR(OCR1AH)),
      [ocr1bl] "i"(_SFR_MEM_ADDR(OCR1BL)), [ocr1bh] "i"(_SFR_MEM_ADDR(OCR1BH)),
      [timsk] "i"(_SFR_MEM_ADDR(TIMSK1)), [tifr] "I"(_SFR_IO_ADDR(TIFR1)),
      [ocie1b] "I"(OCIE1B), [ocie1bm] "M"(1 << OCIE1B), [ocf1b] "M"(1 << OCF1B),
      [armed] "i"(&g_sched.armed_ring_), [w16] "i"(&g_sched.w16_), [pnext] "i"(&g_sched.port_next_),
      [head] "i"(&g_sched.q_head_), [tail] "i"(&g_sched.q_tail_), [qtick] "i"(g_sched.q_tick_),
      [qport] "i"(g_sched.q_port_), [mask] "M"(npulse::kRingLen - 1),
      [portmask] "M"((uint8_t)~npulse::kFillerFlag), [early] "i"(npulse::kEarlyTicks),
      [late1] "i"(npulse::kLateWriteTicks + 1), [minahead] "i"(npulse::kMinAheadTicks),
      [range1] "i"(npulse::kStartLeadTicks - npulse::kMinAheadTicks + 1),
      [fill1] "M"(npulse::kRingLen - 1 - npulse::kRefillBatch + 1));
}

// Compare B: the compare's slow part (when due), then the refill: the edge generator fills the
// ring, preemptible by every other interrupt (compares included, whose slow part then runs in a
// nested compare B that does not refill).
ISR(TIMER1_COMPB_vect) {
  TIMSK1 &= (uint8_t)~(1 << OCIE1B);
  if (npulse_slow) {
    npulse_slow = 0;
    const uint16_t tnow = TCNT1;
    OCR1A = npulse::g_sched.compare_slow(npulse_slow_tcnt, tnow);
    npulse_port_next = npulse::g_sched.port_next();
    npulse_spin_lo = npulse::g_sched.spin_lo();
  }
  if (npulse_refilling || !npulse::g_sched.wants_refill()) return;
  npulse_refilling = 1;
  // its `now`: the armed write (an abort's dark write, a wake-up or the next entry); a
  // transmission started from an empty ring begins kStartLeadTicks after it (scheduler.cpp)
  const uint32_t now = npulse::g_sched.write_tick();
  sei();
#if defined(NPULSE_ISR_PROBE)
  PORTB |= (1 << PB6);
#endif
  npulse::g_sched.refill(now);
#if defined(NPULSE_ISR_PROBE)
  PORTB &= (uint8_t)~(1 << PB6);
#endif
  cli();
  npulse_refilling = 0;
}

static uint8_t read_eeprom(uint16_t addr, const void*) {
  return eeprom_read_byte((const uint8_t*)(uintptr_t)addr);
}

// the authentication key and counter reservation (src/auth.h) at the end of the EEPROM
static uint8_t auth_eeprom_read(uint16_t addr, void*) { return eeprom_read_byte((const uint8_t*)(uintptr_t)addr); }
static void auth_eeprom_write(uint16_t addr, uint8_t v, void*) { eeprom_update_byte((uint8_t*)(uintptr_t)addr, v); }
static const npulse::AuthStore g_auth_store = {auth_eeprom_read, auth_eeprom_write, nullptr};
// the script may use the EEPROM below it (all of it without link.auth)
static constexpr uint16_t kScriptEepromBytes =
    (uint16_t)(E2END + 1 - (npulse::kAuthEnabled ? npulse::kAuthEepromBytes : 0));

namespace npulse {

static void uart_begin() {
  // U2X (8 samples per bit): UBRR = F_CPU / (8 baud) - 1, rounded: 115200 -> 16 (117,647 baud,
  // +2.1 %, as the core's Serial), 57600 -> 34 (57,143 baud, -0.8 %)
  UCSR0A = (1 << U2X0);
  UBRR0 = 16;
  UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);  // 8N1
  UCSR0B = (1 << RXEN0) | (1 << TXEN0) | (1 << RXCIE0);
  UCSR1A = (1 << U2X1);
  UBRR1 = 34;
  UCSR1C = (1 << UCSZ11) | (1 << UCSZ10);
  UCSR1B = (1 << RXEN1) | (1 << TXEN1) | (1 << RXCIE1);
}

void board_setup() {
  g_host_rx.reset();
  g_mav_rx.reset();
  g_host_tx.reset();
  uart_begin();
  PORTA = 0;
  DDRA = 0xFF;  // PA0..PA3 LEDs; PA4..PA7 driven low (the ISR writes the whole port)
#if defined(NPULSE_ISR_PROBE)
  DDRB |= (1 << PB7) | (1 << PB6) | (1 << PB5) | (1 << PB4) | (1 << PB2) | (1 << PB1) | (1 << PB0);
  DDRC = 0xFF;
#endif
  g_sched.init();
  g_i2c.begin(400000);
  g_imu.init(&g_i2c);
  g_app.init(&g_sched, read_eeprom, nullptr, kScriptEepromBytes, &g_imu);
  if (kAuthEnabled) g_app.auth().init(&g_auth_store, kScriptEepromBytes);
  g_app.poll(0);  // first transmission pending before the timer starts

  uint8_t sreg = SREG;
  cli();
  TCCR1A = 0;  // normal mode (the Arduino core set up 8-bit PWM)
  TCCR1B = 0;
  TCCR1C = 0;
  TCNT1 = 0;
  TIFR1 = 0xFF;  // clear pending flags
  OCR1A = g_sched.start(TCNT1);
  npulse_port_next = g_sched.port_next();
  npulse_spin_lo = g_sched.spin_lo();
  TIMSK1 = (1 << OCIE1A);  // OCIE1B: raised by the compare A body when the ring has room
  TCCR1B = (1 << CS11);  // F_CPU / 8 = 2 MHz
  SREG = sreg;
}

void board_loop(uint32_t now_ms) {
#if defined(NPULSE_TEST_IRQ_HOLD)  // test build: interrupts off while PC0 (pin 37) is high (harness
  if (PINC & 1) {                   // --irq-hold-at-us): a late LED interrupt, issue 15.9
    cli();
    while (PINC & 1) {
    }
    sei();
  }
#endif
#if defined(NPULSE_ISR_PROBE)  // debug build: PB4 (pin 10) toggles once per main-loop iteration
  PINB = (1 << PB4);
#endif
  // bytes lost to a full ring since the last pass: counted (SPEC 6)
  static uint16_t host_lost_seen = 0, mav_lost_seen = 0;
  const uint16_t host_lost = g_host_rx.dropped(), mav_lost = g_mav_rx.dropped();
  if (host_lost != host_lost_seen) g_app.host().note_rx_lost((uint16_t)(host_lost - host_lost_seen));
  if (mav_lost != mav_lost_seen) g_app.on_mavlink_overrun((uint16_t)(mav_lost - mav_lost_seen));
  host_lost_seen = host_lost;
  mav_lost_seen = mav_lost;
#if defined(NPULSE_ISR_PROBE)  // PB1 high while host bytes are parsed, PB0 MAVLink bytes, PB2 the poll
  PINB = (1 << PB1);           // (toggles by PINB writes: atomic, the interrupts write PORTB too)
#endif
  ring_drain(g_host_rx, kRxBytesPerPass, [](uint8_t b) { g_app.on_host_byte(b); });
#if defined(NPULSE_ISR_PROBE)
  PINB = (1 << PB1) | (1 << PB0);
#endif
  ring_drain(g_mav_rx, kRxBytesPerPass, [](uint8_t b) { g_app.on_mavlink_byte(b); });
#if defined(NPULSE_ISR_PROBE)
  PINB = (1 << PB0) | (1 << PB2);
#endif
  g_app.poll(now_ms);
#if defined(NPULSE_ISR_PROBE)
  PINB = (1 << PB2);
#endif
  // host-link replies: only what fits in the transmit ring, never waiting
  bool queued = false;
  while (g_app.host().tx_available() && g_host_tx.available() < g_host_tx.capacity()) {
    g_host_tx.push(g_app.host().tx_pop());
    queued = true;
  }
  if (queued) {  // UDRE interrupt on (read-modify-write of a memory-mapped register: interrupts off)
    const uint8_t sreg = SREG;
    cli();
    UCSR0B |= (1 << UDRIE0);
    SREG = sreg;
  }
#if defined(NPULSE_I2C_STRESS)  // test build: keep the I2C bus busy all the time
  ImuReading r;
  g_imu.read(r);
#endif
}
uint16_t board_host_rx_max_fill() { return g_host_rx.max_fill(); }
uint16_t board_mav_rx_max_fill() { return g_mav_rx.max_fill(); }
uint16_t board_host_rx_lost() { return g_host_rx.dropped(); }

}  // namespace npulse
#endif  // __AVR__
