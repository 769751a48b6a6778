// Blue Robotics Bar30: the MS5837-30BA pressure sensor on I2C (datasheet REV C2 12/2019).
//
// The conversions follow the datasheet's flow chart: first order (dT, TEMP, OFF, SENS, P) and
// the second-order temperature compensation (Ti, OFFi, SENSi). Divisions by 2^n are floor
// divisions (an arithmetic shift), which is what reproduces every value of the datasheet's
// worked example (D1 4958179, D2 6815414 -> TEMP 1981, P 39998); its table prints OFF as
// 2381326464, a typo for 2381323464.
//
// The driver never waits: each tick it reads the conversion it started on the previous tick
// (OSR 2048, 4.54 ms at most, well inside the 20 ms tick) and starts the next. Pressure (D1) is
// converted every tick but one in 50, where the temperature (D2) is refreshed, so the reported
// pressure repeats its previous value on that one tick. A failed transaction or an ADC result
// of 0 (the sensor's answer to a read without a conversion) marks the sensor dead: NaN out, and
// a fresh reset + PROM read a second later, so a sensor plugged back in comes back by itself.
#pragma once

#include <cstdint>

#include "hal.hpp"

namespace rg {

struct Ms5837Result {
  int32_t temp_centi_c;       // 0.01 degC
  int32_t pressure_deci_mbar; // 0.1 mbar = 10 Pa
};

struct Ms5837Intermediate {  // the datasheet's first-order variables, for the worked example
  int32_t dT;
  int32_t temp;
  int64_t off;
  int64_t sens;
  int32_t p;
};

// First order only (datasheet figure "PRESSURE AND TEMPERATURE CALCULATION"). c[1..6] = C1..C6.
Ms5837Intermediate ms5837_first_order(const uint16_t c[7], uint32_t d1, uint32_t d2);
// First and second order: what the driver reports.
Ms5837Result ms5837_compensate(const uint16_t c[7], uint32_t d1, uint32_t d2);
// The PROM's CRC-4 (datasheet "CRC CHECK"): returns the 4-bit code over words 0..6.
uint8_t ms5837_crc4(const uint16_t prom[7]);

class Ms5837 {
 public:
  static constexpr uint8_t kCmdReset = 0x1E;
  static constexpr uint8_t kCmdPromRead = 0xA0;  // + 2 * word
  static constexpr uint8_t kCmdConvertD1 = 0x46; // OSR 2048
  static constexpr uint8_t kCmdConvertD2 = 0x56; // OSR 2048
  static constexpr uint8_t kCmdAdcRead = 0x00;
  static constexpr uint32_t kTemperatureEveryTicks = 50;
  static constexpr uint32_t kRetryTicks = 50;

  Ms5837(Hal& hal, uint8_t address) : hal_(hal), address_(address) {}

  // Start-up: reset, PROM, one temperature and one pressure conversion, waiting as the
  // datasheet asks (a few ms), so that tick 0 carries a pressure. False: the sensor is dead
  // (the ticks keep retrying).
  bool begin();
  // Once per tick: advance the conversion pipeline.
  void tick();
  bool healthy() const { return state_ == State::kRunning && have_pressure_; }
  float pressure_pa() const;    // NaN unless healthy
  float temperature_c() const;  // NaN unless healthy

 private:
  enum class State { kReset, kProm, kRunning, kDead };
  enum class Pending { kNone, kD1, kD2 };
  void fail();
  bool begin_steps();
  bool read_prom();
  bool read_adc(uint32_t& adc);
  bool start(uint8_t command, Pending pending);

  Hal& hal_;
  uint8_t address_;
  State state_ = State::kReset;
  Pending pending_ = Pending::kNone;
  uint16_t prom_[7] = {};
  uint32_t d2_ = 0;
  bool have_d2_ = false;
  bool have_pressure_ = false;
  Ms5837Result result_ = {};
  uint32_t ticks_ = 0;
  uint32_t retry_in_ = 0;
};

}  // namespace rg
