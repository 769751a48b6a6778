// Bosch BNO055 on I2C in IMU fusion mode (datasheet BST-BNO055-DS000-14): quaternion, gyro rates
// and CALIB_STAT, all from one 38-byte burst read per tick (GYR_DATA 0x14 to SYS_STATUS 0x39,
// under 1 ms at 400 kHz).
//
// Frames. With the placement of board_config.hpp (AXIS_MAP P1: chip +Y to the bow, +X to
// starboard, +Z up) the BNO055 reports the orientation of those right-forward-up axes in an
// east-north-up world. docs/mcu-link.md wants the NED-from-FRD quaternion and FRD rates; both
// conversions are the same 180 degree turn about (1, 1, 0)/sqrt(2), which swaps x and y and
// negates z: q_ned_frd = (w, y, x, -z), (p, q, r) = (gy, gx, -gz).
//
// Health. The sensor is healthy while it answers and SYS_STATUS reads 5 ("sensor fusion
// algorithm running"); otherwise the frame carries NaN attitude and rates, calibration 0 and
// IMU_FAULT, and a second later the driver configures it again (a BNO055 plugged back in boots
// in CONFIGMODE, whose outputs are zero).
#pragma once

#include <cstdint>

#include "board_config.hpp"
#include "hal.hpp"

namespace rg {

struct ImuSample {
  float quat_wxyz[4];
  float rate_rad_s[3];
  uint8_t calib_sys, calib_gyro, calib_accel, calib_mag;
};

// Decode the burst read (38 bytes from register 0x14) into the link's frames and units.
// Returns false when SYS_STATUS says the fusion is not running.
bool bno055_decode(const uint8_t burst[38], ImuSample& out);

class Bno055 {
 public:
  static constexpr uint8_t kRegChipId = 0x00;
  static constexpr uint8_t kChipId = 0xA0;
  static constexpr uint8_t kRegPageId = 0x07;
  static constexpr uint8_t kRegBurstStart = 0x14;  // GYR_DATA_X_LSB
  static constexpr uint8_t kBurstLength = 38;      // to SYS_STATUS (0x39)
  static constexpr uint8_t kRegUnitSel = 0x3B;
  static constexpr uint8_t kRegOprMode = 0x3D;
  static constexpr uint8_t kRegAxisMapConfig = 0x41;
  static constexpr uint8_t kRegAxisMapSign = 0x42;
  static constexpr uint8_t kModeConfig = 0x00;
  static constexpr uint8_t kModeImu = 0x08;
  static constexpr uint32_t kRetryTicks = 50;
  static constexpr uint32_t kNotRunningTicks = 50;  // fusion not running this long: reconfigure

  Bno055(Hal& hal, const BoardConfig& board) : hal_(hal), board_(board) {}

  // Start-up: wait up to 1 s for the chip to answer (650 ms power-on), then configure it.
  bool begin();
  // Once per tick: the burst read, or a step of reconfiguration.
  void tick();
  bool healthy() const { return healthy_; }
  // The latest sample; NaN and calibration 0 unless healthy.
  ImuSample sample() const;

 private:
  enum class State { kConfigure, kStartFusion, kRunning, kDead };
  bool write(uint8_t reg, uint8_t value);
  bool enter_config();
  bool start_fusion();
  void fail();

  Hal& hal_;
  const BoardConfig& board_;
  State state_ = State::kConfigure;
  bool healthy_ = false;
  ImuSample sample_ = {};
  uint32_t wait_ = 0;
};

}  // namespace rg
