/* Byte ring buffer shared by one producer and one consumer, one of which may be an interrupt
 * handler (the UART's TX ring is filled by the main loop and drained by the UDRE ISR; its RX ring
 * the other way round).
 *
 * Sizes are powers of two up to 256 so that head and tail are single bytes: the AVR reads and writes
 * them atomically, so neither side needs to disable interrupts. One slot stays empty to tell full
 * from empty, so a ring of size N holds N - 1 bytes.
 *
 * ring_write() takes a whole message or nothing: frames and text lines are never torn. */
#ifndef RING_H
#define RING_H

#include <stdint.h>
#include <stdbool.h>

typedef struct {
  volatile uint8_t *buf;
  uint8_t mask;           /* size - 1 */
  volatile uint8_t head;  /* next slot to write: written only by the producer */
  volatile uint8_t tail;  /* next slot to read: written only by the consumer */
} ring;

/* size must be a power of two, 2..256. */
void ring_init(ring *r, volatile uint8_t *buf, uint16_t size);
uint8_t ring_used(const ring *r);
uint8_t ring_free(const ring *r);
/* Producer: all len bytes, or none (returns false). */
bool ring_write(ring *r, const uint8_t *data, uint8_t len);
/* Producer: one byte; false if full. */
bool ring_put(ring *r, uint8_t byte);
/* Consumer: next byte, or -1 if empty. */
int16_t ring_get(ring *r);

#endif /* RING_H */
