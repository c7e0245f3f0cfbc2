/* Hardware-in-the-loop probe for the firmware ELF: runs it on simavr's ATmega2560 at 16 MHz and
 * prints what happened at its pins, stamped with the simulated CPU cycle, for
 * tests/firmware/test_firmware_hil.py to judge. Deterministic: time is simulated cycles only.
 *
 *   firmware_hil ELF SECONDS [SCRIPT]
 *
 * SCRIPT lines: "<seconds> <hex bytes>" -- bytes the host sends at that time (paced at the UART's
 * byte time, 10 bits at 117647 baud), or "<seconds> pwm" to print the motor compare registers then.
 * With HIL_BOOTLOADER_CLEARS_MCUSR=1 in the environment, MCUSR is zeroed at power-on and after every
 * reset before the firmware runs, as the Mega's stk500v2 bootloader does.
 * Flex channel c reads (c + 1) * 700 mV + (seconds * 1000) mod 100 mV, so readings change over time.
 *
 * Output lines:
 *   U <cycle> <byte>          a byte the firmware transmitted (when its stop bit ends)
 *   A <cycle> <channel>       an ADC conversion started on this channel
 *   P <cycle> d0 d1 d2 d3 d4  motor duties: OCR3B OCR3C OCR3A OCR4A OCR4B, 0 if the output is off
 *   R <cycle>                 the MCU was reset (watchdog)
 *   S <awake> <total>         at the end: cycles the CPU ran (not asleep) of all cycles
 * This is a probe of the firmware, not the project's emulator (emulator/ is that). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <simavr/avr_adc.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>

#define F_CPU 16000000UL
#define BYTE_CYCLES 1360 /* 10 bits at 117647 baud = 85 us */

/* ATmega2560 data-space addresses (datasheet, register summary). */
#define REG_MCUSR 0x54
#define REG_TCCR3A 0x90
#define REG_OCR3AL 0x98
#define REG_OCR3BL 0x9A
#define REG_OCR3CL 0x9C
#define REG_TCCR4A 0xA0
#define REG_OCR4AL 0xA8
#define REG_OCR4BL 0xAA

static avr_t *avr;
static avr_irq_t *adc_in[8];

typedef struct {
  double at;
  int is_pwm;
  unsigned char bytes[256];
  int n;
} script_line;

static script_line script[256];
static int script_len;

static void on_uart(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  printf("U %llu %u\n", (unsigned long long)avr->cycle, value & 0xFF);
}

static void on_adc(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  /* avr_adc_mux_t packed into the irq value: kind:3, gain:8, diff:8, src:13 (low bits first). */
  unsigned kind = value & 0x7, src = (value >> 19) & 0x1FFF;
  if (kind != ADC_MUX_SINGLE || src > 7) return;
  double s = (double)avr->cycle / F_CPU;
  uint32_t mv = (uint32_t)((src + 1) * 700 + ((uint32_t)(s * 1000)) % 100);
  printf("A %llu %u\n", (unsigned long long)avr->cycle, src);
  avr_raise_irq(adc_in[src], mv);
}

static unsigned duty(uint8_t tccra, uint8_t com_bit, uint16_t ocr_addr) {
  return (avr->data[tccra] & (1u << com_bit)) ? avr->data[ocr_addr] : 0;
}

static void print_pwm(void) {
  printf("P %llu %u %u %u %u %u\n", (unsigned long long)avr->cycle,
         duty(REG_TCCR3A, 5, REG_OCR3BL), duty(REG_TCCR3A, 3, REG_OCR3CL), duty(REG_TCCR3A, 7, REG_OCR3AL),
         duty(REG_TCCR4A, 7, REG_OCR4AL), duty(REG_TCCR4A, 5, REG_OCR4BL));
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long) {
  (void)a;
  (void)how_long;
}

static void read_script(const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) {
    perror(path);
    exit(2);
  }
  char line[1024];
  while (fgets(line, sizeof line, f) && script_len < 256) {
    script_line *s = &script[script_len];
    char what[600] = "";
    if (sscanf(line, "%lf %599s", &s->at, what) != 2) continue;
    if (strcmp(what, "pwm") == 0) {
      s->is_pwm = 1;
    } else {
      for (size_t i = 0; i + 1 < strlen(what) && s->n < 256; i += 2) {
        unsigned b;
        sscanf(what + i, "%2x", &b);
        s->bytes[s->n++] = (unsigned char)b;
      }
    }
    script_len++;
  }
  fclose(f);
}

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s ELF SECONDS [SCRIPT]\n", argv[0]);
    return 2;
  }
  if (argc > 3) read_script(argv[3]);
  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(argv[1], &fw) != 0) {
    fprintf(stderr, "cannot read %s\n", argv[1]);
    return 2;
  }
  avr = avr_make_mcu_by_name("atmega2560");
  if (!avr) return 2;
  avr_init(avr);
  avr->frequency = F_CPU;
  avr->vcc = avr->avcc = avr->aref = 5000;
  avr_load_firmware(avr, &fw);
  avr->frequency = F_CPU;
  avr->sleep = no_sleep; /* simulated time only: do not keep pace with the wall clock */

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~AVR_UART_FLAG_STDIO;
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart, NULL);
  avr_irq_t *uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  for (int c = 0; c < 8; c++) adc_in[c] = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + c);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_OUT_TRIGGER), on_adc, NULL);

  const char *clear = getenv("HIL_BOOTLOADER_CLEARS_MCUSR");
  int bootloader_clears = clear && strcmp(clear, "1") == 0;
  if (bootloader_clears) avr->data[REG_MCUSR] = 0;
  avr_cycle_count_t end = (avr_cycle_count_t)(atof(argv[2]) * F_CPU);
  int next_line = 0, next_byte = 0;
  avr_cycle_count_t next_send = 0;
  avr_cycle_count_t last_cycle = 0;
  unsigned long long asleep = 0;

  while (avr->cycle < end) {
    avr_cycle_count_t before = avr->cycle;
    int was_asleep = avr->state == cpu_Sleeping;
    int state = avr_run(avr);
    /* simavr jumps the clock to the next event in the same step as the sleep instruction, and wakes
     * in the step that ends a sleep: both steps' cycles are sleep. */
    if ((was_asleep || state == cpu_Sleeping) && avr->cycle >= before) asleep += avr->cycle - before;
    if (state == cpu_Done || state == cpu_Crashed) {
      fprintf(stderr, "simavr stopped: state %d at cycle %llu\n", state, (unsigned long long)avr->cycle);
      return 1;
    }
    if (avr->cycle < last_cycle) {
      printf("R %llu\n", (unsigned long long)avr->cycle);
      if (bootloader_clears) avr->data[REG_MCUSR] = 0;
    }
    last_cycle = avr->cycle;
    while (next_line < script_len && avr->cycle >= (avr_cycle_count_t)(script[next_line].at * F_CPU)) {
      script_line *s = &script[next_line];
      if (s->is_pwm) {
        print_pwm();
        next_line++;
        continue;
      }
      if (avr->cycle < next_send) break;
      if (next_byte < s->n) {
        avr_raise_irq(uart_in, s->bytes[next_byte++]);
        next_send = avr->cycle + BYTE_CYCLES;
      }
      if (next_byte >= s->n) {
        next_line++;
        next_byte = 0;
      }
      break;
    }
  }
  printf("S %llu %llu\n", (unsigned long long)avr->cycle - asleep, (unsigned long long)avr->cycle);
  fflush(stdout);
  return 0;
}
