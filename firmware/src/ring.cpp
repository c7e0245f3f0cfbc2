/* Byte ring buffer (see ring.h). */
#include "ring.h"

void ring_init(ring *r, volatile uint8_t *buf, uint16_t size) {
  r->buf = buf;
  r->mask = (uint8_t)(size - 1);
  r->head = 0;
  r->tail = 0;
}

uint8_t ring_used(const ring *r) { return (uint8_t)((r->head - r->tail) & r->mask); }

uint8_t ring_free(const ring *r) { return (uint8_t)(r->mask - ring_used(r)); }

bool ring_write(ring *r, const uint8_t *data, uint8_t len) {
  if (len > ring_free(r)) return false;
  uint8_t head = r->head;
  for (uint8_t i = 0; i < len; i++) {
    r->buf[head] = data[i];
    head = (uint8_t)((head + 1) & r->mask);
  }
  /* Publish only after every byte is in place: the consumer never sees half a message. */
  r->head = head;
  return true;
}

bool ring_put(ring *r, uint8_t byte) { return ring_write(r, &byte, 1); }

int16_t ring_get(ring *r) {
  uint8_t tail = r->tail;
  if (tail == r->head) return -1;
  uint8_t byte = r->buf[tail];
  r->tail = (uint8_t)((tail + 1) & r->mask);
  return byte;
}
