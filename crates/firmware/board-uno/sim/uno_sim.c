/*
 * uno_sim: the exograsp Uno firmware in simavr, in real time, with its pins on stdin/stdout.
 *
 *   uno_sim FIRMWARE.elf
 *
 * - USART0 is a pseudo-terminal: the first stdout line is `pty <path>`; the host opens <path>
 *   like the Uno's USB serial port.
 * - stdout, one line per event: `servo <pulse_us> <t_ms>` whenever the width of the pulse on
 *   D9 (PB1, OC1A) changes, `t <t_ms>` every 10 ms of emulated time (and on `time`), `stack <bytes>` (high-water mark below RAMEND) and `exit <reason>` at the end.
 * - stdin, one line per command: `fsr <adc>` puts the voltage of that 10-bit reading on A0
 *   (ADC0, 5 V reference), `grasp 0|1` and `release 0|1` drive D2 / D3 low while pressed
 *   (the buttons pull to ground against the firmware's pull-ups), `time` prints the emulated
 *   time, `quit` (or end of input) stops.
 * - The emulated clock is paced to the wall clock (16 MHz) when the host is fast enough; on a
 *   slower one it runs behind, so every time printed is emulated time (`t_ms`).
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
static avr_cycle_count_t pulse_start;
static int last_pulse_us = -1;
static uint16_t min_sp = 0xffff;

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

static void servo_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)param;
	if (value) {
		pulse_start = avr->cycle;
		return;
	}
	if (pulse_start == 0) {
		return;
	}
	int us = (int)((avr->cycle - pulse_start) * 1000000ULL / F_CPU);
	if (us != last_pulse_us) {
		last_pulse_us = us;
		printf("servo %d %llu\n", us, emu_ms());
		fflush(stdout);
	}
}

static void set_button(char port, int bit, int pressed) {
	avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit);
	avr_raise_irq(irq, pressed ? 0 : 1);
}

static int handle_line(char *line) {
	char cmd[16];
	long v;
	if (sscanf(line, "%15s", cmd) == 1 && strcmp(cmd, "time") == 0) {
		printf("t %llu\n", emu_ms());
		fflush(stdout);
		return 1;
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
		uint32_t mv = (uint32_t)((v * 5000 * 2 + 5000) / 2048);
		avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0), mv);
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
	if (argc != 2) {
		fprintf(stderr, "usage: uno_sim FIRMWARE.elf\n");
		return 2;
	}
	signal(SIGPIPE, SIG_IGN);
	elf_firmware_t fw;
	memset(&fw, 0, sizeof fw);
	if (elf_read_firmware(argv[1], &fw) != 0) {
		fprintf(stderr, "uno_sim: cannot read the firmware ELF %s\n", argv[1]);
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
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1), servo_pin,
				NULL);
	/* Buttons up, FSR unloaded (the divider's few counts of an unloaded FSR). */
	set_button('D', 2, 0);
	set_button('D', 3, 0);
	avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0), 15);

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
	printf("pty %s\n", name);
	fflush(stdout);

	char line[256];
	size_t line_len = 0;
	const char *reason = "quit";
	uint64_t start = now_us();
	int running = 1;
	unsigned long long next_tick_ms = 0;
	while (running) {
		/* At most 1 ms of emulated time between two looks at the pty and stdin. */
		avr_cycle_count_t target = (now_us() - start) * (F_CPU / 1000000ULL);
		if (target > avr->cycle + F_CPU / 1000) {
			target = avr->cycle + F_CPU / 1000;
		}
		while (avr->cycle < target) {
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
		if (emu_ms() >= next_tick_ms) {
			next_tick_ms = emu_ms() + 10;
			printf("t %llu\n", emu_ms());
			fflush(stdout);
		}
		struct pollfd fds[2] = {{pty_master, POLLIN, 0}, {0, POLLIN, 0}};
		if (poll(fds, 2, 0) < 0 && errno != EINTR) {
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
			char c;
			ssize_t n = read(0, &c, 1);
			if (n <= 0) {
				reason = "end of input";
				break;
			}
			if (line_len < sizeof line - 1) {
				line[line_len++] = c;
			}
			if (c == '\n') {
				line[line_len] = 0;
				line_len = 0;
				if (!handle_line(line)) {
					break;
				}
			}
		}
		/* Caught up with the wall clock: wait a little. */
		if (avr->cycle >= (now_us() - start) * (F_CPU / 1000000ULL)) {
			usleep(100);
		}
	}
	uint64_t wall_us = now_us() - start;
	fprintf(stderr, "uno_sim: %.3f s emulated in %.3f s\n", (double)avr->cycle / F_CPU,
		(double)wall_us / 1e6);
	printf("stack %u\n", min_sp == 0xffff ? 0 : RAMEND - min_sp);
	printf("exit %s\n", reason);
	fflush(stdout);
	return 0;
}
