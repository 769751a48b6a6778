#include "pistons.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace rg {

uint16_t stroke_to_pwm_us(float stroke_mm, const BoardConfig& board) {
  float stroke = std::isnan(stroke_mm) ? kStrokeMm : stroke_mm;
  stroke = stroke < 0.0f ? 0.0f : (stroke > kStrokeMm ? kStrokeMm : stroke);
  const float span = static_cast<float>(board.pwm_max_us - board.pwm_min_us);
  return static_cast<uint16_t>(
      std::lround(static_cast<float>(board.pwm_min_us) + span * stroke / kStrokeMm));
}

float pot_counts_to_mm(uint16_t counts, const PotCalibration& calibration) {
  if (!calibration.wired || calibration.counts_at_100_mm == calibration.counts_at_0_mm) {
    return NAN;
  }
  const float span = static_cast<float>(calibration.counts_at_100_mm) -
                     static_cast<float>(calibration.counts_at_0_mm);
  return (static_cast<float>(counts) - static_cast<float>(calibration.counts_at_0_mm)) *
         kStrokeMm / span;
}

float battery_counts_to_v(uint16_t counts, const BoardConfig& board) {
  const float full_scale = static_cast<float>((1u << board.adc_bits) - 1u);
  return static_cast<float>(counts) / full_scale * board.adc_reference_v *
         board.battery_divider_ratio;
}

void StallDetector::update(uint8_t piston, float target_mm, float position_mm) {
  const bool driven = !std::isnan(target_mm) && !std::isnan(position_mm) &&
                      std::fabs(target_mm - position_mm) > kDrivenMm;
  if (!driven || std::fabs(position_mm - anchor_mm_[piston]) >= kStallMm) {
    anchor_mm_[piston] = position_mm;
    still_ticks_[piston] = 0;
  } else if (still_ticks_[piston] < kStallTicks) {
    ++still_ticks_[piston];
  }
}

bool StallDetector::stalled() const {
  return std::any_of(std::begin(still_ticks_), std::end(still_ticks_),
                     [](uint32_t ticks) { return ticks >= kStallTicks; });
}

}  // namespace rg
