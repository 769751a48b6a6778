#include "firmware.hpp"

#include <cmath>
#include <cstring>

namespace rg {

namespace {
constexpr uint64_t kLastUnwrappedTick = 0xFFFFFFFFull;
constexpr size_t kReadChunk = 64;
}  // namespace

Firmware::Firmware(Hal& hal, const BoardConfig& board)
    : hal_(hal), board_(board), sender_(board.system_id), imu_(hal, board),
      baro_(hal, board.ms5837_address) {}

void Firmware::begin() {
  imu_.begin();
  baro_.begin();
  read_analog();
  actuate();  // the watchdog is active at boot: surfacing until the first valid command
  next_tick_us_ = hal_.micros();
}

bool Firmware::poll() {
  const uint64_t now = hal_.micros();
  receive(now);
  if (evaluate_watchdog(now)) actuate();  // surfacing starts the moment 500 ms have passed
  if (now < next_tick_us_) return false;
  tick(now);
  next_tick_us_ += kTickUs;
  if (now >= next_tick_us_) {  // a whole period late: count it and start the schedule again
    ++late_ticks_;
    next_tick_us_ = now + kTickUs;
  }
  return true;
}

void Firmware::receive(uint64_t now_us) {
  uint8_t chunk[kReadChunk];
  size_t budget = kRxBudgetBytes;
  while (budget > 0) {
    const size_t count = hal_.serial_read(chunk, budget < kReadChunk ? budget : kReadChunk);
    if (count == 0) break;
    budget -= count;
    for (size_t i = 0; i < count; ++i) {
      receiver_.push(chunk[i]);
      while (receiver_.next(stats_)) handle_frame(receiver_.frame(), now_us);
    }
  }
}

Refusal Firmware::check(const Frame& frame, const WireCommand& command,
                        uint64_t& full_tick) const {
  if (frame.sysid != board_.system_id || frame.compid != kAutopilotComponentId) {
    return Refusal::kNotFromAutopilot;
  }
  if ((command.target_system != 0 && command.target_system != board_.system_id) ||
      (command.target_component != 0 && command.target_component != kMcuComponentId)) {
    return Refusal::kAddressedElsewhere;
  }
  if (!any_sent_) return Refusal::kTickNotSent;
  const uint64_t last_sent = ticks_sent_ - 1;
  if (last_sent <= kLastUnwrappedTick) {
    full_tick = command.tick;
    if (full_tick > last_sent) return Refusal::kTickNotSent;
  } else {
    full_tick = last_sent - static_cast<uint32_t>(static_cast<uint32_t>(last_sent) - command.tick);
  }
  if (has_command_ && full_tick <= command_tick_) return Refusal::kNotNewer;
  for (float target : command.target_mm) {
    if (!std::isfinite(target) || target < 0.0f || target > kStrokeMm) {
      return Refusal::kBadTarget;
    }
  }
  if ((command.flags & ~(kFlagArmed | kFlagHold)) != 0) return Refusal::kUnknownFlags;
  return Refusal::kNone;
}

void Firmware::handle_frame(const Frame& frame, uint64_t now_us) {
  if (frame.msgid != kCommandMsgId) {
    ++stats_.other_messages;
    return;
  }
  const WireCommand received = decode_command(frame);
  uint64_t received_tick = 0;
  last_refusal_ = check(frame, received, received_tick);
  if (last_refusal_ != Refusal::kNone) {
    ++stats_.frames_rejected;
    return;
  }
  if (has_command_ && received_tick > command_tick_ + 1) {
    stats_.frames_lost += static_cast<uint32_t>(received_tick - command_tick_ - 1);
  }
  command_ = received;
  command_tick_ = received_tick;
  command_at_us_ = now_us;
  has_command_ = true;
  ++stats_.frames_received;
  evaluate_watchdog(now_us);
  actuate();
}

bool Firmware::evaluate_watchdog(uint64_t now_us) {
  const bool quiet = !has_command_ || now_us - command_at_us_ >= kWatchdogUs;
  const bool changed = quiet != watchdog_active_;
  if (quiet && !watchdog_active_) ++stats_.timeouts;
  watchdog_active_ = quiet;
  return changed;
}

void Firmware::actuate() {
  for (uint8_t piston = 0; piston < 4; ++piston) {
    uint16_t pulse = 0;
    if (watchdog_active_) {
      pulse = stroke_to_pwm_us(kStrokeMm, board_);
    } else if ((command_.flags & kFlagHold) != 0) {
      // Stop where it is: the RC board holds the position it reads now; with no
      // potentiometer, stop the pulses (the board then stops the motor).
      if (!hold_latched_) std::memcpy(hold_mm_, position_mm_, sizeof hold_mm_);
      pulse = std::isnan(hold_mm_[piston]) ? 0 : stroke_to_pwm_us(hold_mm_[piston], board_);
    } else {
      pulse = stroke_to_pwm_us(command_.target_mm[piston], board_);
    }
    pwm_us_[piston] = pulse;
    hal_.pwm_write_us(piston, pulse);
  }
  hold_latched_ = !watchdog_active_ && (command_.flags & kFlagHold) != 0;
}

void Firmware::read_analog() {
  for (uint8_t piston = 0; piston < 4; ++piston) {
    const PotCalibration& calibration = board_.pot[piston];
    position_mm_[piston] =
        calibration.wired
            ? pot_counts_to_mm(hal_.adc_read(static_cast<AdcChannel>(piston)), calibration)
            : NAN;
  }
  battery_v_ = battery_counts_to_v(hal_.adc_read(AdcChannel::kBattery), board_);
  leak_ = hal_.leak_input() == board_.leak_active_high;
}

void Firmware::send(const uint8_t* data, size_t length) {
  if (hal_.serial_write_space() < length) {  // a frame goes whole or not at all
    stats_.tx_dropped_bytes += static_cast<uint32_t>(length);
    return;
  }
  const size_t written = hal_.serial_write(data, length);
  stats_.tx_dropped_bytes += static_cast<uint32_t>(length - written);
}

void Firmware::tick(uint64_t now_us) {
  evaluate_watchdog(now_us);
  imu_.tick();
  baro_.tick();
  read_analog();
  actuate();
  const bool hold = !watchdog_active_ && (command_.flags & kFlagHold) != 0;
  for (uint8_t piston = 0; piston < 4; ++piston) {
    const float target =
        watchdog_active_ ? kStrokeMm : (hold ? NAN : command_.target_mm[piston]);
    stall_.update(piston, target, position_mm_[piston]);
  }

  const ImuSample imu = imu_.sample();
  SensorSample& s = sample_;
  s.tick = static_cast<uint32_t>(ticks_sent_);
  s.time_boot_us = now_us;
  std::memcpy(s.quat_wxyz, imu.quat_wxyz, sizeof s.quat_wxyz);
  std::memcpy(s.rate_rad_s, imu.rate_rad_s, sizeof s.rate_rad_s);
  s.calib_sys = imu.calib_sys;
  s.calib_gyro = imu.calib_gyro;
  s.calib_accel = imu.calib_accel;
  s.calib_mag = imu.calib_mag;
  s.pressure_pa = baro_.pressure_pa();
  s.temperature_c = baro_.temperature_c();
  std::memcpy(s.piston_mm, position_mm_, sizeof s.piston_mm);
  s.battery_v = battery_v_;
  s.leak = leak_ ? 1 : 0;
  s.status = static_cast<uint16_t>((watchdog_active_ ? kStatusWatchdogSurfacing : 0) |
                                   (imu_.healthy() ? 0 : kStatusImuFault) |
                                   (baro_.healthy() ? 0 : kStatusBaroFault) |
                                   (stall_.stalled() ? kStatusPistonStall : 0));

  uint8_t out[2 * kMaxFrameBytes];
  size_t length = 0;
  if (s.tick % kHeartbeatEveryTicks == 0) length = sender_.heartbeat(s.status, out);
  length += sender_.sensors(s, out + length);
  send(out, length);
  ++stats_.frames_sent;
  ++ticks_sent_;
  any_sent_ = true;
}

}  // namespace rg
