/* Tunables of the glove firmware. Protocol numbers (rates, limits, codes) are not here: they live
 * in docs/protocol/constants.json and reach the firmware as protocol_defs.h. What is here is how
 * this firmware chooses to meet the protocol on this board, with the reason for each choice. */
#ifndef CONFIG_H
#define CONFIG_H

/* Timer1 runs at F_CPU / 8 = 2 MHz: 0.5 us ticks. Fine enough that every rate up to max_rate has a
 * period within 0.25 us of 1e6 / rate (0.1 % needs only 2.8 us at 350 Hz), and the 16-bit counter
 * still reaches 32.7 ms, so only rates below 31 Hz need the period split into chunks. */
#define CONFIG_TIMER_TICKS_PER_SECOND 2000000UL

/* Periods longer than this many ticks are counted out in chunks (the 16-bit OCR1A holds at most
 * 65536). Chunks are never shorter than half of it, so the compare ISR always has time to run. */
#define CONFIG_TIMER_MAX_CHUNK 65536UL

/* Conversions per channel in a scan. The first conversion after switching the ADC multiplexer is
 * thrown away: the flex dividers have a source impedance of 15..35 kOhm, above the 10 kOhm the
 * ATmega2560 datasheet asks for, so the sample-and-hold capacitor may not settle in the first
 * conversion's 1.5 ADC-clock sampling window. The second conversion of the same channel reads a
 * settled input. 5 channels x 2 conversions of 13 ADC clocks at 125 kHz, the first one 25 (the ADC
 * is switched on for each scan, see board_avr.cpp) = 1.14 ms, well inside the 1.83 ms period of the
 * highest rate (545 Hz). */
#define CONFIG_ADC_CONVERSIONS_PER_CHANNEL 2

/* Transmit ring: 256 bytes (255 usable) so that indices are single bytes, which the UDRE ISR and
 * the main loop can read and write atomically. It holds BOOT + INFO (about 190 bytes) at once, or
 * 13 frames: 37 ms of stream, plenty to ride out a host that is briefly slow. */
#define CONFIG_TX_RING_SIZE 256

/* Receive ring: command lines are at most 48 bytes, so 64 holds one whole line while the main loop
 * is busy. If it overflows the bytes are counted as rejected and the line they fell into gets an
 * ERR reply (nothing of a damaged line takes effect). */
#define CONFIG_RX_RING_SIZE 64

/* Longest text line the firmware sends (INFO at rate 1 Hz, timeout 10000 ms and dead band 254 is
 * about 150 bytes), with margin. */
#define CONFIG_REPLY_MAX 168

/* Motor PWM: Timers 3 and 4 in 8-bit phase-correct mode with no prescaler: 16 MHz / 510 = 31.4 kHz,
 * above hearing (the Arduino default of 490 Hz makes coin motors whine), and duty 0 and 255 are
 * truly off and fully on (no one-tick spike as in fast PWM). */
#define CONFIG_PWM_PRESCALER_1 1

/* Hardware watchdog. The main loop never blocks and wakes at least every millisecond (Timer0), so a
 * loop that has not come round for this long is stuck. Half-way the watchdog interrupts (motors off
 * at once, and a RAM marker so the next banner can say WATCHDOG even if the bootloader cleared the
 * reset flags); at the end it resets the MCU. 250 ms (2 x 128 ms in hardware) equals the default
 * safety timeout: a stalled loop keeps motors on for less time than a silent host would. */
#define CONFIG_WATCHDOG_MS 250

/* Test-only firmware (make firmware-stall, -DCONFIG_STALL_TEST=1): after a boot whose reset cause is
 * not WATCHDOG the main loop stalls forever this many milliseconds after boot, so the watchdog must
 * reset it and the next banner says reset=WATCHDOG. Never set in a real build. */
#ifndef CONFIG_STALL_TEST
#define CONFIG_STALL_TEST 0
#endif
#define CONFIG_STALL_AFTER_MS 500

#endif /* CONFIG_H */
