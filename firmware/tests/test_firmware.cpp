// The firmware's behaviour on the test board: ticks, watchdog, commands, sensors, faults.
#include <cmath>
#include <vector>

#include "bno055.hpp"
#include "check.hpp"
#include "fake_board.hpp"
#include "pistons.hpp"

using rg::Firmware;
using rg::test::command_frame;
using rg::test::Rig;

namespace {

// The frames the firmware wrote: (msgid, tick of a sensor frame or 0).
std::vector<rg::Frame> frames_of(const std::vector<uint8_t>& bytes, rg::LinkStats& stats) {
  std::vector<rg::Frame> frames;
  rg::FrameReceiver receiver;
  for (uint8_t b : bytes) {
    receiver.push(b);
    while (receiver.next(stats)) frames.push_back(receiver.frame());
  }
  return frames;
}

uint32_t tick_of(const rg::Frame& frame) {
  return static_cast<uint32_t>(frame.payload[8] | frame.payload[9] << 8 | frame.payload[10] << 16 |
                               frame.payload[11] << 24);
}

}  // namespace

TEST(one_frame_per_tick_heartbeat_every_50_and_nothing_between) {
  Rig rig;
  for (uint64_t n = 0; n < 101; ++n) {
    CHECK(rig.at(n * Firmware::kTickUs));
    CHECK(!rig.at(n * Firmware::kTickUs + 19999));  // not due again within the tick
  }
  rg::LinkStats stats;
  const std::vector<rg::Frame> frames = frames_of(rig.board.tx, stats);
  CHECK_EQ(stats.garbage_bytes, 0);
  CHECK_EQ(frames.size(), 101 + 3);
  uint32_t expected_tick = 0;
  int heartbeats = 0;
  for (const rg::Frame& f : frames) {
    CHECK_EQ(f.sysid, 1);
    CHECK_EQ(f.compid, rg::kMcuComponentId);
    if (f.msgid == 0) {
      ++heartbeats;
      CHECK_EQ(expected_tick % 50, 0);
      continue;
    }
    CHECK_EQ(f.msgid, rg::kSensorsMsgId);
    CHECK_EQ(tick_of(f), expected_tick);
    ++expected_tick;
  }
  CHECK_EQ(heartbeats, 3);
  CHECK_EQ(rig.firmware.stats().frames_sent, 101);
  CHECK_EQ(rig.firmware.last_sample().time_boot_us, 100 * Firmware::kTickUs);
}

TEST(boot_surfaces_until_the_first_valid_command) {
  Rig rig;
  rig.at(0);
  CHECK(rig.firmware.watchdog_active());
  CHECK(rig.firmware.last_sample().status & rg::kStatusWatchdogSurfacing);
  for (uint8_t p = 0; p < 4; ++p) CHECK_EQ(rig.board.pulse_us(p), 2000);
  CHECK_EQ(rig.firmware.stats().timeouts, 0);  // the boot state is not a trip
  rig.board.feed(command_frame(0));
  rig.at(5000);
  CHECK(!rig.firmware.watchdog_active());
  CHECK_EQ(rig.board.pulse_us(0), 1400);  // 40 mm, applied at once
  CHECK_EQ(rig.board.pulse_us(3), 1600);
}

// Command accepted at t = 10 ms: quiet until 509 ms, surfacing from 510 ms, one trip.
TEST(watchdog_at_499_500_501_ms) {
  Rig rig;
  rig.at(0);
  rig.board.feed(command_frame(0));
  rig.at(10000);
  CHECK_EQ(rig.firmware.stats().frames_received, 1);
  rig.ticks(1, 25);  // ticks 1..25, the last at 500 ms
  rig.at(10000 + 499000);
  CHECK(!rig.firmware.watchdog_active());
  CHECK_EQ(rig.board.pulse_us(1), 1450);
  rig.at(10000 + 500000);
  CHECK(rig.firmware.watchdog_active());
  CHECK_EQ(rig.board.pulse_us(1), 2000);
  CHECK_EQ(rig.firmware.stats().timeouts, 1);
  rig.at(10000 + 501000);
  CHECK(rig.firmware.watchdog_active());
  CHECK_EQ(rig.firmware.stats().timeouts, 1);
  rig.at(520000);  // tick 26 carries the bit
  CHECK(rig.firmware.last_sample().status & rg::kStatusWatchdogSurfacing);
  rig.board.feed(command_frame(26, 10.0f, 10.0f, 10.0f, 10.0f, 1, 1));  // ends it at once
  rig.at(521000);
  CHECK(!rig.firmware.watchdog_active());
  CHECK_EQ(rig.board.pulse_us(2), 1100);
  CHECK_EQ(rig.firmware.stats().frames_lost, 25);
}

