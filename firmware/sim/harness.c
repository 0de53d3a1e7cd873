/*
 * npulse simavr harness: runs the real firmware ELF on an emulated ATmega2560 (16 MHz) and records
 * every edge of the LED pins (PORTA 0..3 by default) with its CPU cycle.
 *
 *   npulse_harness FIRMWARE.elf --time-us N [options]
 *     --time-us N        simulated time to run, µs (required)
 *     --csv FILE         edges as CSV `led,t_us,level` (led 0-based, level 1 = rising, t_us = cycle /
 *                        (F/1e6) rounded down), the format of npulse's Python timeline CSV; '-' = stdout
 *     --cycles           add a 4th column `cycle` (exact CPU cycle of the port write)
 *     --eeprom FILE      load FILE (raw bytes) into EEPROM at address 0 before running
 *     --uart0 FILE       bytes fed into UART0 (host link), paced by the UART's XON/XOFF flow IRQs
 *     --uart1 FILE       bytes fed into UART1 (MAVLink), same pacing
 *     --uart0-timed FILE like --uart0, but FILE holds chunks released at given times: records of
 *                        u64 t_us (LE), u32 length (LE), the bytes (likewise --uart1-timed)
 *     --uart0-out FILE   bytes the firmware transmits on UART0 (likewise --uart1-out)
 *     --feed-at-us N     start feeding the UART inputs at this simulated time (default 0)
 *     --icm              attach an emulated ICM-20948 (+ AK09916) to the TWI bus (icm20948_model.c)
 *     --icm-addr N       its 7-bit address (default 0x68)
 *     --icm-accel X,Y,Z  its accelerometer values, m/s^2 (default 0,0,9.80665)
 *     --icm-gyro X,Y,Z   gyroscope, rad/s (default 0,0,0);  --icm-mag X,Y,Z  magnetometer, µT
 *     --icm-off-at-us N  the IMU stops answering at this time (--icm-on-at-us N: answers again)
 *     --irq-hold-at-us T --irq-hold-us D   drive PC0 (Mega pin 37) high from T for D µs: the test
 *                        build -DNPULSE_TEST_IRQ_HOLD holds interrupts off while it is high (a late
 *                        LED interrupt, issue 15.9)
 *     --port-state X     at the end, print `harness: port X PORT=0x.. DDR=0x.. PIN=0x..` on stderr
 *     --port X           LED port letter (default A);  --leds N  LED pins 0..N-1 (default 4)
 *     --mcu NAME         default atmega2560;  --freq HZ  default 16000000
 *     --stack            sample the stack pointer every 32 cycles and report the deepest stack
 *     --quiet            no summary on stderr
 *     --uart0-pty PATH   a pseudo-terminal for UART0 (host link), its slave device symlinked at PATH:
 *                        what a program writes to PATH goes into UART0 (same flow-controlled pacing),
 *                        what the firmware sends comes out of PATH (likewise --uart1-pty). With a pty
 *                        the run is paced to the wall clock (see below).
 * simavr itself prints a few lines on stdout while loading: use --csv FILE rather than '-' for parsing.
 * Exit status: 0 ok (also when stopped by SIGTERM/SIGINT), 1 usage or load error, 2 the simulated
 * CPU crashed or stopped early.
 *
 * Live serial link (--uart0-pty): the firmware's host link on a pseudo-terminal, for a real host
 * program (npulse bridge --serial PATH, pyserial, picocom) instead of prepared input files:
 *
 *   build/sim/npulse_harness build/firmware/npulse_tx.elf --time-us 600000000 \
 *       --uart0-pty /tmp/npulse-tx --csv edges.csv &
 *   npulse bridge --mavlink tests/data/mavlink/ardusub_rov_real.tlog --fast --duration 20 \
 *       --serial /tmp/npulse-tx --settle 0
 *   kill -TERM %1        # ends the run: edges.csv is written, the symlink removed
 *
 * The pty is raw (no echo, no line editing; the baud rate set on it is ignored: the emulated UART
 * runs at the firmware's own 115200). Emulated time is held to the wall clock (never more than
 * 0.5 ms ahead; if the host is slower than real time it lags instead), so host-side timeouts behave
 * as with the board. The run ends after --time-us of emulated time or at SIGTERM/SIGINT, then
 * writes --csv (edge times since the emulated boot) as usual. The harness keeps the slave side open
 * itself, so a host may close and reopen PATH at any time (the board does not reset on open:
 * no --settle needed); replies the firmware sends while no host is reading wait in the pty
 * (up to its buffer, then they are dropped and counted) and are read by the next opener.
 */
