// The Teensy 4.0 / 4.1 build: the portable core on the Arduino framework (PlatformIO,
// firmware/platformio.ini). Everything vehicle-specific is in core/board_config.hpp.
//
// The link is the USB serial (CDC; the baud rate is ignored). Frames are written only when the
// USB buffer has room for the whole frame (Serial.availableForWrite), so a host that stopped
// reading costs dropped frames, never a blocked tick.
#include <Arduino.h>
#include <Wire.h>

#include "board_config.hpp"
#include "firmware.hpp"

namespace {

constexpr uint32_t kPwmHz = 50;
constexpr uint8_t kPwmBits = 15;  // 0.61 us per step at 50 Hz
constexpr uint32_t kPwmPeriodUs = 1000000 / kPwmHz;

class TeensyBoard final : public rg::Hal {
 public:
  explicit TeensyBoard(const rg::BoardConfig& board) : board_(board) {}

  void setup() {
    Serial.begin(115200);
    Wire.begin();
    Wire.setClock(board_.i2c_clock_hz);
    analogReadResolution(board_.adc_bits);
    analogWriteResolution(kPwmBits);
    for (uint8_t piston = 0; piston < 4; ++piston) {
      analogWriteFrequency(board_.pin_pwm[piston], kPwmHz);
      analogWrite(board_.pin_pwm[piston], 0);  // no pulses until the core drives them
    }
    pinMode(board_.pin_leak, board_.leak_active_high ? INPUT_PULLDOWN : INPUT_PULLUP);
  }

  // micros() is 32 bits (it wraps after 71 minutes): extended here to 64.
  uint64_t micros() override {
    const uint32_t now = ::micros();
    if (now < last_) high_ += uint64_t{1} << 32;
    last_ = now;
    return high_ | now;
  }
  void delay_us(uint32_t us) override { delayMicroseconds(us); }

  bool i2c_write(uint8_t address, const uint8_t* data, size_t length) override {
    Wire.beginTransmission(address);
    Wire.write(data, length);
    return Wire.endTransmission() == 0;
  }
  bool i2c_write_read(uint8_t address, const uint8_t* tx, size_t tx_length, uint8_t* rx,
                      size_t rx_length) override {
    if (tx_length > 0) {
      Wire.beginTransmission(address);
      Wire.write(tx, tx_length);
      if (Wire.endTransmission(false) != 0) return false;  // repeated start
    }
    if (Wire.requestFrom(address, static_cast<uint8_t>(rx_length)) != rx_length) return false;
    for (size_t i = 0; i < rx_length; ++i) rx[i] = static_cast<uint8_t>(Wire.read());
    return true;
  }

  void pwm_write_us(uint8_t piston, uint16_t pulse_us) override {
    const uint32_t full = (uint32_t{1} << kPwmBits) - 1;
    analogWrite(board_.pin_pwm[piston],
                static_cast<int>(static_cast<uint32_t>(pulse_us) * full / kPwmPeriodUs));
  }
  uint16_t adc_read(rg::AdcChannel channel) override {
    const uint8_t pin = channel == rg::AdcChannel::kBattery
                            ? board_.pin_battery
                            : board_.pin_pot[static_cast<uint8_t>(channel)];
    return static_cast<uint16_t>(analogRead(pin));
  }
  bool leak_input() override { return digitalRead(board_.pin_leak) == HIGH; }

  size_t serial_read(uint8_t* buffer, size_t capacity) override {
    size_t count = 0;
    while (count < capacity && Serial.available() > 0) {
      buffer[count++] = static_cast<uint8_t>(Serial.read());
    }
    return count;
  }
  size_t serial_write_space() override {
    const int space = Serial.availableForWrite();
    return space > 0 ? static_cast<size_t>(space) : 0;
  }
  size_t serial_write(const uint8_t* data, size_t length) override {
    return Serial.write(data, length);
  }

 private:
  const rg::BoardConfig& board_;
  uint32_t last_ = 0;
  uint64_t high_ = 0;
};

TeensyBoard board(rg::kDefaultBoard);
rg::Firmware firmware(board, rg::kDefaultBoard);

}  // namespace

void setup() {
  board.setup();
  firmware.begin();
}

void loop() { firmware.poll(); }
