// The test board: the host's simulated devices, a serial port made of two byte queues, and a
// clock the test moves by hand.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "firmware.hpp"
#include "sim_devices.hpp"

namespace rg::test {

class FakeBoard final : public host::SimBoard {
 public:
  explicit FakeBoard(const BoardConfig& board) : SimBoard(board) {}

  size_t serial_read(uint8_t* buffer, size_t capacity) override {
    const size_t count = rx.size() - rx_at < capacity ? rx.size() - rx_at : capacity;
    std::memcpy(buffer, rx.data() + rx_at, count);
    rx_at += count;
    return count;
  }
  size_t serial_write_space() override { return port_open ? 4096 : 0; }
  size_t serial_write(const uint8_t* data, size_t length) override {
    tx.insert(tx.end(), data, data + length);
    return length;
  }
  void feed(const std::vector<uint8_t>& bytes) { rx.insert(rx.end(), bytes.begin(), bytes.end()); }
  size_t rx_waiting() const { return rx.size() - rx_at; }

  std::vector<uint8_t> rx;
  size_t rx_at = 0;
  std::vector<uint8_t> tx;
  bool port_open = true;
};

// A board, the firmware on it, started at t = 0.
struct Rig {
  BoardConfig config = kDefaultBoard;
  FakeBoard board{config};
  Firmware firmware{board, config};

  Rig() { firmware.begin(); }

  // Move the clock to t_us and run the main loop once.
  bool at(uint64_t t_us) {
    board.set_time_us(t_us);
    return firmware.poll();
  }
  // Run ticks 0..count-1 at 20 ms each from the current schedule (t = 0 onwards).
  void ticks(uint64_t first, uint64_t count) {
    for (uint64_t n = first; n < first + count; ++n) at(n * Firmware::kTickUs);
  }
};

// A REEFGLIDER_MCU_COMMAND frame as the daemon sends it.
std::vector<uint8_t> command_frame(uint32_t tick, float fl = 40.0f, float bl = 45.0f,
                                   float br = 55.0f, float fr = 60.0f, uint8_t flags = 1,
                                   uint8_t sequence = 0);

}  // namespace rg::test
