// The smallest program around the core, for firmware/tools/cross_size.sh: a board that does
// nothing, so the linked size is the core's (plus the parts of newlib-nano it calls).
#include "board_config.hpp"
#include "firmware.hpp"

namespace {

class NullBoard final : public rg::Hal {
 public:
  uint64_t micros() override { return ++now_; }
  void delay_us(uint32_t us) override { now_ += us; }
  bool i2c_write(uint8_t, const uint8_t*, size_t) override { return false; }
  bool i2c_write_read(uint8_t, const uint8_t*, size_t, uint8_t*, size_t) override {
    return false;
  }
  void pwm_write_us(uint8_t, uint16_t pulse_us) override { last_pulse_ = pulse_us; }
  uint16_t adc_read(rg::AdcChannel) override { return 512; }
  bool leak_input() override { return false; }
  size_t serial_read(uint8_t*, size_t) override { return 0; }
  size_t serial_write_space() override { return 512; }
  size_t serial_write(const uint8_t*, size_t length) override { return length; }

 private:
  uint64_t now_ = 0;
  uint16_t last_pulse_ = 0;
};

NullBoard board;
rg::Firmware firmware(board, rg::kDefaultBoard);

}  // namespace

int main() {
  firmware.begin();
  for (;;) firmware.poll();
}
