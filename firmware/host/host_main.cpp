// reefglider-mcu-host: the firmware core as a Linux process, for SITL (`reefglider-sitl --mcu
// firmware` starts it; firmware/README.md).
//
//   reefglider-mcu-host --serial /dev/pts/N --plant-fd FD [--sysid N] [--pwm-min US] [--pwm-max US]
//
// The link is a real serial device (a pty the SITL runner opens, raw mode). The hardware is the
// SITL plant on the SOCK_SEQPACKET socket FD (plant_protocol.hpp): each TickRequest sets the
// firmware's clock and readings and runs the main loop, so the plant's clock drives the ticks in
// lockstep. The process exits 0 when the plant closes the socket, 2 on bad arguments.
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware.hpp"
#include "plant_protocol.hpp"
#include "sim_devices.hpp"

namespace rg::host {
namespace {

class HostBoard final : public SimBoard {
 public:
  HostBoard(const BoardConfig& board, int serial_fd) : SimBoard(board), fd_(serial_fd) {}

  size_t serial_read(uint8_t* buffer, size_t capacity) override {
    const ssize_t count = ::read(fd_, buffer, capacity);
    return count > 0 ? static_cast<size_t>(count) : 0;
  }
  size_t serial_write_space() override { return 4096; }
  size_t serial_write(const uint8_t* data, size_t length) override {
    const ssize_t count = ::write(fd_, data, length);
    const size_t written = count > 0 ? static_cast<size_t>(count) : 0;
    bytes_written_ += written;
    return written;
  }
  size_t take_bytes_written() {
    const size_t count = bytes_written_;
    bytes_written_ = 0;
    return count;
  }