#define _GNU_SOURCE /* posix_openpt, ptsname, cfmakeraw */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_eeprom.h"
#include "avr_ioport.h"
#include "avr_twi.h"
#include "avr_uart.h"
#include "icm20948_model.h"
#include "sim_avr.h"
#include "sim_elf.h"

#define MAX_LEDS 8

typedef struct {
  uint64_t cycle;
  uint8_t led, level;
} edge_t;

static edge_t *g_edges;
static size_t g_n_edges, g_cap_edges;
static uint8_t g_level[MAX_LEDS];
static avr_t *g_avr;

static void on_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  uint8_t led = (uint8_t)(uintptr_t)param;
  uint8_t level = value ? 1 : 0;
  if (level == g_level[led]) return;  // rewrites of an unchanged level are not edges
  g_level[led] = level;
  if (g_n_edges == g_cap_edges) {
    g_cap_edges = g_cap_edges ? 2 * g_cap_edges : 4096;
    g_edges = realloc(g_edges, g_cap_edges * sizeof *g_edges);
    if (!g_edges) {
      perror("realloc");
      exit(1);
    }
  }
  g_edges[g_n_edges++] = (edge_t){g_avr->cycle, led, level};
}

/* ---- UART feeding (flow-controlled) and capture ----
 * Bytes go into the UART model's input FIFO only while the firmware has the receiver enabled and the
 * FIFO has room: XOFF (FIFO full) stops the feed, XON or a periodic check (the model raises XON only
 * when the firmware polls UCSRnA with an empty FIFO) resumes it. The model then hands the firmware one
 * byte per byte time at the configured baud rate, so a topped-up FIFO is input at full line rate. */
typedef struct {
  uint64_t cycle; /* released at this CPU cycle ... */
  size_t end;     /* ... the data up to this offset */
} release_t;

typedef struct {
  int index;
  avr_uart_t *model;
  uint8_t *data;
  size_t len, pos;
  release_t *rel;
  size_t n_rel;
  int xoff;
  FILE *out;
  avr_irq_t *input;
  uint64_t sent, received, first_cycle, last_cycle;
  /* --uartN-pty: data/len/pos is a growing buffer of what the host wrote (not yet fed) */
  int pty;                 /* pty master fd, -1 without a pty */
  int pty_hold;            /* our own fd of the slave side: the master never sees a hangup */
  const char *pty_link;    /* the symlink to the slave device */
  char pty_name[128];      /* the slave device */
  size_t cap;              /* of data */
  uint8_t txbuf[4096];     /* what the firmware sent, not yet written to the master */
  size_t tx_n;
  uint64_t pty_in, tx_dropped;
} uart_t;

static uart_t g_uart[2];
static uint64_t g_feed_at_cycle;
#define FEED_CHECK_CYCLES 1600 /* 100 µs at 16 MHz */

static int fifo_full(const uart_fifo_t *c) { /* as fifo_declare.h's isfull (not exported) */
  return ((c->write + 1) & (uart_fifo_fifo_size - 1)) == c->read;
}

static size_t released(const uart_t *u) {
  if (u->pty >= 0) return u->len; /* a pty: everything the host has written */
  size_t end = 0;
  for (size_t i = 0; i < u->n_rel && u->rel[i].cycle <= g_avr->cycle; ++i) end = u->rel[i].end;
  return end;
}

static void uart_pump(uart_t *u) {
  if (!u->data) return;
  if (!avr_regbit_get(g_avr, u->model->rxen)) return; /* the model drops bytes while RX is off */
  const size_t limit = released(u);
  while (!u->xoff && u->pos < limit && !fifo_full(&u->model->input)) {
    if (!u->sent) u->first_cycle = g_avr->cycle;
    u->last_cycle = g_avr->cycle;
    avr_raise_irq(u->input, u->data[u->pos++]); /* may call on_xoff re-entrantly */
    u->sent++;
  }
}
static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value;
  uart_t *u = param;
  u->xoff = 0;
  uart_pump(u);
}
static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value;
  ((uart_t *)param)->xoff = 1;
}
static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  uart_t *u = param;
  u->received++;
  if (u->out) fputc((int)(value & 0xFF), u->out);
  if (u->pty >= 0) {
    if (u->tx_n < sizeof u->txbuf) u->txbuf[u->tx_n++] = (uint8_t)value;
    else u->tx_dropped++; /* nobody reads the pty: its buffer and ours are full */
  }
}
static avr_cycle_count_t feed_check(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr;
  uart_t *u = param;
  if (u->pty < 0 && u->pos >= u->len) return 0; /* done: no more checks (a pty never is) */
  if (!fifo_full(&u->model->input)) u->xoff = 0;
  uart_pump(u);
  return when + FEED_CHECK_CYCLES;
}

