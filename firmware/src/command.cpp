/* Command parser (see command.h). */
#include "command.h"

static char command_buf[PROTOCOL_LINE_MAX];
static uint32_t command_len;      /* bytes in the current line so far (stored or not) */
static bool command_bad;          /* a byte outside 0x20..0x7E, or bytes lost */
static bool command_blank;        /* nothing but spaces so far */
static uint32_t command_rejected; /* rx_rejected counter */

void command_init(void) {
  command_len = 0;
  command_bad = false;
  command_blank = true;
  command_rejected = 0;
}

void command_mark_lost(uint16_t lost) {
  command_bad = true;
  command_blank = false;
  command_rejected += lost;
}

uint32_t command_rx_rejected(void) { return command_rejected; }

static bool command_is_separator(char c) { return c == ' ' || c == ','; }

static bool command_is_digit(char c) { return c >= '0' && c <= '9'; }

/* Arguments each command takes, or -1 for a letter that is no command. */
static int8_t command_arity(char letter) {
  switch (letter) {
    case PROTOCOL_CMD_M: return 5;
    case PROTOCOL_CMD_S: return 2;
    case PROTOCOL_CMD_R:
    case PROTOCOL_CMD_T:
    case PROTOCOL_CMD_D:
    case PROTOCOL_CMD_E: return 1;
    case PROTOCOL_CMD_X:
    case PROTOCOL_CMD_I:
    case PROTOCOL_CMD_Q: return 0;
    default: return -1;
  }
}

/* Inclusive range of argument i of a command. */
static void command_range(char letter, uint8_t i, uint32_t *lo, uint32_t *hi) {
  *lo = 0;
  *hi = PROTOCOL_PWM_MAX;
  switch (letter) {
    case PROTOCOL_CMD_S:
      if (i == 0) *hi = PROTOCOL_MOTORS - 1;
      break;
    case PROTOCOL_CMD_R:
      *lo = PROTOCOL_RATE_MIN_HZ;
      *hi = PROTOCOL_RATE_MAX_HZ;
      break;
    case PROTOCOL_CMD_T:
      *lo = PROTOCOL_TIMEOUT_MIN_MS;
      *hi = PROTOCOL_TIMEOUT_MAX_MS;
      break;
    case PROTOCOL_CMD_D:
      *hi = PROTOCOL_DEADBAND_MAX;
      break;
    case PROTOCOL_CMD_E:
      *hi = 1;
      break;
    default:
      break;
  }
}

/* Check a complete line (len <= PROTOCOL_LINE_MAX, printable, not blank). */
static void command_parse(const char *s, uint8_t len, command_line *out) {
  uint8_t pos = 0;
  while (pos < len && s[pos] == ' ') pos++;
  char c = s[pos];
  if (command_is_digit(c)) {
    out->letter = PROTOCOL_CMD_M; /* the original glove's "v0,v1,v2,v3,v4" */
  } else {
    if (c >= 'a' && c <= 'z') c = (char)(c - 'a' + 'A');
    out->letter = c;
    pos++;
  }
  int8_t arity = command_arity(out->letter);
  if (arity < 0) {
    out->error = PROTOCOL_ERR_UNKNOWN;
    return;
  }
  /* Syntax: numbers of 1..5 digits separated by runs of spaces and commas. */
  uint32_t values[COMMAND_MAX_ARGS + 1];
  uint8_t argc = 0;
  for (;;) {
    while (pos < len && command_is_separator(s[pos])) pos++;
    if (pos >= len) break;
    uint32_t v = 0;
    uint8_t digits = 0;
    while (pos < len && command_is_digit(s[pos])) {
      v = v * 10 + (uint32_t)(s[pos] - '0');
      digits++;
      pos++;
      if (digits > 5) break;
    }
    if (digits == 0 || digits > 5 || (pos < len && !command_is_separator(s[pos])) ||
        argc >= arity) {
      out->error = PROTOCOL_ERR_SYNTAX;
      return;
    }
    values[argc++] = v;
  }
  if (argc != arity) {
    out->error = PROTOCOL_ERR_SYNTAX;
    return;
  }
  for (uint8_t i = 0; i < argc; i++) {
    uint32_t lo, hi;
    command_range(out->letter, i, &lo, &hi);
    if (values[i] < lo || values[i] > hi) {
      out->error = PROTOCOL_ERR_RANGE;
      return;
    }
  }
  out->argc = argc;
  for (uint8_t i = 0; i < argc; i++) out->args[i] = (uint16_t)values[i];
  out->error = 0;
}

bool command_feed(uint8_t byte, command_line *out) {
  if (byte != '\n' && byte != '\r') {
    if (command_len < PROTOCOL_LINE_MAX) command_buf[command_len] = (char)byte;
    if (command_len != UINT32_MAX) command_len++;
    if (byte < 0x20 || byte > 0x7E) command_bad = true;
    if (byte != ' ') command_blank = false;
    return false;
  }
  /* End of line: decide, then start afresh. */
  uint32_t len = command_len;
  bool bad = command_bad;
  bool blank = command_blank;
  command_len = 0;
  command_bad = false;
  command_blank = true;
  if (blank) return false;
  out->letter = 0;
  out->argc = 0;
  if (bad) {
    out->error = PROTOCOL_ERR_BADBYTE;
  } else if (len > PROTOCOL_LINE_MAX) {
    out->error = PROTOCOL_ERR_TOOLONG;
  } else {
    command_parse(command_buf, (uint8_t)len, out);
  }
  if (out->error) command_rejected += len;
  return true;
}