 private:
  int fd_;
  size_t bytes_written_ = 0;
};

int open_serial(const char* path) {
  const int fd = ::open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) return -1;
  termios settings{};
  if (::tcgetattr(fd, &settings) == 0) {
    ::cfmakeraw(&settings);
    ::tcsetattr(fd, TCSANOW, &settings);
  }
  return fd;
}

Readings readings_from(const TickRequest& request) {
  Readings r;
  r.imu_dead = (request.faults & kImuDead) != 0;
  r.baro_dead = (request.faults & kBaroDead) != 0;
  r.leak = (request.faults & kLeakWet) != 0;
  std::memcpy(r.quat_wxyz, request.quat_wxyz, sizeof r.quat_wxyz);
  std::memcpy(r.rate_rad_s, request.rate_rad_s, sizeof r.rate_rad_s);
  std::memcpy(r.calib, request.calib, sizeof r.calib);
  r.pressure_pa = request.pressure_pa;
  r.temperature_c = request.temperature_c;
  std::memcpy(r.piston_mm, request.piston_mm, sizeof r.piston_mm);
  r.battery_v = request.battery_v;
  return r;
}

Report report_of(const Firmware& firmware, uint32_t kind, size_t bytes_written) {
  Report report{};
  report.kind = kind;
  report.flags = (firmware.watchdog_active() ? 1u : 0u) | (firmware.has_command() ? 2u : 0u);
  report.status = firmware.last_sample().status;
  report.bytes_written = static_cast<uint32_t>(bytes_written);
  report.command_tick = firmware.command_tick();
  report.ticks_sent = firmware.ticks_sent();
  for (uint8_t piston = 0; piston < 4; ++piston) {
    report.pwm_us[piston] = firmware.pwm_us(piston);
    report.command_target_mm[piston] = firmware.command().target_mm[piston];
  }
  report.command_flags = firmware.command().flags;
  const LinkStats& s = firmware.stats();
  const uint32_t stats[10] = {s.frames_received, s.frames_sent,   s.crc_errors,
                              s.garbage_bytes,   s.sequence_gaps, s.frames_lost,
                              s.timeouts,        s.other_messages, s.frames_rejected,
                              s.tx_dropped_bytes};
  std::memcpy(report.stats, stats, sizeof stats);
  report.late_ticks = firmware.late_ticks();
  report.refusal = static_cast<uint32_t>(firmware.last_refusal());
  return report;
}

bool send_report(int fd, const Report& report) {
  return ::send(fd, &report, sizeof report, MSG_NOSIGNAL) == static_cast<ssize_t>(sizeof report);
}

bool parse_uint(const char* text, unsigned long low, unsigned long high, unsigned long& out) {
  char* end = nullptr;
  errno = 0;
  out = std::strtoul(text, &end, 10);
  return errno == 0 && end != text && *end == '\0' && out >= low && out <= high;
}

int usage(const char* problem) {
  std::fprintf(stderr,
               "reefglider-mcu-host: %s\nusage: reefglider-mcu-host --serial PATH --plant-fd FD "
               "[--sysid N] [--pwm-min US] [--pwm-max US]\n",
               problem);
  return 2;
}

int run(int argc, char** argv) {
  BoardConfig board = kDefaultBoard;
  const char* serial_path = nullptr;
  int plant_fd = -1;
  for (int i = 1; i < argc; ++i) {
    const char* option = argv[i];
    if (i + 1 >= argc) return usage("every option takes a value");
    const char* value = argv[++i];
    unsigned long number = 0;
    if (std::strcmp(option, "--serial") == 0) {
      serial_path = value;
    } else if (std::strcmp(option, "--plant-fd") == 0 && parse_uint(value, 0, 65535, number)) {
      plant_fd = static_cast<int>(number);
    } else if (std::strcmp(option, "--sysid") == 0 && parse_uint(value, 1, 255, number)) {
      board.system_id = static_cast<uint8_t>(number);
    } else if (std::strcmp(option, "--pwm-min") == 0 && parse_uint(value, 0, 65535, number)) {
      board.pwm_min_us = static_cast<uint16_t>(number);
    } else if (std::strcmp(option, "--pwm-max") == 0 && parse_uint(value, 1, 65535, number)) {
      board.pwm_max_us = static_cast<uint16_t>(number);
    } else {
      return usage("unknown option or bad value");
    }
  }
  if (serial_path == nullptr || plant_fd < 0) return usage("--serial and --plant-fd are needed");
  if (board.pwm_min_us >= board.pwm_max_us) return usage("--pwm-min must be below --pwm-max");
  const int serial_fd = open_serial(serial_path);
  if (serial_fd < 0) {
    std::fprintf(stderr, "reefglider-mcu-host: cannot open %s: %s\n", serial_path,
                 std::strerror(errno));
    return 1;
  }

  HostBoard hal(board, serial_fd);
  Firmware firmware(hal, board);
  bool started = false;
  bool hung_up = false;  // nobody holds the pty's other end: poll it again at the next tick
  uint32_t last_changes = 0;
  for (;;) {
    pollfd fds[2] = {{plant_fd, POLLIN, 0}, {serial_fd, POLLIN, 0}};
    if (::poll(fds, started && !hung_up ? 2 : 1, -1) < 0) {
      if (errno == EINTR) continue;
      return 1;
    }
    if (fds[0].revents != 0) {
      TickRequest request{};
      const ssize_t got = ::recv(plant_fd, &request, sizeof request, 0);
      if (got <= 0) return 0;  // the plant has gone: so has the hardware
      if (got != static_cast<ssize_t>(sizeof request) || request.kind != 1) continue;
      hung_up = false;
      hal.set_time_us(request.time_us);
      hal.set_readings(readings_from(request));
      if (!started) {
        firmware.begin();
        started = true;
      }
      firmware.poll();
      if (!send_report(plant_fd, report_of(firmware, 1, hal.take_bytes_written()))) return 0;
    } else if (started && !hung_up && fds[1].revents != 0) {
      firmware.poll();
      const LinkStats& s = firmware.stats();
      const uint32_t changes = s.frames_received + s.frames_rejected + s.crc_errors +
                               s.garbage_bytes + s.other_messages;
      if (changes != last_changes) {
        last_changes = changes;
        if (!send_report(plant_fd, report_of(firmware, 2, 0))) return 0;
      }
      if ((fds[1].revents & (POLLHUP | POLLERR)) != 0 && (fds[1].revents & POLLIN) == 0) {
        hung_up = true;  // rather than spin on the hang-up
      }
    }
  }
}

}  // namespace
}  // namespace rg::host

int main(int argc, char** argv) { return rg::host::run(argc, argv); }
