/* An emulated Arduino Uno (ATmega328P at 16 MHz, simavr) running the real firmware .elf.
 *
 *   stewart_sim FIRMWARE.elf --log FILE [--no-pca9685]
 *
 * - UART0 is bridged to a pseudo-terminal (simavr's uart_pty part); the first line on stdout
 *   that starts with "PTY " names it. The host's driver opens it like a USB serial port.
 * - The six servo pins (D3 D5 D6 D9 D10 D11) are watched: every edge is logged with the
 *   emulated cycle count (16 per µs), so pulse widths are measured on the chip's own clock.
 * - Every byte the firmware reads from UDR0 and every byte it sends is logged with its cycle.
 * - An emulated PCA9685 answers at I2C address 0x40 on the TWI bus (unless --no-pca9685):
 *   a register file with the datasheet's power-on values, auto-increment, PRESCALE writable
 *   only while MODE1.SLEEP is set; every register write is logged.
 * - Lines on stdin steer the bus: "hold" holds it (as a slave holding SCL low does: a START
 *   never completes, TWINT never sets), "release" frees it, "remove" unplugs the PCA9685 (it
 *   stops acknowledging), "insert" plugs it back, power-on state. SIGTERM (or the end of
 *   stdin) writes the log and exits.
 * - The emulation is held to real time (it may run slower, never faster), so the host's
 *   timeouts mean what they say.
 * - A host that has written bytes finds them on the emulated line back to back, as a USB serial
 *   adapter sends what it holds: while the chip's receive FIFO is empty and bytes wait in the
 *   pty or in uart_pty's FIFO (its thread not scheduled yet on a busy machine), the emulation
 *   waits for them instead of letting the line idle.
 * - simavr 1.6 times every UART byte as 11 bits (it always counts a parity bit); the harness
 *   sets the byte time from the chip's own registers (UBRR0, U2X0, UCSZ0, UPM0, USBS0), so
 *   115200 baud 8N1 is 10 bits of 8 or 16 × (UBRR0 + 1) cycles, as on the real chip.
 *
 * Log lines: "E cycle channel level", "R cycle byte", "T cycle byte", "W cycle reg value",
 * "H cycle 1|0" (bus held / released), "P cycle 1|0" (PCA9685 plugged / unplugged), "END cycle".
 */
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/select.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avr_ioport.h"
#include "avr_twi.h"
#include "avr_uart.h"
#include "parts/uart_pty.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

#define F_CPU 16000000ULL
#define UDR0 0xC6
#define TWCR 0xBC
#define TWCR_TWINT 0x80
#define TWCR_TWSTA 0x20
#define TWCR_TWSTO 0x10
#define TWCR_TWEN 0x04
#define PCA_ADDR 0x40

static avr_t* avr;
static FILE* logf;
static volatile sig_atomic_t stop_flag;
static int holding;

/* ---- the servo pins ------------------------------------------------------------------- */
static const struct {
  char port;
  int bit;
} kPins[6] = {{'D', 3}, {'D', 5}, {'D', 6}, {'B', 1}, {'B', 2}, {'B', 3}};

static void on_pin(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  fprintf(logf, "E %llu %d %u\n", (unsigned long long)avr->cycle, (int)(intptr_t)param,
          value ? 1u : 0u);
}

/* ---- the UART ----------------------------------------------------------------------------- */
static avr_io_read_t udr_read_orig;
static void* udr_read_param;

static uint8_t udr_read(struct avr_t* a, avr_io_addr_t addr, void* param) {
  (void)param;
  uint8_t v = udr_read_orig(a, addr, udr_read_param);
  fprintf(logf, "R %llu %u\n", (unsigned long long)a->cycle, v);
  return v;
}

static void on_tx(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  fprintf(logf, "T %llu %u\n", (unsigned long long)avr->cycle, value & 0xFF);
}

/* The byte time the real USART takes with its current settings (datasheet 20.3.1, 20.11). */
static avr_uart_t* uart0;
static void fix_uart_timing(void) {
  const uint8_t* d = avr->data;
  uint16_t ubrr = (uint16_t)(((d[0xC5] & 0x0F) << 8) | d[0xC4]);
  uint32_t per_bit = ((d[0xC0] & 0x02) ? 8u : 16u) * (ubrr + 1u);
  uint8_t c = d[0xC2];
  uint32_t bits = 1 + (5 + ((c >> 1) & 3)) + ((c & 0x30) ? 1 : 0) + ((c & 0x08) ? 2 : 1);
  if (uart0) uart0->cycles_per_byte = (avr_cycle_count_t)per_bit * bits;
}

/* ---- the PCA9685 ---------------------------------------------------------------------- */
static struct {
  avr_irq_t* irq; /* [0] to the AVR's TWI input, [1] from its output */
  int present;
  uint8_t reg[256];
  uint8_t selected, index, ptr;
} pca;