/* ---- pseudo-terminal link (--uartN-pty), paced to the wall clock ---- */
#define PTY_SYNC_CYCLES 8000         /* 500 µs at 16 MHz: pty I/O and the wall-clock check */
#define PTY_MAX_PENDING (256 * 1024) /* host bytes buffered here before we stop reading the pty */
static volatile sig_atomic_t g_stop;
static int g_paced;
static struct timespec g_wall0;
static uint32_t g_freq;

static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

static int64_t wall_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)(t.tv_sec - g_wall0.tv_sec) * 1000000000LL + (t.tv_nsec - g_wall0.tv_nsec);
}

static void pty_open(uart_t *u, const char *link) {
  int m = posix_openpt(O_RDWR | O_NOCTTY);
  if (m < 0 || grantpt(m) != 0 || unlockpt(m) != 0 || !ptsname(m)) {
    fprintf(stderr, "harness: cannot create a pseudo-terminal: %s\n", strerror(errno));
    exit(1);
  }
  snprintf(u->pty_name, sizeof u->pty_name, "%s", ptsname(m));
  int s = open(u->pty_name, O_RDWR | O_NOCTTY);
  struct termios t;
  if (s < 0 || tcgetattr(s, &t) != 0) {
    fprintf(stderr, "harness: %s: %s\n", u->pty_name, strerror(errno));
    exit(1);
  }
  cfmakeraw(&t);
  cfsetispeed(&t, B115200);
  cfsetospeed(&t, B115200);
  tcsetattr(s, TCSANOW, &t);
  fcntl(m, F_SETFL, fcntl(m, F_GETFL) | O_NONBLOCK);
  fcntl(m, F_SETFD, FD_CLOEXEC);
  fcntl(s, F_SETFD, FD_CLOEXEC);
  /* the symlink is replaced atomically, so a new run can take over the same path */
  size_t n = strlen(link) + 32;
  char *tmp = malloc(n);
  snprintf(tmp, n, "%s.tmp%ld", link, (long)getpid());
  unlink(tmp);
  if (symlink(u->pty_name, tmp) != 0 || rename(tmp, link) != 0) {
    fprintf(stderr, "harness: cannot link %s -> %s: %s\n", link, u->pty_name, strerror(errno));
    unlink(tmp);
    exit(1);
  }
  free(tmp);
  u->pty = m;
  u->pty_hold = s;
  u->pty_link = link;
  u->cap = 4096;
  u->data = malloc(u->cap);
  u->len = u->pos = 0;
}

static void pty_close(uart_t *u) {
  if (u->pty < 0) return;
  char target[sizeof u->pty_name];
  ssize_t n = readlink(u->pty_link, target, sizeof target - 1);
  if (n > 0) {
    target[n] = 0;
    if (!strcmp(target, u->pty_name)) unlink(u->pty_link); /* still ours: remove it */
  }
  close(u->pty);
  close(u->pty_hold);
  u->pty = -1;
}

/* host -> UART: read what is there (non-blocking), then feed as the UART allows */
static void pty_read(uart_t *u) {
  if (u->pos == u->len) u->pos = u->len = 0;
  for (;;) {
    if (u->len - u->pos >= PTY_MAX_PENDING) break; /* the UART is behind: leave it in the pty */
    if (u->cap - u->len < 1024) {
      if (u->pos > 0) { /* compact */
        memmove(u->data, u->data + u->pos, u->len - u->pos);
        u->len -= u->pos;
        u->pos = 0;
      } else {
        u->data = realloc(u->data, u->cap *= 2);
        if (!u->data) {
          perror("realloc");
          exit(1);
        }
      }
    }
    ssize_t r = read(u->pty, u->data + u->len, u->cap - u->len);
    if (r <= 0) break; /* EAGAIN: nothing more; EIO: no host (cannot happen while we hold the slave) */
    u->len += (size_t)r;
    u->pty_in += (uint64_t)r;
  }
  uart_pump(u);
}