TEST(refused_commands_change_nothing) {
  Rig rig;
  rig.ticks(0, 5);
  rig.board.feed(command_frame(2, 10.0f, 10.0f, 10.0f, 10.0f));
  rig.at(81000);
  const float bad[][4] = {{NAN, 1, 1, 1}, {1, INFINITY, 1, 1}, {1, 1, 100.001f, 1},
                          {1, 1, 1, -0.001f}};
  uint8_t seq = 1;
  for (const auto& t : bad) rig.board.feed(command_frame(4, t[0], t[1], t[2], t[3], 1, seq++));
  rig.board.feed(command_frame(2, 20.0f, 20.0f, 20.0f, 20.0f, 1, seq++));  // not newer
  rig.board.feed(command_frame(9, 20.0f, 20.0f, 20.0f, 20.0f, 1, seq++));  // not yet sent
  rig.board.feed(command_frame(1, 20.0f, 20.0f, 20.0f, 20.0f, 1, seq++));  // older
  rig.board.feed(command_frame(4, 20.0f, 20.0f, 20.0f, 20.0f, 8, seq++));  // unknown flag
  rig.at(82000);
  CHECK_EQ(rig.firmware.stats().frames_rejected, 8);
  CHECK_EQ(rig.firmware.stats().frames_received, 1);
  CHECK_EQ(rig.board.pulse_us(0), 1100);
  CHECK(rig.firmware.last_refusal() == rg::Refusal::kUnknownFlags);
}

TEST(hold_stops_each_piston_where_it_reads) {
  Rig rig;
  rg::host::Readings readings;
  readings.piston_mm[0] = 33.3f;
  readings.piston_mm[2] = 71.0f;
  rig.board.set_readings(readings);
  rig.ticks(0, 2);
  rig.board.feed(command_frame(1, 90.0f, 90.0f, 90.0f, 90.0f, rg::kFlagHold));
  rig.at(30000);
  CHECK_EQ(rig.board.pulse_us(0), 1333);
  CHECK_EQ(rig.board.pulse_us(2), 1710);
  readings.piston_mm[0] = 40.0f;  // it moves on: the hold stays where it was latched
  rig.board.set_readings(readings);
  rig.at(40000);
  CHECK_EQ(rig.board.pulse_us(0), 1333);
}

TEST(pwm_limits_and_clamping) {
  rg::BoardConfig board = rg::kDefaultBoard;
  CHECK_EQ(rg::stroke_to_pwm_us(0.0f, board), 1000);
  CHECK_EQ(rg::stroke_to_pwm_us(50.0f, board), 1500);
  CHECK_EQ(rg::stroke_to_pwm_us(100.0f, board), 2000);
  CHECK_EQ(rg::stroke_to_pwm_us(-3.0f, board), 1000);
  CHECK_EQ(rg::stroke_to_pwm_us(250.0f, board), 2000);
  CHECK_EQ(rg::stroke_to_pwm_us(NAN, board), 2000);  // the surfacing end
  CHECK_EQ(rg::stroke_to_pwm_us(12.34f, board), 1123);
  board.pwm_min_us = 1100;
  board.pwm_max_us = 1900;
  CHECK_EQ(rg::stroke_to_pwm_us(0.0f, board), 1100);
  CHECK_EQ(rg::stroke_to_pwm_us(100.0f, board), 1900);
  CHECK_EQ(rg::stroke_to_pwm_us(25.0f, board), 1300);
}

