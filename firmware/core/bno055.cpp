#include "bno055.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace rg {

namespace {

constexpr float kQuaternionLsb = 1.0f / 16384.0f;        // 1 = 2^14 LSB
constexpr float kGyroRadPerLsb = 3.14159265358979f / (180.0f * 16.0f);  // 16 LSB per dps
constexpr uint8_t kFusionRunning = 5;
constexpr uint8_t kOffsetGyro = 0x14 - 0x14;
constexpr uint8_t kOffsetQuaternion = 0x20 - 0x14;
constexpr uint8_t kOffsetCalib = 0x35 - 0x14;
constexpr uint8_t kOffsetSysStatus = 0x39 - 0x14;

int16_t le16(const uint8_t* bytes) {
  return static_cast<int16_t>(static_cast<uint16_t>(bytes[0] | (bytes[1] << 8)));
}

}  // namespace

bool bno055_decode(const uint8_t burst[38], ImuSample& out) {
  if (burst[kOffsetSysStatus] != kFusionRunning) return false;
  const uint8_t* g = burst + kOffsetGyro;
  const uint8_t* q = burst + kOffsetQuaternion;
  const float w = le16(q) * kQuaternionLsb;
  const float x = le16(q + 2) * kQuaternionLsb;
  const float y = le16(q + 4) * kQuaternionLsb;
  const float z = le16(q + 6) * kQuaternionLsb;
  out.quat_wxyz[0] = w;
  out.quat_wxyz[1] = y;
  out.quat_wxyz[2] = x;
  out.quat_wxyz[3] = -z;
  out.rate_rad_s[0] = le16(g + 2) * kGyroRadPerLsb;
  out.rate_rad_s[1] = le16(g) * kGyroRadPerLsb;
  out.rate_rad_s[2] = -le16(g + 4) * kGyroRadPerLsb;
  const uint8_t calib = burst[kOffsetCalib];
  out.calib_sys = static_cast<uint8_t>((calib >> 6) & 3);
  out.calib_gyro = static_cast<uint8_t>((calib >> 4) & 3);
  out.calib_accel = static_cast<uint8_t>((calib >> 2) & 3);
  out.calib_mag = static_cast<uint8_t>(calib & 3);
  return true;
}

bool Bno055::write(uint8_t reg, uint8_t value) {
  const uint8_t bytes[2] = {reg, value};
  return hal_.i2c_write(board_.bno055_address, bytes, 2);
}

bool Bno055::enter_config() {
  uint8_t id = 0;
  const uint8_t reg = kRegChipId;
  return hal_.i2c_write_read(board_.bno055_address, &reg, 1, &id, 1) && id == kChipId &&
         write(kRegPageId, 0) && write(kRegOprMode, kModeConfig);
}

// In CONFIGMODE (entered at least 19 ms ago): placement, units (m/s^2, dps, degrees), IMU mode.
bool Bno055::start_fusion() {
  return write(kRegAxisMapConfig, board_.bno055_axis_map_config) &&
         write(kRegAxisMapSign, board_.bno055_axis_map_sign) && write(kRegUnitSel, 0x00) &&
         write(kRegOprMode, kModeImu);
}

void Bno055::fail() {
  healthy_ = false;
  state_ = State::kDead;
  wait_ = kRetryTicks;
}

bool Bno055::begin() {
  constexpr uint32_t kPollUs = 10000;
  constexpr int kPolls = 100;  // 1 s: the chip answers 650 ms after power-on
  bool answered = false;
  for (int poll = 0; poll < kPolls && !answered; ++poll) {
    answered = enter_config();
    if (!answered) hal_.delay_us(kPollUs);
  }
  if (!answered) {
    fail();
    return false;
  }
  hal_.delay_us(20000);  // any mode -> CONFIGMODE: 19 ms
  if (!start_fusion()) {
    fail();
    return false;
  }
  hal_.delay_us(10000);  // CONFIGMODE -> any mode: 7 ms
  state_ = State::kRunning;
  wait_ = kNotRunningTicks;
  tick();
  return healthy_;
}

void Bno055::tick() {
  switch (state_) {
    case State::kDead:
      if (--wait_ == 0) state_ = State::kConfigure;
      return;
    case State::kConfigure:
      if (enter_config()) {
        state_ = State::kStartFusion;  // one tick (20 ms) in CONFIGMODE before the next writes
      } else {
        fail();
      }
      return;
    case State::kStartFusion:
      if (start_fusion()) {
        state_ = State::kRunning;
        wait_ = kNotRunningTicks;
      } else {
        fail();
      }
      return;
    case State::kRunning:
      break;
  }
  uint8_t burst[kBurstLength] = {};
  const uint8_t reg = kRegBurstStart;
  if (!hal_.i2c_write_read(board_.bno055_address, &reg, 1, burst, kBurstLength)) {
    fail();
    return;
  }
  healthy_ = bno055_decode(burst, sample_);
  if (healthy_) {
    wait_ = kNotRunningTicks;
  } else if (--wait_ == 0) {
    state_ = State::kConfigure;
  }
}

ImuSample Bno055::sample() const {
  if (healthy_) return sample_;
  ImuSample dead{};
  std::fill(std::begin(dead.quat_wxyz), std::end(dead.quat_wxyz), NAN);
  std::fill(std::begin(dead.rate_rad_s), std::end(dead.rate_rad_s), NAN);
  return dead;
}

}  // namespace rg