/* UART -> host */
static void pty_write(uart_t *u) {
  size_t done = 0;
  while (done < u->tx_n) {
    ssize_t w = write(u->pty, u->txbuf + done, u->tx_n - done);
    if (w <= 0) break; /* EAGAIN: the pty is full (nobody reading); kept, or dropped when ours fills */
    done += (size_t)w;
  }
  memmove(u->txbuf, u->txbuf + done, u->tx_n - done);
  u->tx_n -= done;
}

/* every PTY_SYNC_CYCLES: pty I/O, then wait (for host bytes, or the wall clock) while emulated time
   is ahead of real time */
static avr_cycle_count_t pty_sync(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)param;
  for (int i = 0; i < 2; ++i)
    if (g_uart[i].pty >= 0) {
      pty_write(&g_uart[i]);
      pty_read(&g_uart[i]);
    }
  const int64_t emu = (int64_t)((double)avr->cycle * 1e9 / g_freq);
  while (!g_stop) {
    int64_t ahead = emu - wall_ns();
    if (ahead <= 0) break;
    struct pollfd fds[2];
    uart_t *who[2];
    nfds_t n = 0;
    for (int i = 0; i < 2; ++i)
      if (g_uart[i].pty >= 0 && g_uart[i].len - g_uart[i].pos < PTY_MAX_PENDING) {
        fds[n] = (struct pollfd){.fd = g_uart[i].pty, .events = POLLIN};
        who[n++] = &g_uart[i];
      }
    struct timespec ts = {(time_t)(ahead / 1000000000LL), (long)(ahead % 1000000000LL)};
    int r = ppoll(fds, n, &ts, NULL);
    if (r <= 0) continue; /* timeout (or EINTR: g_stop is checked) */
    int got = 0;
    for (nfds_t k = 0; k < n; ++k)
      if (fds[k].revents & POLLIN) {
        pty_read(who[k]);
        got = 1;
      }
    if (!got) nanosleep(&ts, NULL); /* POLLHUP/POLLERR only: do not spin */
  }
  return when + PTY_SYNC_CYCLES;
}

static avr_uart_t *find_uart(avr_t *avr, char name) {
  for (avr_io_t *io = avr->io_port; io; io = io->next)
    if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == name) return (avr_uart_t *)io;
  return NULL;
}

static uint8_t *read_file(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "harness: %s: %s\n", path, strerror(errno));
    exit(1);
  }
  size_t cap = 4096, n = 0;
  uint8_t *buf = malloc(cap);
  for (;;) {
    if (n == cap) buf = realloc(buf, cap *= 2);
    size_t r = fread(buf + n, 1, cap - n, f);
    if (r == 0) break;
    n += r;
  }
  fclose(f);
  *len = n;
  return buf;
}

/* chunks file: records of u64 t_us, u32 length, bytes (little-endian) */
static void load_timed(uart_t *u, const char *path, uint32_t cycles_per_us) {
  size_t n;
  uint8_t *raw = read_file(path, &n);
  u->data = malloc(n ? n : 1);
  u->len = 0;
  size_t cap = 16;
  u->rel = malloc(cap * sizeof *u->rel);
  for (size_t o = 0; o + 12 <= n;) {
    uint64_t t = 0;
    uint32_t len = 0;
    for (int i = 7; i >= 0; --i) t = (t << 8) | raw[o + i];
    for (int i = 3; i >= 0; --i) len = (len << 8) | raw[o + 8 + i];
    o += 12;
    if (o + len > n) {
      fprintf(stderr, "harness: %s: truncated chunk\n", path);
      exit(1);
    }
    memcpy(u->data + u->len, raw + o, len);
    u->len += len;
    o += len;
    if (u->n_rel == cap) u->rel = realloc(u->rel, (cap *= 2) * sizeof *u->rel);
    u->rel[u->n_rel++] = (release_t){t * cycles_per_us, u->len};
    if (u->n_rel > 1 && u->rel[u->n_rel - 1].cycle < u->rel[u->n_rel - 2].cycle) {
      fprintf(stderr, "harness: %s: chunk times must not decrease\n", path);
      exit(1);
    }
  }
  free(raw);
}

