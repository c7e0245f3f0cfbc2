// The byte ring: whole messages only, capacity size - 1, wrap-around.
#include <gmock/gmock.h>

#include <vector>

#include "ring.h"

namespace {

std::vector<uint8_t> drain(ring *r) {
  std::vector<uint8_t> out;
  for (int16_t b; (b = ring_get(r)) >= 0;) out.push_back(static_cast<uint8_t>(b));
  return out;
}

TEST(Ring, EmptyGivesMinusOne) {
  volatile uint8_t buf[16];
  ring r;
  ring_init(&r, buf, sizeof buf);
  EXPECT_EQ(ring_get(&r), -1);
  EXPECT_EQ(ring_used(&r), 0);
  EXPECT_EQ(ring_free(&r), 15);
}

TEST(Ring, HoldsSizeMinusOne) {
  volatile uint8_t buf[256];
  ring r;
  ring_init(&r, buf, sizeof buf);
  std::vector<uint8_t> msg(255);
  for (size_t i = 0; i < msg.size(); i++) msg[i] = static_cast<uint8_t>(i);
  EXPECT_TRUE(ring_write(&r, msg.data(), 255));
  EXPECT_EQ(ring_free(&r), 0);
  EXPECT_FALSE(ring_put(&r, 1));
  EXPECT_EQ(drain(&r), msg);
}

TEST(Ring, AMessageThatDoesNotFitLeavesTheRingUntouched) {
  volatile uint8_t buf[32];
  ring r;
  ring_init(&r, buf, sizeof buf);
  std::vector<uint8_t> frame(19, 0xA5);
  EXPECT_TRUE(ring_write(&r, frame.data(), 19));
  EXPECT_EQ(ring_free(&r), 12);
  EXPECT_FALSE(ring_write(&r, frame.data(), 19));
  EXPECT_EQ(ring_used(&r), 19);
  EXPECT_TRUE(ring_write(&r, frame.data(), 12));  // exactly the room left
  EXPECT_EQ(ring_free(&r), 0);
  EXPECT_EQ(drain(&r).size(), 31u);
}

TEST(Ring, WrapsAroundManyTimesInOrder) {
  volatile uint8_t buf[64];
  ring r;
  ring_init(&r, buf, sizeof buf);
  std::vector<uint8_t> got, sent;
  uint8_t next = 0;
  for (int round = 0; round < 1000; round++) {
    uint8_t n = static_cast<uint8_t>(1 + round % 40);
    std::vector<uint8_t> msg;
    for (uint8_t i = 0; i < n; i++) msg.push_back(next++);
    if (ring_write(&r, msg.data(), n)) sent.insert(sent.end(), msg.begin(), msg.end());
    else next = static_cast<uint8_t>(next - n);
    for (int k = 0; k < 25; k++) {
      int16_t b = ring_get(&r);
      if (b < 0) break;
      got.push_back(static_cast<uint8_t>(b));
    }
  }
  std::vector<uint8_t> rest = drain(&r);
  got.insert(got.end(), rest.begin(), rest.end());
  EXPECT_EQ(got, sent);
  EXPECT_GT(sent.size(), 10000u);
}

}  // namespace
