// The pistons and the analog inputs: stroke to RC pulse, potentiometer and battery counts to
// units, and the stall detector of PISTON_STALL.
#pragma once

#include <cstdint>

#include "board_config.hpp"

namespace rg {

inline constexpr float kStrokeMm = 100.0f;

// The RC pulse for a stroke: pwm_min_us at 0 mm, pwm_max_us at 100 mm, linear, rounded to the
// microsecond; strokes outside 0..100 mm (and NaN) are clamped to the nearer end (NaN: 100 mm,
// the surfacing end). The same mapping as autopilot/model/vehicle.py stroke_to_pwm_us.
uint16_t stroke_to_pwm_us(float stroke_mm, const BoardConfig& board);

// A potentiometer's counts as a stroke (mm), from its two calibration points; NaN when no
// potentiometer is wired. Not clamped: a reading just past an end says so.
float pot_counts_to_mm(uint16_t counts, const PotCalibration& calibration);

// Battery volts from the divider's counts.
float battery_counts_to_v(uint16_t counts, const BoardConfig& board);

// PISTON_STALL: a piston that is driven (its target more than kDrivenMm from where it reads)
// but has not moved kStallMm in kStallTicks. The same rule as the SITL plant's model (no
// 0.3 mm of motion in 1 s while driven).
class StallDetector {
 public:
  static constexpr float kStallMm = 0.3f;
  static constexpr float kDrivenMm = 1.0f;
  static constexpr uint32_t kStallTicks = 50;

  // One tick: target_mm NaN means not driven (HOLD, or no feedback); position_mm NaN: no
  // potentiometer on this piston (never stalls).
  void update(uint8_t piston, float target_mm, float position_mm);
  bool stalled() const;

 private:
  float anchor_mm_[4] = {};
  uint32_t still_ticks_[4] = {};
};

}  // namespace rg