static void setup_uart(avr_t *avr, uart_t *u, int index, const char *in, const char *timed, const char *out,
                       const char *pty, uint32_t cycles_per_us) {
  u->index = index;
  u->pty = u->pty_hold = -1;
  char name = (char)('0' + index);
  u->model = find_uart(avr, name);
  u->input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_INPUT);
  avr_irq_t *o = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_OUTPUT);
  avr_irq_t *xon = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_OUT_XON);
  avr_irq_t *xoff = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(name), UART_IRQ_OUT_XOFF);
  if (!u->model || !u->input || !o || !xon || !xoff) {
    fprintf(stderr, "harness: no UART%d on this MCU\n", index);
    exit(1);
  }
  uint32_t flags = 0;
  /* no line dumping of the firmware's output on the console */
  if (avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS(name), &flags) == 0) {
    flags &= ~(uint32_t)AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(name), &flags);
  }
  if (out) {
    u->out = strcmp(out, "-") ? fopen(out, "wb") : stdout;
    if (!u->out) {
      fprintf(stderr, "harness: %s: %s\n", out, strerror(errno));
      exit(1);
    }
  }
  avr_irq_register_notify(o, on_uart_out, u);
  if ((in != NULL) + (timed != NULL) + (pty != NULL) > 1) {
    fprintf(stderr, "harness: --uart%d, --uart%d-timed and --uart%d-pty exclude each other\n", index, index, index);
    exit(1);
  }
  if (pty) {
    pty_open(u, pty);
  } else if (in) {
    u->data = read_file(in, &u->len);
    u->rel = malloc(sizeof *u->rel);
    u->rel[0] = (release_t){g_feed_at_cycle, u->len};
    u->n_rel = 1;
  } else if (timed) {
    load_timed(u, timed, cycles_per_us);
  }
  if (in || timed || pty) {
    avr_irq_register_notify(xon, on_xon, u);
    avr_irq_register_notify(xoff, on_xoff, u);
    avr_cycle_timer_register(avr, FEED_CHECK_CYCLES, feed_check, u);
  }
}

/* ---- emulated ICM-20948 on the TWI bus ---- */
static icm_model_t g_icm;
static avr_irq_t *g_twi_in;
static uint64_t g_icm_off_cycle, g_icm_on_cycle;

static void twi_reply(uint8_t msg, uint8_t addr, uint8_t data) {
  avr_raise_irq(g_twi_in, avr_twi_irq_msg(msg, addr, data));
}

/* messages from the AVR's TWI master (simavr: START carries SLA+R/W; the slave answers at once) */
static void on_twi(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  avr_twi_msg_irq_t v;
  v.u.v = value;
  uint8_t msg = v.u.twi.msg, addr = v.u.twi.addr;
  if (msg & TWI_COND_STOP) icm_model_stop(&g_icm);
  if (msg & TWI_COND_START) {
    if (icm_model_start(&g_icm, (uint8_t)(addr >> 1), addr & 1)) twi_reply(TWI_COND_ACK, addr, 1);
    return;
  }
  if (msg & TWI_COND_WRITE) {
    if (icm_model_write(&g_icm, v.u.twi.data)) twi_reply(TWI_COND_ACK, addr, 1);
  }
  if (msg & TWI_COND_READ) twi_reply(TWI_COND_READ, addr, icm_model_read(&g_icm));
}

static avr_cycle_count_t icm_presence(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr; (void)when;
  g_icm.present = param != NULL;
  return 0;
}

static void parse3(const char *s, double v[3]) {
  if (sscanf(s, "%lf,%lf,%lf", &v[0], &v[1], &v[2]) != 3) {
    fprintf(stderr, "harness: expected X,Y,Z, got %s\n", s);
    exit(1);
  }
}

static void attach_icm(avr_t *avr) {
  g_twi_in = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  avr_irq_t *out = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT);
  if (!g_twi_in || !out) {
    fprintf(stderr, "harness: no TWI on this MCU\n");
    exit(1);
  }
  avr_irq_register_notify(out, on_twi, NULL);
  if (g_icm_off_cycle) avr_cycle_timer_register(avr, g_icm_off_cycle, icm_presence, NULL);
  if (g_icm_on_cycle) avr_cycle_timer_register(avr, g_icm_on_cycle, icm_presence, (void *)1);
}

/* ---- PC0 pulse (NPULSE_TEST_IRQ_HOLD: interrupts held off while high) ---- */
static avr_irq_t *g_hold_pin;
static avr_cycle_count_t hold_pin(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr; (void)when;
  avr_raise_irq(g_hold_pin, param != NULL);
  return 0;
}