TEST(pot_and_battery_calibration) {
  const rg::PotCalibration pot{true, 12, 1012};
  CHECK_NEAR(rg::pot_counts_to_mm(12, pot), 0.0, 1e-6);
  CHECK_NEAR(rg::pot_counts_to_mm(1012, pot), 100.0, 1e-4);
  CHECK_NEAR(rg::pot_counts_to_mm(512, pot), 50.0, 1e-4);
  const rg::PotCalibration reversed{true, 1000, 100};  // wired the other way round
  CHECK_NEAR(rg::pot_counts_to_mm(100, reversed), 100.0, 1e-4);
  CHECK(std::isnan(rg::pot_counts_to_mm(500, rg::PotCalibration{false, 0, 1023})));
  CHECK_NEAR(rg::battery_counts_to_v(1023, rg::kDefaultBoard), 16.5, 1e-4);
  CHECK_NEAR(rg::battery_counts_to_v(0, rg::kDefaultBoard), 0.0, 1e-6);
}

TEST(sensor_readings_reach_the_frame) {
  Rig rig;
  rg::host::Readings r;
  r.quat_wxyz[0] = 0.9238795f;  // 45 degrees of yaw
  r.quat_wxyz[3] = 0.3826834f;
  r.rate_rad_s[0] = 0.1f;
  r.rate_rad_s[2] = -0.2f;
  r.calib[0] = 3;
  r.calib[1] = 2;
  r.pressure_pa = 123450.0f;
  r.temperature_c = 17.25f;
  r.piston_mm[1] = 12.3f;
  r.battery_v = 11.5f;
  r.leak = true;
  rig.board.set_readings(r);
  rig.ticks(0, 52);  // the temperature is converted once a second
  const rg::SensorSample& s = rig.firmware.last_sample();
  CHECK_NEAR(s.quat_wxyz[0], 0.9238795, 1e-4);
  CHECK_NEAR(s.quat_wxyz[3], 0.3826834, 1e-4);
  CHECK_NEAR(s.rate_rad_s[0], 0.1, 0.001);
  CHECK_NEAR(s.rate_rad_s[2], -0.2, 0.001);
  CHECK_EQ(s.calib_sys, 3);
  CHECK_EQ(s.calib_gyro, 2);
  CHECK_NEAR(s.pressure_pa, 123450.0, 10.0);
  CHECK_NEAR(s.temperature_c, 17.25, 0.011);
  CHECK_NEAR(s.piston_mm[1], 12.3, 0.1);
  CHECK_NEAR(s.battery_v, 11.5, 0.02);
  CHECK_EQ(s.leak, 1);
  CHECK_EQ(s.status & (rg::kStatusImuFault | rg::kStatusBaroFault), 0);
}

TEST(bno055_quaternion_and_rates_turn_into_ned_frd) {
  uint8_t burst[38] = {};
  burst[0x39 - 0x14] = 5;
  burst[0x35 - 0x14] = 0xE4;  // sys 3, gyro 2, accel 1, mag 0
  const int16_t q[4] = {8192, 4096, -2048, 1024};  // w x y z, 2^14 = 1
  for (int i = 0; i < 4; ++i) {
    burst[0x20 - 0x14 + 2 * i] = static_cast<uint8_t>(q[i] & 0xFF);
    burst[0x21 - 0x14 + 2 * i] = static_cast<uint8_t>((q[i] >> 8) & 0xFF);
  }
  burst[0] = 16;   // gyro x (starboard) 1 dps
  burst[2] = 32;   // gyro y (bow) 2 dps
  burst[4] = 48;   // gyro z (up) 3 dps
  rg::ImuSample s{};
  CHECK(rg::bno055_decode(burst, s));
  CHECK_NEAR(s.quat_wxyz[0], 0.5, 1e-6);
  CHECK_NEAR(s.quat_wxyz[1], -0.125, 1e-6);  // NED x = ENU y
  CHECK_NEAR(s.quat_wxyz[2], 0.25, 1e-6);    // NED y = ENU x
  CHECK_NEAR(s.quat_wxyz[3], -0.0625, 1e-6); // NED z = -ENU z
  CHECK_NEAR(s.rate_rad_s[0], 2.0 * M_PI / 180.0, 1e-5);
  CHECK_NEAR(s.rate_rad_s[1], 1.0 * M_PI / 180.0, 1e-5);
  CHECK_NEAR(s.rate_rad_s[2], -3.0 * M_PI / 180.0, 1e-5);
  CHECK_EQ(s.calib_sys, 3);
  CHECK_EQ(s.calib_gyro, 2);
  CHECK_EQ(s.calib_accel, 1);
  CHECK_EQ(s.calib_mag, 0);
  burst[0x39 - 0x14] = 0;  // fusion not running
  CHECK(!rg::bno055_decode(burst, s));
}