static void pca_power_on(void) {
  memset(pca.reg, 0, sizeof pca.reg);
  pca.reg[0x00] = 0x11; /* MODE1: SLEEP | ALLCALL */
  pca.reg[0x01] = 0x04; /* MODE2: OUTDRV */
  for (int ch = 0; ch < 16; ++ch) pca.reg[0x06 + 4 * ch + 3] = 0x10; /* LEDn full off */
  pca.reg[0xFE] = 0x1E;                                              /* PRESCALE: 200 Hz */
  pca.selected = 0;
}

static void pca_write(uint8_t reg, uint8_t v) {
  if (reg == 0xFE && !(pca.reg[0] & 0x10)) return; /* PRESCALE: only while asleep */
  if (reg == 0x00) v &= 0x7F;                       /* RESTART: writing 1 clears it */
  pca.reg[reg] = v;
  fprintf(logf, "W %llu %u %u\n", (unsigned long long)avr->cycle, reg, v);
}

static void pca_advance(void) {
  if (!(pca.reg[0] & 0x20)) return; /* MODE1.AI */
  pca.ptr = (pca.ptr == 0x45 || pca.ptr == 0xFF) ? 0 : (uint8_t)(pca.ptr + 1);
}

static void pca_in(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  avr_twi_msg_irq_t m;
  m.u.v = value;
  if (!pca.present) return; /* unplugged: nobody acknowledges */
  if (m.u.twi.msg & TWI_COND_STOP) pca.selected = 0;
  if (m.u.twi.msg & TWI_COND_START) {
    pca.selected = 0;
    pca.index = 0;
    if ((m.u.twi.addr >> 1) == PCA_ADDR) {
      pca.selected = m.u.twi.addr;
      avr_raise_irq(pca.irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, pca.selected, 1));
    }
  }
  if (!pca.selected) return;
  if (m.u.twi.msg & TWI_COND_WRITE) {
    avr_raise_irq(pca.irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, pca.selected, 1));
    if (pca.index++ == 0) {
      pca.ptr = m.u.twi.data;
    } else {
      pca_write(pca.ptr, m.u.twi.data);
      pca_advance();
    }
  }
  if (m.u.twi.msg & TWI_COND_READ) {
    uint8_t v = pca.reg[pca.ptr];
    pca_advance();
    avr_raise_irq(pca.irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_READ, pca.selected, v));
  }
}

static void pca_attach(void) {
  static const char* names[2] = {"8>pca9685.out", "32<pca9685.in"};
  pca_power_on();
  pca.present = 1;
  pca.irq = avr_alloc_irq(&avr->irq_pool, 0, 2, names);
  avr_irq_register_notify(pca.irq + TWI_IRQ_OUTPUT, pca_in, NULL);
  avr_connect_irq(pca.irq + TWI_IRQ_INPUT,
                  avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
  avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT),
                  pca.irq + TWI_IRQ_OUTPUT);
}

/* ---- holding the bus ------------------------------------------------------------------ */
static avr_io_write_t twcr_write_orig;
static void* twcr_write_param;

static void twcr_write(struct avr_t* a, avr_io_addr_t addr, uint8_t v, void* param) {
  (void)param;
  if (!holding) {
    twcr_write_orig(a, addr, v, twcr_write_param);
    return;
  }
  /* SCL held low: the TWI never gets the bus, no START or STOP completes, TWINT stays 0. */
  a->data[addr] = v & (uint8_t) ~(TWCR_TWINT | TWCR_TWSTA | TWCR_TWSTO);
}

static void set_hold(int on) {
  if (on == holding) return;
  holding = on;
  fprintf(logf, "H %llu %d\n", (unsigned long long)avr->cycle, on);
  if (!on) {
    /* The bus is free again: reset the TWI as a power cycle of the bus would. */
    avr->data[TWCR] = TWCR_TWEN;
    twcr_write_orig(avr, TWCR, 0, twcr_write_param);
  }
}

/* Bytes the host wrote that have not reached the chip's receive FIFO yet. */
static int host_bytes_waiting(uart_pty_t* pty) {
  int queued = 0;
  if (ioctl(pty->port[0].s, FIONREAD, &queued) != 0) queued = 0;
  return queued > 0 || pty->pty.out.read != pty->pty.out.write;
}

static void wait_for_host_bytes(uart_pty_t* pty) {
  if (!uart0 || uart0->input.read != uart0->input.write) return;
  for (int i = 0; i < 400 && host_bytes_waiting(pty) && uart0->input.read == uart0->input.write; ++i) {
    struct timespec ts = {0, 25000};
    nanosleep(&ts, NULL);
  }
}