/* ---- stack depth sampling ---- */
static uint16_t g_min_sp = 0xFFFF;
static avr_cycle_count_t sample_sp(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)param;
  uint16_t sp = (uint16_t)(avr->data[R_SPL] | (avr->data[R_SPH] << 8));
  if (sp < g_min_sp && sp > 0x200) g_min_sp = sp; /* before the C runtime sets SP it reads 0 */
  return when + 32;
}

static void usage(void) {
  fprintf(stderr,
          "usage: npulse_harness FIRMWARE.elf --time-us N [--csv FILE] [--cycles] [--eeprom FILE]\n"
          "       [--uart0 FILE] [--uart1 FILE] [--uart0-timed FILE] [--uart1-timed FILE]\n"
          "       [--uart0-out FILE] [--uart1-out FILE] [--feed-at-us N] [--uart0-pty PATH] [--uart1-pty PATH]\n"
          "       [--icm] [--icm-addr 0x68] [--icm-accel X,Y,Z] [--icm-gyro X,Y,Z] [--icm-mag X,Y,Z]\n"
          "       [--icm-off-at-us N] [--icm-on-at-us N] [--irq-hold-at-us T --irq-hold-us D]\n"
          "       [--port-state X]\n"
          "       [--port A] [--leds 4] [--mcu atmega2560] [--freq 16000000] [--stack] [--quiet]\n");
  exit(1);
}