// Unplugged mid-run: the bit and NaN at the next tick, every tick still on time; plugged back
// in: the driver configures the chip again by itself.
TEST(dead_sensors_give_nan_and_their_bits_and_never_a_missed_tick) {
  Rig rig;
  rig.ticks(0, 10);
  rg::host::Readings r;
  r.imu_dead = true;
  r.baro_dead = true;
  rig.board.set_readings(r);
  for (uint64_t n = 10; n < 20; ++n) CHECK(rig.at(n * Firmware::kTickUs));
  const rg::SensorSample& s = rig.firmware.last_sample();
  CHECK(std::isnan(s.quat_wxyz[0]) && std::isnan(s.quat_wxyz[3]));
  CHECK(std::isnan(s.rate_rad_s[1]));
  CHECK(std::isnan(s.pressure_pa) && std::isnan(s.temperature_c));
  CHECK_EQ(s.calib_sys, 0);
  CHECK(s.status & rg::kStatusImuFault);
  CHECK(s.status & rg::kStatusBaroFault);
  CHECK_EQ(rig.firmware.stats().frames_sent, 20);
  CHECK_EQ(rig.firmware.late_ticks(), 0);
  r.imu_dead = false;
  r.baro_dead = false;
  rig.board.set_readings(r);
  rig.ticks(20, 60);
  CHECK_EQ(rig.firmware.last_sample().status & (rg::kStatusImuFault | rg::kStatusBaroFault), 0);
  CHECK(!std::isnan(rig.firmware.last_sample().pressure_pa));
  CHECK(!std::isnan(rig.firmware.last_sample().quat_wxyz[0]));
}

TEST(a_sensor_dead_at_boot_is_reported_from_tick_0) {
  rg::BoardConfig config = rg::kDefaultBoard;
  rg::test::FakeBoard board(config);
  rg::host::Readings r;
  r.baro_dead = true;
  board.set_readings(r);
  Firmware firmware(board, config);
  firmware.begin();
  board.set_time_us(0);
  CHECK(firmware.poll());
  CHECK(firmware.last_sample().status & rg::kStatusBaroFault);
  CHECK(std::isnan(firmware.last_sample().pressure_pa));
  CHECK_EQ(firmware.last_sample().status & rg::kStatusImuFault, 0);
}

TEST(piston_stall_when_driven_and_not_moving_for_a_second) {
  Rig rig;
  rig.ticks(0, 1);
  rig.board.feed(command_frame(0, 80.0f, 50.0f, 50.0f, 50.0f));
  rig.at(1000);
  rig.ticks(1, 49);
  CHECK_EQ(rig.firmware.last_sample().status & rg::kStatusPistonStall, 0);
  for (uint32_t n = 50; n < 60; ++n) {
    rig.board.feed(command_frame(n - 1, 80.0f, 50.0f, 50.0f, 50.0f, 1, static_cast<uint8_t>(n)));
    rig.at(n * Firmware::kTickUs);
  }
  CHECK(rig.firmware.last_sample().status & rg::kStatusPistonStall);
}

