// The safety timeout on its own: exact edges (T-1 runs, T stops), feeding, trips, clock wrap.
#include <gmock/gmock.h>

#include "fake_board.h"
#include "motors.h"
#include "safety.h"

namespace {

class Safety : public ::testing::Test {
 protected:
  void SetUp() override {
    fake::reset_board();
    motors_init();
  }
  void run_motors() {
    const uint16_t v[5] = {10, 0, 0, 0, 0};
    motors_set_all(v);
  }
};

TEST_F(Safety, EdgesAtEveryTimeout) {
  for (uint16_t timeout : {10, 11, 250, 1000, 10000}) {
    for (uint32_t t0 : {0u, 12345u}) {
      safety_init(t0);
      safety_set_timeout(timeout);
      run_motors();
      safety_feed(t0);
      EXPECT_FALSE(safety_poll(t0 + timeout - 1, motors_any_on())) << timeout;
      EXPECT_TRUE(motors_any_on());
      EXPECT_TRUE(safety_poll(t0 + timeout, motors_any_on())) << timeout;
      EXPECT_FALSE(motors_any_on());
      EXPECT_FALSE(safety_poll(t0 + timeout + 1, motors_any_on()));
      EXPECT_EQ(safety_trips(), 1u);
    }
  }
}

TEST_F(Safety, ALatePollStillStopsTheMotors) {
  safety_init(0);
  run_motors();
  safety_feed(0);
  EXPECT_TRUE(safety_poll(100000, motors_any_on()));
}

TEST_F(Safety, FeedingRestartsTheTimeout) {
  safety_init(0);
  run_motors();
  safety_feed(0);
  safety_feed(200);
  EXPECT_FALSE(safety_poll(449, motors_any_on()));
  EXPECT_TRUE(safety_poll(450, motors_any_on()));
}

TEST_F(Safety, StoppedMotorsAreNoTrip) {
  safety_init(0);
  safety_feed(0);
  EXPECT_FALSE(safety_poll(250, motors_any_on()));
  EXPECT_FALSE(safety_poll(5000, motors_any_on()));
  EXPECT_EQ(safety_trips(), 0u);
}

TEST_F(Safety, EachSwitchOffCountsOneTrip) {
  safety_init(0);
  for (uint32_t k = 0; k < 5; k++) {
    run_motors();
    safety_feed(k * 1000);
    EXPECT_TRUE(safety_poll(k * 1000 + 250, motors_any_on()));
    EXPECT_FALSE(safety_poll(k * 1000 + 251, motors_any_on()));
  }
  EXPECT_EQ(safety_trips(), 5u);
}

TEST_F(Safety, SurvivesTheMillisecondCounterWrapping) {
  uint32_t t0 = 0xFFFFFF00u;
  safety_init(t0);
  run_motors();
  safety_feed(t0);
  EXPECT_FALSE(safety_poll(t0 + 249, motors_any_on()));  // wrapped past 0
  EXPECT_TRUE(safety_poll(t0 + 250, motors_any_on()));
}

TEST_F(Safety, ShorteningTheTimeoutAppliesToTheRunningCommand) {
  safety_init(0);
  run_motors();
  safety_feed(0);
  safety_set_timeout(50);
  EXPECT_FALSE(safety_poll(49, motors_any_on()));
  EXPECT_TRUE(safety_poll(50, motors_any_on()));
}

TEST_F(Safety, DefaultTimeoutFromTheProtocol) {
  safety_init(0);
  EXPECT_EQ(safety_timeout_ms(), PROTOCOL_TIMEOUT_DEFAULT_MS);
}

}  // namespace
