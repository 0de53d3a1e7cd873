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
}  // namespace npulse

// The value the next compare interrupt writes to PORTA (read by the naked trampoline below).
extern "C" {
volatile uint8_t npulse_port_next = 0;
}

// Compare match A (kEarlyTicks before the edge): the naked trampoline waits for the exact tick (low
// byte of TCNT1 reaching npulse_spin_lo; 5-cycle loop, the timer ticks every 8), writes PORTA from the
// precomputed value, then jumps to the C++ body, which takes the next entry of the scheduler's ring
// and arms its compare (short, constant time, no calls: it saves only the registers it uses). When
// the ring has room it raises the refill: compare B armed 2 ticks ahead (a software interrupt, run
// right after this one returns), whose interrupt re-enables interrupts and runs the edge generator
// into the ring (issue 14: generation decoupled from output; the port writes cost the compare
// interrupt only). A refill is never nested: a compare during one does not raise another. Reading
// TCNT1L alone uses Timer1's TEMP register: nothing else may access Timer1's 16-bit registers
// outside these interrupts (the refill interrupt touches none after its first instructions).
extern "C" void __vector_npulse_timer1_body(void) __attribute__((signal, used, externally_visible));

extern "C" {
volatile uint8_t npulse_spin_lo = 0;
}

// Ticks of work the early path does before its port write (the call of the body: ~170 cycles);
// entered with less slack than this, the interrupt writes first.
#define NPULSE_PRE_TICKS 24
#define NPULSE_STR2(x) #x
#define NPULSE_STR(x) NPULSE_STR2(x)
static_assert(NPULSE_PRE_TICKS + 4 <= npulse::kEarlyTicks, "the early path must fit kEarlyTicks");

ISR(TIMER1_COMPA_vect, ISR_NAKED) {
  __asm__ __volatile__(
      "push r24\n\t"
      "in r24, __SREG__\n\t"
      "push r24\n\t"
      "push r25\n\t"
      "lds r25, npulse_spin_lo\n\t"
      "lds r24, %[tcntl]\n\t"
      "sub r24, r25\n\t"  // (int8_t)(TCNT1L - spin_lo): negative while early
      "cpi r24, lo8(-" NPULSE_STR(NPULSE_PRE_TICKS) ")\n\t"
      "brlt 2f\n\t"  // early enough: the body first, in the wait (issue 14)
      // late path (another interrupt held this one off): write on the tick, then the body
      "1: lds r24, %[tcntl]\n\t"
      "sub r24, r25\n\t"
      "brmi 1b\n\t"  // until (int8_t)(TCNT1L - spin_lo) >= 0
      "lds r24, npulse_port_next\n\t"
      "out %[port], r24\n\t"
      "pop r25\n\t"
      "pop r24\n\t"
      "out __SREG__, r24\n\t"
      "pop r24\n\t"
      "jmp __vector_npulse_timer1_body\n\t"
      // early path: keep this write's value (r23) and tick (r25; the body saves what it uses), run
      // the body (it arms the next compare; its reti is followed by cli at once: no interrupt runs
      // in between), then wait for the tick and write
      "2: push r23\n\t"
      "lds r23, npulse_port_next\n\t"
      "call __vector_npulse_timer1_body\n\t"
      "cli\n\t"
      "3: lds r24, %[tcntl]\n\t"
      "sub r24, r25\n\t"
      "brmi 3b\n\t"
      "out %[port], r23\n\t"
      "pop r23\n\t"
      "pop r25\n\t"
      "pop r24\n\t"
      "out __SREG__, r24\n\t"
      "pop r24\n\t"
      "reti\n\t" ::[port] "I"(_SFR_IO_ADDR(PORTA)),
      [tcntl] "i"(_SFR_MEM_ADDR(TCNT1L)));
}

static volatile uint8_t g_refilling = 0;
static volatile uint8_t g_slow = 0;  // the compare's slow part is due (compare B runs it)
static uint16_t g_slow_tcnt;         // TCNT1 right after that compare's port write

// Raise compare B: a match 3 ticks from now (the flag of an old one cleared first). Its interrupt
// has the next priority after compare A, above the UARTs, so it runs right after this one returns.
static inline __attribute__((always_inline)) void raise_compare_b() {
  OCR1B = (uint16_t)(TCNT1 + 3);
  TIFR1 = (1 << OCF1B);
  TIMSK1 |= (1 << OCIE1B);
}

void __vector_npulse_timer1_body(void) {
#if defined(NPULSE_ISR_PROBE)  // debug build: PB7 (pin 13) high during the compare body, PB6 (12) refill
  PORTB |= (1 << PB7);
#endif
  const uint16_t tcnt = TCNT1;  // the actual time, right after the port write: a late entry shows
  uint16_t ocr;
  if (npulse::g_sched.compare_fast(tcnt, &ocr)) {
    OCR1A = ocr;
    npulse_port_next = npulse::g_sched.port_next();
    npulse_spin_lo = npulse::g_sched.spin_lo();
    if (!g_refilling && !(TIMSK1 & (1 << OCIE1B)) &&
        npulse::g_sched.ring_fill() <= npulse::kRingLen - 1 - npulse::kRefillBatch)
      raise_compare_b();
  } else {
    g_slow = 1;
    g_slow_tcnt = tcnt;
    raise_compare_b();
  }
#if defined(NPULSE_ISR_PROBE)
  PORTB &= (uint8_t)~(1 << PB7);
#endif
}

// Compare B: the compare's slow part (when due), then the refill: the edge generator fills the
// ring, preemptible by every other interrupt (compares included, whose slow part then runs in a
// nested compare B that does not refill).
ISR(TIMER1_COMPB_vect) {
  TIMSK1 &= (uint8_t)~(1 << OCIE1B);
  if (g_slow) {
    g_slow = 0;
    const uint16_t tnow = TCNT1;
    OCR1A = npulse::g_sched.compare_slow(g_slow_tcnt, tnow);
    npulse_port_next = npulse::g_sched.port_next();
    npulse_spin_lo = npulse::g_sched.spin_lo();
  }
  if (g_refilling || !npulse::g_sched.wants_refill()) return;
  g_refilling = 1;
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
  g_refilling = 0;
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

void board_setup() {
  PORTA = 0;
  DDRA = 0xFF;  // PA0..PA3 LEDs; PA4..PA7 driven low (the ISR writes the whole port)
#if defined(NPULSE_ISR_PROBE)
  DDRB |= (1 << PB7) | (1 << PB6) | (1 << PB5);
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
  g_app.poll(now_ms);
#if defined(NPULSE_I2C_STRESS)  // test build: keep the I2C bus busy all the time
  ImuReading r;
  g_imu.read(r);
#endif
}
void board_host_byte(uint8_t b) { g_app.on_host_byte(b); }
int board_host_tx() { return g_app.host().tx_available() ? g_app.host().tx_pop() : -1; }
void board_mavlink_byte(uint8_t b) { g_app.on_mavlink_byte(b); }
void board_mavlink_overrun() { g_app.on_mavlink_overrun(); }

}  // namespace npulse
#endif  // __AVR__
