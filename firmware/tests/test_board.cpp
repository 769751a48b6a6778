// board_config.hpp against the vehicle file: the Teensy build's PWM limits are the ones the
// daemon's model and the SITL plant use (autopilot/model/vehicles/reefglider.toml [actuator]).
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "board_config.hpp"
#include "check.hpp"

namespace {

long toml_integer(const std::string& text, const char* key) {
  const std::regex pattern(std::string("\\n") + key + "\\s*=\\s*(\\d+)");
  std::smatch match;
  return std::regex_search(text, match, pattern) ? std::stol(match[1]) : -1;
}

}  // namespace

TEST(board_pwm_limits_are_the_vehicle_files) {
  std::ifstream file(REPO_ROOT "/autopilot/model/vehicles/reefglider.toml");
  std::stringstream text;
  text << file.rdbuf();
  CHECK_EQ(toml_integer(text.str(), "pwm_min_us"), rg::kDefaultBoard.pwm_min_us);
  CHECK_EQ(toml_integer(text.str(), "pwm_max_us"), rg::kDefaultBoard.pwm_max_us);
}

TEST(board_pot_calibration_spans_a_tenth_of_a_millimetre_per_count) {
  // The vehicle file's position_resolution_mm = 0.1 assumes a 10-bit ADC over the stroke.
  CHECK_EQ(rg::kDefaultBoard.adc_bits, 10);
  for (const rg::PotCalibration& pot : rg::kDefaultBoard.pot) {
    CHECK(pot.wired);
    CHECK_EQ(pot.counts_at_100_mm - pot.counts_at_0_mm, 1000);
  }
}
