// The hardware interface: everything the portable core needs from a board, and nothing more.
//
// Two implementations: firmware/teensy (Arduino on the Teensy 4.0/4.1) and firmware/host (a
// Linux process whose "hardware" is the SITL plant). Channels are logical (piston index, the
// battery input), the implementation maps them to pins (firmware/core/board_config.hpp).
//
// Every call returns promptly: an I2C transaction on a dead bus fails (returns false) within
// the implementation's timeout rather than waiting, and serial writes take what fits and drop
// the rest (the core counts the drop). The core never blocks a tick on the hardware.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rg {

enum class AdcChannel : uint8_t { kPistonFl = 0, kPistonBl, kPistonBr, kPistonFr, kBattery };

class Hal {
 public:

  // Microseconds since boot, monotonic (64 bits: never wraps).
  virtual uint64_t micros() = 0;
  // Wait; used only during start-up (Firmware::begin), never by a tick. The host's clock is
  // the plant's, so there it returns at once.
  virtual void delay_us(uint32_t us) = 0;

  // Write `length` bytes to the 7-bit address; true when every byte was acknowledged.
  virtual bool i2c_write(uint8_t address, const uint8_t* data, size_t length) = 0;
  // Write `tx_length` bytes (a register or command), then read `rx_length` bytes after a
  // repeated start (tx_length 0: a plain read); true when the device answered throughout.
  virtual bool i2c_write_read(uint8_t address, const uint8_t* tx, size_t tx_length, uint8_t* rx,
                              size_t rx_length) = 0;

  // RC pulse width on a piston's output, in microseconds; 0 stops the pulses.
  virtual void pwm_write_us(uint8_t piston, uint16_t pulse_us) = 0;
  // ADC counts (the resolution of BoardConfig::adc_bits).
  virtual uint16_t adc_read(AdcChannel channel) = 0;
  // The leak sensor's input level (true: high).
  virtual bool leak_input() = 0;

  // Bytes received on the link, at most `capacity`; 0 when none are waiting.
  virtual size_t serial_read(uint8_t* buffer, size_t capacity) = 0;
  // Bytes the port can take now without blocking.
  virtual size_t serial_write_space() = 0;
  // Queue bytes to send (at most serial_write_space()); returns how many were taken.
  virtual size_t serial_write(const uint8_t* data, size_t length) = 0;

 protected:
  // Not virtual, and not public: a board is never deleted through a Hal pointer, and a virtual
  // destructor would bring operator delete (and with it the heap) into the image.
  ~Hal() = default;
};

}  // namespace rg
