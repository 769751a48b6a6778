// The one place for the vehicle's wiring and calibration: pins, I2C addresses, ADC calibration,
// PWM limits. docs/vehicle-setup.md has the pin table and the calibration procedure; change the
// numbers here (and reflash) after calibrating a vehicle.
//
// The core reads a BoardConfig (a plain struct, so the host build can override a field from its
// command line: the SITL runner passes the vehicle file's PWM limits); kDefaultBoard below is what
// the Teensy build uses. tests/test_board.cpp checks the PWM limits against
// autopilot/model/vehicles/reefglider.toml.
#pragma once

#include <cstdint>

namespace rg {

// Counts of a piston's potentiometer at both ends of the stroke (see docs/vehicle-setup.md,
// "Calibrating the potentiometers"). wired = false: no potentiometer, the frame carries NaN.
struct PotCalibration {
  bool wired;
  uint16_t counts_at_0_mm;
  uint16_t counts_at_100_mm;
};

struct BoardConfig {
  // ---- MAVLink ids (docs/mcu-link.md) ----
  uint8_t system_id = 1;

  // ---- Teensy pins (Teensy 4.0 and 4.1 have these on the same pads) ----
  // RC PWM to the Actuonix LAC boards, FL BL BR FR: FlexPWM pins, 50 Hz.
  uint8_t pin_pwm[4] = {2, 3, 4, 5};
  // Potentiometer wipers (through a 1k series resistor), FL BL BR FR: A0..A3.
  uint8_t pin_pot[4] = {14, 15, 16, 17};
  // Battery divider midpoint: A6.
  uint8_t pin_battery = 20;
  // Leak sensor signal (Blue Robotics SOS: high when wet).
  uint8_t pin_leak = 6;
  // I2C: Wire on pins 18 (SDA) and 19 (SCL), 400 kHz, 3.3 V pull-ups on the sensor boards.
  uint32_t i2c_clock_hz = 400000;

  // ---- I2C addresses ----
  uint8_t bno055_address = 0x28;  // ADR (COM3) low; 0x29 with it high
  uint8_t ms5837_address = 0x76;  // fixed

  // ---- BNO055 placement: AXIS_MAP_CONFIG / AXIS_MAP_SIGN (datasheet 3.4, P0..P7) ----
  // The defaults (P1) expect the chip's +Y towards the bow, +X to starboard, +Z up.
  uint8_t bno055_axis_map_config = 0x24;
  uint8_t bno055_axis_map_sign = 0x00;

  // ---- RC PWM (autopilot/model/vehicles/reefglider.toml [actuator]) ----
  uint16_t pwm_min_us = 1000;  // stroke 0 mm
  uint16_t pwm_max_us = 2000;  // stroke 100 mm

  // ---- ADC ----
  uint8_t adc_bits = 10;       // analogReadResolution; 0.1 mm per count over the pot
  float adc_reference_v = 3.3f;
  PotCalibration pot[4] = {{true, 12, 1012}, {true, 12, 1012}, {true, 12, 1012},
                           {true, 12, 1012}};
  // Battery divider: 30 k over 7.5 k, so 12.6 V reads 2.52 V at the pin.
  float battery_divider_ratio = 5.0f;

  // ---- Leak ----
  bool leak_active_high = true;
};

inline constexpr BoardConfig kDefaultBoard{};

}  // namespace rg
