/*
 * uno_sim: the exograsp Uno firmware in simavr, in real time, with its pins on stdin/stdout.
 *
 *   uno_sim [--lockstep MS] FIRMWARE.elf
 *
 * - USART0 is a pseudo-terminal: the first stdout line is `pty <path>`; the host opens <path>
 *   like the Uno's USB serial port.
 * - stdout, one line per event: `servo <pulse_us> <t_ms>` whenever the width of the pulse on
 *   D9 (PB1, OC1A) changes (looked at every emulated millisecond; 0 = no pulse), `t <t_ms>`
 *   every emulated millisecond, `now <t_ms>` in answer to `time`, `stack <bytes>` (high-water
 *   mark below RAMEND) and `exit <reason>` at the end.
 * - stdin, one line per command: `fsr <adc>` puts the voltage of that 10-bit reading on A0
 *   (ADC0, 5 V reference), `grasp 0|1` and `release 0|1` drive D2 / D3 low while pressed
 *   (the buttons pull to ground against the firmware's pull-ups), `time` asks for the emulated
 *   time, `quit` (or end of input) stops.
 * - With `--lockstep MS` a `t` line comes every MS ms of emulated time and the emulation waits
 *   after it for a `step` line: the glove model on the pins (the process on the other side)
 *   then answers every period of the chip's time, whatever the load of the machine. An `fsr`
 *   value sent in a period is reached by a linear ramp over the next period (the sensor's
 *   voltage is continuous; the firmware samples it every millisecond).
 * - The emulated clock is paced to the wall clock (16 MHz) and never runs ahead of it; when
 *   the emulation falls behind (a loaded machine, a slow glove model) it does not race to catch
 *   up, it just runs later — the chip sees no gap. Every time printed is emulated time.
 * - The stack high-water mark is the lowest stack pointer seen after any instruction.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <simavr/avr_adc.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_irq.h>

#define F_CPU 16000000ULL
#define RAMEND 0x8ff

static avr_t *avr;
static int pty_master = -1;
static int uart_xoff;
static uint8_t tx_pending[4096];
static size_t tx_len, tx_pos;
static int last_pulse_us = -1;
static uint16_t min_sp = 0xffff;
/* The event lines; simavr's own messages go to stderr. */
static FILE *events;

static uint64_t now_us(void) {
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000ULL + (uint64_t)ts.tv_nsec / 1000ULL;
}

static unsigned long long emu_ms(void) {
	return (unsigned long long)(avr->cycle * 1000ULL / F_CPU);
}

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)param;
	uint8_t b = (uint8_t)value;
	/* The host not reading fills the pty; drop rather than stall the emulation. */
	if (write(pty_master, &b, 1) < 0 && errno != EAGAIN) {
		perror("uno_sim: pty write");
	}
}

static void uart_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)value;
	(void)param;
	uart_xoff = 0;
}

static void uart_xoff_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)value;
	(void)param;
	uart_xoff = 1;
}

/*
 * The pulse width on D9, µs, from Timer1's registers: OC1A drives PB1 high for OCR1A + 1 timer
 * ticks per period in fast PWM with TOP = ICR1 (mode 14), non-inverting, PB1 an output; any
 * other setting gives no pulse (0). simavr 1.6 does not re-time a fast-PWM compare output after
 * OCR1A changes, so the pin's edges would keep the first width; the registers are what the
 * hardware's waveform follows.
 */
static int servo_pulse_us(void) {
	static const unsigned prescale[8] = {0, 1, 8, 64, 256, 1024, 0, 0};
	uint8_t tccr1a = avr->data[0x80], tccr1b = avr->data[0x81], ddrb = avr->data[0x24];
	unsigned icr = avr->data[0x86] | avr->data[0x87] << 8;
	unsigned ocr = avr->data[0x88] | avr->data[0x89] << 8;
	unsigned wgm = (tccr1a & 3u) | ((tccr1b >> 3) & 3u) << 2;
	unsigned p = prescale[tccr1b & 7];
	if (wgm != 14 || (tccr1a & 0xc0) != 0x80 || !(ddrb & 2) || p == 0 || ocr >= icr) {
		return 0;
	}
	return (int)((unsigned long long)(ocr + 1) * p * 1000000ULL / F_CPU);
}

static void report_servo(void) {
	int us = servo_pulse_us();
	if (us != last_pulse_us) {
		last_pulse_us = us;
		fprintf(events, "servo %d %llu\n", us, emu_ms());
		fflush(events);
	}
}

