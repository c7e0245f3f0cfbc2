/* Safety timeout (see safety.h). */
#include "safety.h"

#include "motors.h"
#include "protocol_defs.h"

static uint32_t safety_fed_ms;
static uint16_t safety_timeout;
static uint32_t safety_trip_count;

void safety_init(uint32_t now_ms) {
  safety_fed_ms = now_ms;
  safety_timeout = PROTOCOL_TIMEOUT_DEFAULT_MS;
  safety_trip_count = 0;
}

void safety_set_timeout(uint16_t timeout_ms) { safety_timeout = timeout_ms; }

uint16_t safety_timeout_ms(void) { return safety_timeout; }

void safety_feed(uint32_t now_ms) { safety_fed_ms = now_ms; }

bool safety_poll(uint32_t now_ms, bool motors_running) {
  if (!motors_running) return false;
  if ((uint32_t)(now_ms - safety_fed_ms) < safety_timeout) return false;
  motors_stop();
  safety_trip_count++;
  return true;
}

uint32_t safety_trips(void) { return safety_trip_count; }
