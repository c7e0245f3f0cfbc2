/* Safety timeout (see safety.h). */
#include "safety.h"

#include "motors.h"
#include "protocol_defs.h"

static uint32_t safety_fed_us;
static uint16_t safety_timeout;
static uint32_t safety_trip_count;

void safety_init(uint32_t now_us) {
  safety_fed_us = now_us;
  safety_timeout = PROTOCOL_TIMEOUT_DEFAULT_MS;
  safety_trip_count = 0;
}

void safety_set_timeout(uint16_t timeout_ms) { safety_timeout = timeout_ms; }

uint16_t safety_timeout_ms(void) { return safety_timeout; }

void safety_feed(uint32_t now_us) { safety_fed_us = now_us; }

static uint32_t safety_timeout_us(void) { return (uint32_t)safety_timeout * 1000UL; }

uint32_t safety_deadline_us(void) { return safety_fed_us + safety_timeout_us(); }

bool safety_due(uint32_t now_us, bool motors_running) {
  /* Signed: a pass that read the clock just before a command fed the timeout (or a clock read that
   * lags the feed by a tick) sees a small negative age, which must not look like 71 minutes. The
   * timeout is at most 10 s, so ages up to 35 min compare right, and motors are off long before. */
  return motors_running && (int32_t)(now_us - safety_fed_us) >= (int32_t)safety_timeout_us();
}

bool safety_poll(uint32_t now_us, bool motors_running) {
  if (!safety_due(now_us, motors_running)) return false;
  motors_stop();
  safety_trip_count++;
  return true;
}

uint32_t safety_trips(void) { return safety_trip_count; }