static void set_button(char port, int bit, int pressed) {
	avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit);
	avr_raise_irq(irq, pressed ? 0 : 1);
}

static unsigned lockstep_ms;
static double fsr_mv = 15, fsr_from_mv = 15, fsr_to_mv = 15;
static unsigned long long ramp_start_ms;

static void set_fsr_mv(double mv) {
	fsr_mv = mv;
	avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0), (uint32_t)(mv + 0.5));
}

/* Moves the A0 voltage along its ramp (called every emulated millisecond). */
static void ramp_fsr(void) {
	if (fsr_mv == fsr_to_mv) {
		return;
	}
	double f = lockstep_ms ? (double)(emu_ms() - ramp_start_ms) / lockstep_ms : 1.0;
	set_fsr_mv(f >= 1.0 ? fsr_to_mv : fsr_from_mv + (fsr_to_mv - fsr_from_mv) * f);
}

static int handle_line(char *line) {
	char cmd[16];
	long v;
	if (sscanf(line, "%15s", cmd) == 1 && strcmp(cmd, "time") == 0) {
		fprintf(events, "now %llu\n", emu_ms());
		fflush(events);
		return 1;
	}
	if (sscanf(line, "%15s", cmd) == 1 && strcmp(cmd, "step") == 0) {
		return 2;
	}
	if (sscanf(line, "%15s %ld", cmd, &v) != 2) {
		if (sscanf(line, "%15s", cmd) == 1 && strcmp(cmd, "quit") == 0) {
			return 0;
		}
		if (line[0] != '\n' && line[0] != 0) {
			fprintf(stderr, "uno_sim: unknown command %s", line);
		}
		return 1;
	}
	if (strcmp(cmd, "fsr") == 0) {
		if (v < 0 || v > 1023) {
			fprintf(stderr, "uno_sim: fsr wants 0..=1023 counts, got %ld\n", v);
			return 1;
		}
		/* The reading of V at a 5 V reference is floor(V · 1024 / 5 V): the middle of the
		 * count's voltage interval. */
		fsr_from_mv = fsr_mv;
		fsr_to_mv = (double)((v * 5000 * 2 + 5000) / 2048);
		ramp_start_ms = emu_ms();
		ramp_fsr();
	} else if (strcmp(cmd, "grasp") == 0) {
		set_button('D', 2, v != 0);
	} else if (strcmp(cmd, "release") == 0) {
		set_button('D', 3, v != 0);
	} else {
		fprintf(stderr, "uno_sim: unknown command %s", line);
	}
	return 1;
}

