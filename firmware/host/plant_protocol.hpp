// The host firmware's "hardware bus" to the SITL plant: fixed-size little-endian records on a
// SOCK_SEQPACKET socket (one record per packet). sitl/firmware_mcu.py has the same layouts as
// struct formats; tests/sitl_runner/test_firmware_mcu.py checks the sizes agree.
//
// plant -> firmware: TickRequest. The plant's clock is the firmware's: the firmware sets its time
//   to time_us, takes the readings, and runs its main loop, which runs the tick that is due.
// firmware -> plant: Report, kind 1 after each tick (bytes_written: the serial bytes the tick
//   wrote, which the plant then reads from the pty), kind 2 after received serial bytes changed
//   something (a command accepted or refused, a counter).
#pragma once

#include <cstdint>

namespace rg::host {

enum FaultBits : uint8_t { kImuDead = 1, kBaroDead = 2, kLeakWet = 4 };

#pragma pack(push, 1)
struct TickRequest {          // struct "<BBxxIQ4f3f4B2f4ff"
  uint8_t kind;               // 1
  uint8_t faults;             // FaultBits
  uint8_t pad[2];
  uint32_t reserved;
  uint64_t time_us;
  float quat_wxyz[4];
  float rate_rad_s[3];
  uint8_t calib[4];
  float pressure_pa;
  float temperature_c;
  float piston_mm[4];
  float battery_v;
};

struct Report {               // struct "<4I2Q4I4fI10I2I"
  uint32_t kind;              // 1 tick done, 2 serial input handled
  uint32_t flags;             // bit 0 watchdog active, bit 1 a command is in force
  uint32_t status;            // status bits of the latest frame
  uint32_t bytes_written;     // kind 1: serial bytes this tick wrote
  uint64_t command_tick;      // the command in force's tick
  uint64_t ticks_sent;
  uint32_t pwm_us[4];
  float command_target_mm[4];
  uint32_t command_flags;
  uint32_t stats[10];         // LinkStats in declaration order
  uint32_t late_ticks;
  uint32_t refusal;           // the latest refusal (Refusal)
};
#pragma pack(pop)

static_assert(sizeof(TickRequest) == 76, "TickRequest layout");
static_assert(sizeof(Report) == 116, "Report layout");

}  // namespace rg::host