// A flood of valid and invalid frames waiting at every tick: counted, and no tick is late.
TEST(a_command_flood_never_delays_a_tick) {
  Rig rig;
  rig.at(0);
  std::vector<uint8_t> flood;
  for (int i = 0; i < 3000; ++i) {
    const std::vector<uint8_t> frame = command_frame(0, 1, 1, 1, 1, 1, static_cast<uint8_t>(i));
    flood.insert(flood.end(), frame.begin(), frame.end());
    flood.push_back(0x55);
  }
  rig.board.feed(flood);
  for (uint64_t n = 1; n < 50; ++n) CHECK(rig.at(n * Firmware::kTickUs));
  CHECK_EQ(rig.firmware.late_ticks(), 0);
  CHECK_EQ(rig.firmware.stats().frames_sent, 50);
  CHECK(rig.board.rx_waiting() == 0);
  CHECK_EQ(rig.firmware.stats().frames_received, 1);
  CHECK_EQ(rig.firmware.stats().frames_rejected, 2999);
  CHECK_EQ(rig.firmware.stats().garbage_bytes, 3000);
}

TEST(a_late_main_loop_is_counted_and_the_schedule_restarts) {
  Rig rig;
  rig.at(0);
  CHECK(rig.at(65000));  // 45 ms late
  CHECK_EQ(rig.firmware.late_ticks(), 1);
  CHECK(!rig.at(84999));
  CHECK(rig.at(85000));
}

// A port nobody reads (USB unplugged, the daemon gone): frames dropped whole and counted, the
// ticks go on; reopened, frames flow again.
TEST(a_closed_port_drops_whole_frames_and_ticks_go_on) {
  Rig rig;
  rig.ticks(0, 3);
  const size_t before = rig.board.tx.size();
  rig.board.port_open = false;
  rig.ticks(3, 5);
  CHECK_EQ(rig.board.tx.size(), before);
  CHECK(rig.firmware.stats().tx_dropped_bytes > 5 * 80);
  CHECK_EQ(rig.firmware.stats().frames_sent, 8);
  rig.board.port_open = true;
  rig.ticks(8, 1);
  rg::LinkStats stats;
  const std::vector<rg::Frame> frames =
      frames_of(std::vector<uint8_t>(rig.board.tx.begin() + static_cast<long>(before),
                                     rig.board.tx.end()),
                stats);
  CHECK_EQ(frames.size(), 1);
  CHECK_EQ(tick_of(frames[0]), 8);
  CHECK_EQ(stats.garbage_bytes, 0);
}

// The 32-bit tick on the wire wraps; commands across the wrap are accepted in order.
TEST(tick_counter_wrap) {
  rg::BoardConfig config = rg::kDefaultBoard;
  rg::test::FakeBoard board(config);
  Firmware firmware(board, config);
  firmware.set_first_tick(0xFFFFFFFEull);
  firmware.begin();
  uint32_t wire[4] = {};
  for (uint64_t n = 0; n < 4; ++n) {
    board.set_time_us(n * Firmware::kTickUs);
    firmware.poll();
    wire[n] = firmware.last_sample().tick;
    board.feed(command_frame(wire[n], 10, 20, 30, 40, 1, static_cast<uint8_t>(n)));
    board.set_time_us(n * Firmware::kTickUs + 5000);
    firmware.poll();
  }
  CHECK_EQ(wire[0], 0xFFFFFFFEu);
  CHECK_EQ(wire[1], 0xFFFFFFFFu);
  CHECK_EQ(wire[2], 0u);
  CHECK_EQ(wire[3], 1u);
  CHECK_EQ(firmware.stats().frames_received, 4);
  CHECK_EQ(firmware.stats().frames_rejected, 0);
  CHECK_EQ(firmware.stats().frames_lost, 0);
  CHECK_EQ(firmware.command_tick(), 0x100000001ull);
  board.feed(command_frame(0xFFFFFFFFu, 10, 20, 30, 40, 1, 9));  // the old tick, pre-wrap
  board.set_time_us(3 * Firmware::kTickUs + 6000);
  firmware.poll();
  CHECK_EQ(firmware.stats().frames_rejected, 1);
  CHECK(firmware.last_refusal() == rg::Refusal::kNotNewer);
}