int main(int argc, char **argv) {
	int lockstep = argc == 4 && strcmp(argv[1], "--lockstep") == 0;
	if (lockstep) {
		lockstep_ms = (unsigned)atoi(argv[2]);
	}
	if ((argc != 2 && !lockstep) || (lockstep && (lockstep_ms < 1 || lockstep_ms > 100))) {
		fprintf(stderr, "usage: uno_sim [--lockstep MS (1..=100)] FIRMWARE.elf\n");
		return 2;
	}
	const char *elf = argv[argc - 1];
	signal(SIGPIPE, SIG_IGN);
	events = fdopen(dup(1), "w");
	if (!events || dup2(2, 1) < 0) {
		perror("uno_sim: stdout");
		return 2;
	}
	elf_firmware_t fw;
	memset(&fw, 0, sizeof fw);
	if (elf_read_firmware(elf, &fw) != 0) {
		fprintf(stderr, "uno_sim: cannot read the firmware ELF %s\n", elf);
		return 2;
	}
	strcpy(fw.mmcu, "atmega328p");
	fw.frequency = F_CPU;
	avr = avr_make_mcu_by_name(fw.mmcu);
	if (!avr) {
		fprintf(stderr, "uno_sim: simavr has no atmega328p\n");
		return 2;
	}
	avr_init(avr);
	avr_load_firmware(avr, &fw);
	avr->vcc = avr->avcc = avr->aref = 5000;
	avr->log = LOG_ERROR;

	/* No console echo, no sleeping on polled status reads. */
	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
	flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
				uart_out, NULL);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
				uart_xon, NULL);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
				uart_xoff_cb, NULL);
	/* Buttons up, FSR unloaded (the divider's few counts of an unloaded FSR). */
	set_button('D', 2, 0);
	set_button('D', 3, 0);
	set_fsr_mv(fsr_mv);

	int slave = -1;
	char name[256];
	if (openpty(&pty_master, &slave, name, NULL, NULL) != 0) {
		perror("uno_sim: openpty");
		return 2;
	}
	struct termios tio;
	tcgetattr(slave, &tio);
	cfmakeraw(&tio);
	tcsetattr(slave, TCSANOW, &tio);
	fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
	fprintf(events, "pty %s\n", name);
	fflush(events);

	char line[512];
	size_t line_len = 0;
	const char *reason = "quit";
	uint64_t start = now_us();
	int running = 1;
	int waiting = 0;
	unsigned long long next_tick_ms = 0;
	while (running) {
		/* Never ahead of the wall clock; a lag of more than 5 ms is dropped, not caught up. */
		uint64_t wall_cycles = (now_us() - start) * (F_CPU / 1000000ULL);
		if (wall_cycles > avr->cycle + 5 * F_CPU / 1000) {
			start += (wall_cycles - avr->cycle - 5 * F_CPU / 1000) / (F_CPU / 1000000ULL);
			wall_cycles = avr->cycle + 5 * F_CPU / 1000;
		}
		/* At most 1 ms of emulated time between two looks at the pty and stdin. */
		avr_cycle_count_t target = wall_cycles;
		if (target > avr->cycle + F_CPU / 1000) {
			target = avr->cycle + F_CPU / 1000;
		}
		while (!waiting && avr->cycle < target) {
			int state = avr_run(avr);
			uint16_t sp = (uint16_t)(avr->data[0x5d] | avr->data[0x5e] << 8);
			if (sp < min_sp && sp != 0) {
				min_sp = sp;
			}
			if (state == cpu_Done || state == cpu_Crashed) {
				reason = state == cpu_Done ? "done" : "crashed";
				running = 0;
				break;
			}
			if (tx_pos < tx_len && !uart_xoff) {
				avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
					      tx_pending[tx_pos++]);
			}
		}
		if (!running) {
			break;
		}
		if (!waiting) {
			report_servo();
			ramp_fsr();
			if (emu_ms() >= next_tick_ms) {
				next_tick_ms = emu_ms() + (lockstep ? lockstep_ms : 1);
				fprintf(events, "t %llu\n", emu_ms());
				fflush(events);
				waiting = lockstep;
			}
		}
		struct pollfd fds[2] = {{pty_master, POLLIN, 0}, {0, POLLIN, 0}};
		int idle = avr->cycle >= (now_us() - start) * (F_CPU / 1000000ULL);
		if (poll(fds, 2, waiting ? 50 : 0) < 0 && errno != EINTR) {
			perror("uno_sim: poll");
			break;
		}
		if (tx_pos == tx_len) {
			tx_pos = tx_len = 0;
		}
		if (fds[0].revents & POLLIN && tx_len < sizeof tx_pending) {
			ssize_t n = read(pty_master, tx_pending + tx_len, sizeof tx_pending - tx_len);
			if (n > 0) {
				tx_len += (size_t)n;
			}
		}
		if (fds[1].revents & (POLLIN | POLLHUP)) {
			ssize_t n = read(0, line + line_len, sizeof line - 1 - line_len);
			if (n <= 0) {
				reason = "end of input";
				break;
			}
			line_len += (size_t)n;
			char *eol;
			while (running && (eol = memchr(line, '\n', line_len)) != NULL) {
				size_t len = (size_t)(eol - line) + 1;
				char one[sizeof line];
				memcpy(one, line, len);
				one[len] = 0;
				memmove(line, line + len, line_len - len);
				line_len -= len;
				switch (handle_line(one)) {
				case 0:
					running = 0;
					break;
				case 2:
					waiting = 0;
					break;
				default:
					break;
				}
			}
			if (line_len == sizeof line - 1) {
				line_len = 0; /* an overlong line: dropped */
			}
		}
		/* Caught up with the wall clock: wait a little. */
		if (!waiting && idle) {
			usleep(100);
		}
	}
	uint64_t wall_us = now_us() - start;
	fprintf(stderr, "uno_sim: %.3f s emulated in %.3f s\n", (double)avr->cycle / F_CPU,
		(double)wall_us / 1e6);
	fprintf(events, "stack %u\n", min_sp == 0xffff ? 0 : RAMEND - min_sp);
	fprintf(events, "exit %s\n", reason);
	fflush(events);
	return 0;
}