int main(int argc, char **argv) {
  const char *elf = NULL, *csv = NULL, *eeprom = NULL, *mcu = "atmega2560";
  const char *uin[2] = {NULL, NULL}, *uout[2] = {NULL, NULL}, *utimed[2] = {NULL, NULL}, *upty[2] = {NULL, NULL};
  uint64_t time_us = 0, feed_at_us = 0;
  uint32_t freq = 16000000;
  int cycles_col = 0, quiet = 0, n_leds = 4, icm = 0, stack = 0;
  char port = 'A';
  uint64_t icm_off_us = 0, icm_on_us = 0, hold_at_us = 0, hold_us = 0;
  char port_state = 0;
  icm_model_init(&g_icm, 0x68);
  g_icm.accel[2] = 9.80665;
  for (int i = 1; i < argc; ++i) {
    const char *a = argv[i];
#define ARG() (i + 1 < argc ? argv[++i] : (usage(), (char *)NULL))
    if (!strcmp(a, "--time-us")) time_us = strtoull(ARG(), NULL, 0);
    else if (!strcmp(a, "--csv")) csv = ARG();
    else if (!strcmp(a, "--cycles")) cycles_col = 1;
    else if (!strcmp(a, "--eeprom")) eeprom = ARG();
    else if (!strcmp(a, "--uart0")) uin[0] = ARG();
    else if (!strcmp(a, "--uart1")) uin[1] = ARG();
    else if (!strcmp(a, "--uart0-timed")) utimed[0] = ARG();
    else if (!strcmp(a, "--uart1-timed")) utimed[1] = ARG();
    else if (!strcmp(a, "--uart0-out")) uout[0] = ARG();
    else if (!strcmp(a, "--uart1-out")) uout[1] = ARG();
    else if (!strcmp(a, "--uart0-pty")) upty[0] = ARG();
    else if (!strcmp(a, "--uart1-pty")) upty[1] = ARG();
    else if (!strcmp(a, "--feed-at-us")) feed_at_us = strtoull(ARG(), NULL, 0);
    else if (!strcmp(a, "--icm")) icm = 1;
    else if (!strcmp(a, "--icm-addr")) g_icm.addr = (uint8_t)strtoul(ARG(), NULL, 0);
    else if (!strcmp(a, "--icm-accel")) parse3(ARG(), g_icm.accel);
    else if (!strcmp(a, "--icm-gyro")) parse3(ARG(), g_icm.gyro);
    else if (!strcmp(a, "--icm-mag")) parse3(ARG(), g_icm.mag);
    else if (!strcmp(a, "--icm-off-at-us")) icm_off_us = strtoull(ARG(), NULL, 0);
    else if (!strcmp(a, "--irq-hold-at-us")) hold_at_us = strtoull(ARG(), NULL, 0);
    else if (!strcmp(a, "--irq-hold-us")) hold_us = strtoull(ARG(), NULL, 0);
    else if (!strcmp(a, "--port-state")) port_state = ARG()[0];
    else if (!strcmp(a, "--icm-on-at-us")) icm_on_us = strtoull(ARG(), NULL, 0);
    else if (!strcmp(a, "--port")) port = ARG()[0];
    else if (!strcmp(a, "--leds")) n_leds = atoi(ARG());
    else if (!strcmp(a, "--mcu")) mcu = ARG();
    else if (!strcmp(a, "--freq")) freq = (uint32_t)strtoul(ARG(), NULL, 0);
    else if (!strcmp(a, "--quiet")) quiet = 1;
    else if (!strcmp(a, "--stack")) stack = 1;
    else if (a[0] == '-') usage();
    else if (!elf) elf = a;
    else usage();
#undef ARG
  }
  if (!elf || time_us == 0 || n_leds < 1 || n_leds > MAX_LEDS) usage();

  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(elf, &fw) != 0) {
    fprintf(stderr, "harness: cannot read %s\n", elf);
    return 1;
  }
  strncpy(fw.mmcu, mcu, sizeof fw.mmcu - 1);
  fw.frequency = freq;
  avr_t *avr = avr_make_mcu_by_name(fw.mmcu);
  if (!avr) {
    fprintf(stderr, "harness: unknown MCU %s\n", fw.mmcu);
    return 1;
  }
  g_avr = avr;
  avr_init(avr);
  avr->log = quiet ? LOG_NONE : LOG_WARNING;
  avr_load_firmware(avr, &fw);
  avr->frequency = freq;

  if (eeprom) {
    size_t len;
    uint8_t *ee = read_file(eeprom, &len);
    /* simavr 1.6's EEPROM_SET returns -1 even on success (and prints a line on stdout): verify by
       reading back. It also refuses offset + size >= the EEPROM size. */
    avr_eeprom_desc_t d = {.ee = ee, .offset = 0, .size = (uint32_t)len};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &d);
    uint8_t *back = calloc(len ? len : 1, 1);
    avr_eeprom_desc_t g = {.ee = back, .offset = 0, .size = (uint32_t)len};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &g);
    if (len == 0 || memcmp(back, ee, len) != 0) {
      fprintf(stderr, "harness: cannot load EEPROM (%zu bytes; at most EEPROM size - 1)\n", len);
      return 1;
    }
    free(back);
    free(ee);
  }

  for (int i = 0; i < n_leds; ++i) {
    avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), IOPORT_IRQ_PIN0 + i);
    if (!irq) {
      fprintf(stderr, "harness: no port %c\n", port);
      return 1;
    }
    avr_irq_register_notify(irq, on_pin, (void *)(uintptr_t)i);
  }
  g_feed_at_cycle = feed_at_us * (freq / 1000000u);
  g_freq = freq;
  for (int i = 0; i < 2; ++i)
    setup_uart(avr, &g_uart[i], i, uin[i], utimed[i], uout[i], upty[i], freq / 1000000u);
  g_paced = upty[0] || upty[1];
  for (int i = 0; i < 2; ++i)
    if (g_uart[i].pty >= 0)
      fprintf(stderr, "harness: uart%d on %s (pty %s), paced to the wall clock\n", i, g_uart[i].pty_link,
              g_uart[i].pty_name);
  if (icm) {
    g_icm_off_cycle = icm_off_us * (freq / 1000000u);
    g_icm_on_cycle = icm_on_us * (freq / 1000000u);
    attach_icm(avr);
  }

  if (hold_at_us && hold_us) {
    g_hold_pin = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('C'), IOPORT_IRQ_PIN0);
    avr_raise_irq(g_hold_pin, 0);
    avr_cycle_timer_register(avr, hold_at_us * (freq / 1000000u), hold_pin, (void *)1);
    avr_cycle_timer_register(avr, (hold_at_us + hold_us) * (freq / 1000000u), hold_pin, NULL);
  }
  if (stack) avr_cycle_timer_register(avr, 32, sample_sp, NULL);
  const uint64_t end = time_us * (uint64_t)freq / 1000000u;
  /* SIGTERM/SIGINT end the run (the CSV is still written); SIGPIPE must not kill it */
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal; /* no SA_RESTART: a wait in pty_sync returns at once */
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGINT, &sa, NULL);
  signal(SIGPIPE, SIG_IGN);
  int state = cpu_Running;
  clock_t t0 = clock();
  clock_gettime(CLOCK_MONOTONIC, &g_wall0);
  if (g_paced) avr_cycle_timer_register(avr, PTY_SYNC_CYCLES, pty_sync, NULL);
  while (avr->cycle < end && !g_stop) {
    state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) break;
  }
  double wall = (double)(clock() - t0) / CLOCKS_PER_SEC;
  double real = (double)wall_ns() / 1e9;
  if (port_state) {
    avr_ioport_state_t ps;
    if (avr_ioctl(avr, AVR_IOCTL_IOPORT_GETSTATE(port_state), &ps) == 0)
      fprintf(stderr, "harness: port %c PORT=0x%02x DDR=0x%02x PIN=0x%02x\n", port_state, (unsigned)ps.port,
              (unsigned)ps.ddr, (unsigned)ps.pin);
    else
      fprintf(stderr, "harness: no port %c\n", port_state);
  }
  for (int i = 0; i < 2; ++i)
    if (g_uart[i].pty >= 0) {
      pty_write(&g_uart[i]); /* the last replies, if the pty takes them */
      pty_close(&g_uart[i]);
    }

  if (csv) {
    FILE *f = strcmp(csv, "-") ? fopen(csv, "w") : stdout;
    if (!f) {
      fprintf(stderr, "harness: %s: %s\n", csv, strerror(errno));
      return 1;
    }
    fprintf(f, cycles_col ? "led,t_us,level,cycle\n" : "led,t_us,level\n");
    const uint64_t cpu = freq / 1000000u;
    for (size_t i = 0; i < g_n_edges; ++i) {
      const edge_t *e = &g_edges[i];
      if (cycles_col)
        fprintf(f, "%u,%llu,%u,%llu\n", e->led, (unsigned long long)(e->cycle / cpu), e->level,
                (unsigned long long)e->cycle);
      else
        fprintf(f, "%u,%llu,%u\n", e->led, (unsigned long long)(e->cycle / cpu), e->level);
    }
    if (f != stdout) fclose(f);
  }
  for (int i = 0; i < 2; ++i)
    if (g_uart[i].out && g_uart[i].out != stdout) fclose(g_uart[i].out);
  if (!quiet)
    fprintf(stderr,
            "harness: %llu cycles (%.3f s simulated) in %.2f s wall, %zu edges, state %d\n",
            (unsigned long long)avr->cycle, (double)avr->cycle / freq, wall, g_n_edges, state);
  if (!quiet && g_paced)
    fprintf(stderr, "harness: paced: %.3f s real time%s\n", real, g_stop ? ", stopped by a signal" : "");
  for (int i = 0; i < 2 && !quiet; ++i) {
    const uart_t *u = &g_uart[i];
    if (u->pty >= 0 || u->pty_link) {
      double span = (double)(u->last_cycle - u->first_cycle) / freq;
      fprintf(stderr, "harness: uart%d pty: %llu bytes from the host, fed %llu (first at %.3f s, last at %.3f s), "
              "sent by firmware %llu, dropped %llu (pty full)\n", i, (unsigned long long)u->pty_in,
              (unsigned long long)u->sent, (double)u->first_cycle / freq, (double)u->first_cycle / freq + span,
              (unsigned long long)u->received, (unsigned long long)u->tx_dropped);
      continue;
    }
    double span = (double)(u->last_cycle - u->first_cycle) / freq;
    fprintf(stderr, "harness: uart%d fed %llu/%zu bytes (%.0f B/s over %.3f s from %.3f s), sent by firmware %llu\n",
            i, (unsigned long long)u->sent, u->len, span > 0 ? (double)(u->sent - 1) / span : 0.0, span,
            (double)u->first_cycle / freq, (unsigned long long)u->received);
  }
  if (stack)
    fprintf(stderr, "harness: stack: deepest SP 0x%04x, %u bytes below RAMEND 0x%04x\n", g_min_sp,
            (unsigned)(avr->ramend - g_min_sp), avr->ramend);
  if (icm && !quiet)
    fprintf(stderr, "harness: icm %u transactions, %u register reads, %u writes\n", g_icm.transactions,
            g_icm.reads, g_icm.writes);
  if (state == cpu_Done || state == cpu_Crashed) {
    fprintf(stderr, "harness: CPU %s at cycle %llu\n", state == cpu_Crashed ? "crashed" : "stopped",
            (unsigned long long)avr->cycle);
    return 2;
  }
  return 0;
}
