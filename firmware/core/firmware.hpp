// The firmware: the MCU is the vehicle's clock (docs/mcu-link.md, "The tick rule").
//
// Every 20 ms tick: evaluate the watchdog, read the sensors (a dead one costs its status bit and
// NaN, never a wait), drive the pistons, and send one REEFGLIDER_MCU_SENSORS frame (a HEARTBEAT
// first on every tick divisible by 50). Between ticks, received bytes are parsed and each valid
// REEFGLIDER_MCU_COMMAND becomes the command in force and is applied at once.
//
// Commands are checked exactly as sitl/mcu_emulator.py checks them (the same counters):
// from (system id, component 1); addressed to (system id or 0, component 158 or 0); a tick
// already sent and newer than the command in force; finite targets within 0..100 mm; known
// flags only. The watchdog: no valid command for 500 ms (and at boot) drives every piston to
// 100 mm and sets WATCHDOG_SURFACING until a valid command arrives; each trip after a valid
// command counts one timeout.
//
// The tick counter on the wire is 32 bits; inside it is 64. A command's tick is matched against
// the ticks already sent: literally before the counter first wraps (as the emulator does), and
// after it as the most recent sent tick with those low 32 bits, so a wrap is seamless.
#pragma once

#include <cstdint>

#include "bno055.hpp"
#include "board_config.hpp"
#include "hal.hpp"
#include "link.hpp"
#include "ms5837.hpp"
#include "pistons.hpp"

namespace rg {

enum McuStatusBits : uint16_t {
  kStatusWatchdogSurfacing = 1,
  kStatusImuFault = 2,
  kStatusBaroFault = 4,
  kStatusPistonStall = 8,
};
enum CommandFlagBits : uint8_t { kFlagArmed = 1, kFlagHold = 2 };

// Why a command was refused (the emulator's reasons), kNone when accepted.
enum class Refusal : uint8_t {
  kNone,
  kNotFromAutopilot,
  kAddressedElsewhere,
  kTickNotSent,
  kNotNewer,
  kBadTarget,
  kUnknownFlags,
};

class Firmware {
 public:
  static constexpr uint64_t kTickUs = 20000;
  static constexpr uint64_t kWatchdogUs = 500000;
  static constexpr uint32_t kHeartbeatEveryTicks = 50;
  static constexpr size_t kRxBudgetBytes = 4096;  // per poll, so that a flood cannot delay a tick

  Firmware(Hal& hal, const BoardConfig& board);

  // Start-up: configure the sensors (may wait a second for a BNO055 just powered), drive the
  // pistons to the surfacing position, and schedule tick 0 for now.
  void begin();
  // The main loop's body: take received bytes (at most kRxBudgetBytes), then run the tick if
  // it is due. Returns true when a tick ran.
  bool poll();

  const LinkStats& stats() const { return stats_; }
  bool watchdog_active() const { return watchdog_active_; }
  bool has_command() const { return has_command_; }
  uint64_t command_tick() const { return command_tick_; }
  const WireCommand& command() const { return command_; }
  Refusal last_refusal() const { return last_refusal_; }
  uint16_t pwm_us(uint8_t piston) const { return pwm_us_[piston]; }
  uint64_t ticks_sent() const { return ticks_sent_; }
  uint32_t late_ticks() const { return late_ticks_; }
  const SensorSample& last_sample() const { return sample_; }

  // Test hook: start the tick counter elsewhere (the wrap test); before begin().
  void set_first_tick(uint64_t tick) { ticks_sent_ = tick; }

 private:
  void receive(uint64_t now_us);
  void handle_frame(const Frame& frame, uint64_t now_us);
  Refusal check(const Frame& frame, const WireCommand& command, uint64_t& full_tick) const;
  bool evaluate_watchdog(uint64_t now_us);  // true when it changed
  void actuate();
  void tick(uint64_t now_us);
  void read_analog();
  void send(const uint8_t* data, size_t length);

  Hal& hal_;
  const BoardConfig& board_;
  FrameReceiver receiver_;
  FrameSender sender_;
  Bno055 imu_;
  Ms5837 baro_;
  StallDetector stall_;
  LinkStats stats_ = {};

  uint64_t next_tick_us_ = 0;
  uint64_t ticks_sent_ = 0;       // the tick of the next frame = frames sent so far
  bool any_sent_ = false;
  uint32_t late_ticks_ = 0;

  bool has_command_ = false;
  WireCommand command_ = {};
  uint64_t command_tick_ = 0;
  uint64_t command_at_us_ = 0;
  bool watchdog_active_ = true;
  Refusal last_refusal_ = Refusal::kNone;

  bool hold_latched_ = false;
  float hold_mm_[4] = {};
  float position_mm_[4] = {};
  float battery_v_ = 0.0f;
  bool leak_ = false;
  uint16_t pwm_us_[4] = {};
  SensorSample sample_ = {};
};

}  // namespace rg