/* One command line from stdin, if one is waiting (non-blocking). */
static void poll_commands(void) {
  static char line[64];
  static size_t used;
  fd_set set;
  FD_ZERO(&set);
  FD_SET(0, &set);
  struct timeval none = {0, 0};
  if (select(1, &set, NULL, NULL, &none) <= 0) return;
  char c;
  ssize_t n = read(0, &c, 1);
  if (n <= 0) {
    stop_flag = 1; /* stdin closed: the test is gone */
    return;
  }
  if (c != '\n') {
    if (used < sizeof line - 1) line[used++] = c;
    return;
  }
  line[used] = 0;
  used = 0;
  if (!strcmp(line, "hold")) {
    set_hold(1);
  } else if (!strcmp(line, "release")) {
    set_hold(0);
  } else if (!strcmp(line, "remove") || !strcmp(line, "insert")) {
    pca.present = line[0] == 'i';
    if (pca.present) pca_power_on();
    fprintf(logf, "P %llu %d\n", (unsigned long long)avr->cycle, pca.present);
  }
}

/* ---- main ----------------------------------------------------------------------------- */
static void on_signal(int sig) {
  (void)sig;
  stop_flag = 1;
}

static uint64_t now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000000ULL + (uint64_t)ts.tv_nsec;
}

int main(int argc, char** argv) {
  const char* elf = NULL;
  const char* log_path = NULL;
  int with_pca = 1;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--log") && i + 1 < argc)
      log_path = argv[++i];
    else if (!strcmp(argv[i], "--no-pca9685"))
      with_pca = 0;
    else
      elf = argv[i];
  }
  if (!elf || !log_path) {
    fprintf(stderr, "usage: stewart_sim FIRMWARE.elf --log FILE [--no-pca9685]\n");
    return 2;
  }
  logf = fopen(log_path, "w");
  if (!logf) {
    perror(log_path);
    return 2;
  }
  setvbuf(logf, NULL, _IOFBF, 1 << 20);

  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(elf, &fw) != 0) {
    fprintf(stderr, "stewart_sim: cannot read %s\n", elf);
    return 2;
  }
  avr = avr_make_mcu_by_name("atmega328p");
  if (!avr) {
    fprintf(stderr, "stewart_sim: simavr has no atmega328p\n");
    return 2;
  }
  avr_init(avr);
  avr->frequency = (uint32_t)F_CPU;
  avr->log = LOG_ERROR;
  avr_load_firmware(avr, &fw);

  for (int ch = 0; ch < 6; ++ch)
    avr_irq_register_notify(
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(kPins[ch].port), kPins[ch].bit), on_pin,
        (void*)(intptr_t)ch);

  int udr = AVR_DATA_TO_IO(UDR0);
  udr_read_orig = avr->io[udr].r.c;
  udr_read_param = avr->io[udr].r.param;
  avr->io[udr].r.c = udr_read;
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_tx,
                          NULL);
  for (avr_io_t* io = avr->io_port; io; io = io->next)
    if (!strcmp(io->kind, "uart") && ((avr_uart_t*)io)->name == '0') uart0 = (avr_uart_t*)io;

  int twcr = AVR_DATA_TO_IO(TWCR);
  twcr_write_orig = avr->io[twcr].w.c;
  twcr_write_param = avr->io[twcr].w.param;
  avr->io[twcr].w.c = twcr_write;
  pca_attach();
  pca.present = with_pca; /* --no-pca9685: on the bus, unplugged ("insert" plugs it) */

  static uart_pty_t pty;
  uart_pty_init(avr, &pty);
  uart_pty_connect(&pty, '0');
  uint32_t flags = 0; /* no usleep() when the firmware polls the UART: it would skew time */
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~(uint32_t)AVR_UART_FLAG_POOL_SLEEP;
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  printf("PTY %s\n", pty.port[0].slavename);
  fflush(stdout);

  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGINT, &sa, NULL);

  const uint64_t start = now_ns();
  unsigned n = 0;
  int state = cpu_Running;
  while (!stop_flag && state != cpu_Done && state != cpu_Crashed) {
    state = avr_run(avr);
    if (++n % 4096) continue;
    fix_uart_timing();
    wait_for_host_bytes(&pty);
    poll_commands();
    /* Never ahead of real time: sleep off any lead of more than 1 ms. */
    uint64_t emulated = avr->cycle * 1000ULL / (F_CPU / 1000000ULL);
    uint64_t real = now_ns() - start;
    if (emulated > real + 1000000ULL) {
      struct timespec ts = {0, (long)(emulated - real)};
      nanosleep(&ts, NULL);
    }
  }
  fprintf(logf, "END %llu\n", (unsigned long long)avr->cycle);
  fclose(logf);
  fflush(stdout);
  /* Not uart_pty_stop(): it can hang joining its thread. The process exit ends it. */
  _exit(state == cpu_Crashed ? 1 : 0);
}
