// The host build's hardware: the sensors and outputs of the vehicle at register level, fed with
// the SITL plant's readings, behind the same Hal the Teensy implements.
//
// The plant sends physical readings (sitl/firmware_mcu.py); these models turn them into what the
// chips would answer: the BNO055's register file (quaternion 2^14 LSB, gyro 16 LSB/dps,
// CALIB_STAT, SYS_STATUS; CONFIGMODE after a power cycle, zero outputs until IMU mode is set),
// the MS5837's PROM (the datasheet's example coefficients, with their CRC-4) and its ADC (the D1
// and D2 that the datasheet's compensation turns into the plant's pressure and temperature, found
// by bisection: the same integers the real chip would give), potentiometer and battery counts
// through the board's calibration, the leak pin. A dead sensor does not acknowledge its address.
#pragma once

#include <cstdint>

#include "board_config.hpp"
#include "hal.hpp"

namespace rg::host {

struct Readings {
  bool imu_dead = false;
  bool baro_dead = false;
  bool leak = false;
  float quat_wxyz[4] = {1.0f, 0.0f, 0.0f, 0.0f};  // NED from FRD
  float rate_rad_s[3] = {};                        // FRD
  uint8_t calib[4] = {};                           // sys gyro accel mag
  float pressure_pa = 101325.0f;
  float temperature_c = 20.0f;
  float piston_mm[4] = {50.0f, 50.0f, 50.0f, 50.0f};
  float battery_v = 12.0f;
};

// The datasheet's example PROM (C1..C6), with C0 carrying its CRC-4.
void example_prom(uint16_t prom[7]);
// D2 then D1 whose compensation gives temperature_c and pressure_pa (to the sensor's 0.01 degC
// and 0.1 mbar), clamped to the 24-bit range.
void ms5837_raw_for(const uint16_t prom[7], float pressure_pa, float temperature_c, uint32_t& d1,
                    uint32_t& d2);

// The serial port is the subclass's: host_main.cpp's tty, the tests' byte queues.
class SimBoard : public Hal {
 public:
  explicit SimBoard(const BoardConfig& board);

  void set_time_us(uint64_t now_us) { now_us_ = now_us; }
  void set_readings(const Readings& readings);
  uint16_t pulse_us(uint8_t piston) const { return pwm_[piston]; }

  uint64_t micros() override { return now_us_; }
  void delay_us(uint32_t) override {}
  bool i2c_write(uint8_t address, const uint8_t* data, size_t length) override;
  bool i2c_write_read(uint8_t address, const uint8_t* tx, size_t tx_length, uint8_t* rx,
                      size_t rx_length) override;
  void pwm_write_us(uint8_t piston, uint16_t pulse_us) override { pwm_[piston] = pulse_us; }
  uint16_t adc_read(AdcChannel channel) override;
  bool leak_input() override { return readings_.leak == board_.leak_active_high; }

 protected:
  ~SimBoard() = default;  // as Hal's: never deleted through a base pointer

 private:
  bool bno_write(const uint8_t* data, size_t length);
  bool bno_read(uint8_t reg, uint8_t* rx, size_t length);
  bool baro_command(uint8_t command, uint8_t* rx, size_t rx_length);
  void fill_bno_outputs();

  const BoardConfig& board_;
  uint64_t now_us_ = 0;
  Readings readings_;
  uint16_t pwm_[4] = {};
  uint8_t bno_regs_[0x80] = {};
  uint16_t prom_[7] = {};
  enum class Conversion { kNone, kD1, kD2 } conversion_ = Conversion::kNone;
};

}  // namespace rg::host
