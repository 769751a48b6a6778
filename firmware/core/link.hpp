// The MCU's end of the MCU link (docs/mcu-link.md): MAVLink 2 frames in and out.
//
// Framing, checksums and message layouts come from the C headers that
// scripts/gen_mcu_dialect.py --c-out generates from autopilot/protocol/dialect/reefglider_mcu.xml
// at build time; nothing here is a hand-written CRC or layout.
//
// The receiver accounts for bytes exactly as the daemon's and the emulator's codec
// (autopilot/protocol/mavlink_codec.py) does, so both ends' counters agree:
//  - a byte that cannot start a frame (neither 0xFD nor 0xFE) is garbage;
//  - a candidate frame that fails (bad checksum, unknown incompat flags, or a message id the
//    dialect lacks) counts one crc_error and costs its first byte only: parsing resumes at the
//    next byte, so a corrupted length byte cannot swallow the good frames behind it;
//  - a valid MAVLink 1 frame is garbage, all of it (the link is MAVLink 2 only);
//  - a valid MAVLink 2 frame is a frame; its sender's sequence number is tracked for gaps;
//  - a signed frame's signature is not checked (the link carries no key), as in the daemon.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rg {

inline constexpr uint8_t kAutopilotComponentId = 1;  // MAV_COMP_ID_AUTOPILOT1
inline constexpr uint8_t kMcuComponentId = 158;      // MAV_COMP_ID_PERIPHERAL
inline constexpr uint32_t kSensorsMsgId = 59000;
inline constexpr uint32_t kCommandMsgId = 59001;
inline constexpr size_t kMaxFrameBytes = 280;  // 10 header + 255 payload + 2 CRC + 13 signature

// The counters of docs/mcu-link.md "Link health", seen from the MCU.
struct LinkStats {
  uint32_t frames_received = 0;  // accepted commands
  uint32_t frames_sent = 0;      // sensor frames (heartbeats not counted)
  uint32_t crc_errors = 0;
  uint32_t garbage_bytes = 0;
  uint32_t sequence_gaps = 0;
  uint32_t frames_lost = 0;      // ticks missing between consecutive accepted commands
  uint32_t timeouts = 0;         // watchdog trips after a valid command
  uint32_t other_messages = 0;
  uint32_t frames_rejected = 0;  // valid command frames refused by the checks
  uint32_t tx_dropped_bytes = 0; // bytes the serial port would not take (not a LinkStats field
                                 // of the daemon: the MCU's own)
};

// A valid MAVLink 2 frame as the receiver hands it on.
struct Frame {
  uint32_t msgid;
  uint8_t sysid;
  uint8_t compid;
  uint8_t seq;
  uint8_t length;                // payload bytes on the wire (before zero-extension)
  uint16_t wire_length;          // the whole frame's bytes, signature included
  uint8_t payload[255];          // zero-extended to 255 bytes
};

// The MAVLink 2 stream parser with the accounting above. No heap; one frame of buffer.
class FrameReceiver {
 public:
  // Feed one received byte, then call next() until it returns false: each true is one valid
  // MAVLink 2 frame, in frame() until the following call (one byte can complete several, after
  // a failed candidate gave its bytes back). Counters go to stats.
  void push(uint8_t byte) { buffer_[length_++] = byte; }
  bool next(LinkStats& stats);
  const Frame& frame() const { return frame_; }
  size_t pending_bytes() const { return length_; }

 private:
  // Try to take one item (garbage run, failed candidate, or frame) off the buffer's front.
  enum class Step { kNeedMore, kConsumed, kFrame };
  Step step(LinkStats& stats);
  void drop_front(size_t count);
  bool track_sequence(uint8_t sysid, uint8_t compid, uint8_t seq);

  uint8_t buffer_[kMaxFrameBytes] = {};
  size_t length_ = 0;
  Frame frame_ = {};
  struct Sender {
    bool used;
    uint8_t sysid;
    uint8_t compid;
    uint8_t last_seq;
    uint32_t last_use;
  };
  static constexpr size_t kSenders = 8;  // more senders than this: the least recent is forgotten
  Sender senders_[kSenders] = {};
  uint32_t frames_seen_ = 0;
};

// The command as decoded from a REEFGLIDER_MCU_COMMAND frame.
struct WireCommand {
  uint8_t target_system;
  uint8_t target_component;
  uint32_t tick;
  float target_mm[4];
  uint8_t flags;
};

// Decode a frame known to be REEFGLIDER_MCU_COMMAND.
WireCommand decode_command(const Frame& frame);

// Everything one sensor frame carries (docs/mcu-link.md, REEFGLIDER_MCU_SENSORS).
struct SensorSample {
  uint32_t tick;
  uint64_t time_boot_us;
  float quat_wxyz[4];
  float rate_rad_s[3];
  uint8_t calib_sys, calib_gyro, calib_accel, calib_mag;
  float pressure_pa;
  float temperature_c;
  float piston_mm[4];
  float battery_v;
  uint8_t leak;
  uint16_t status;
};

// Builds the MCU's outgoing frames with its ids and one sequence counter.
class FrameSender {
 public:
  explicit FrameSender(uint8_t system_id, uint8_t first_sequence = 0)
      : system_id_(system_id), sequence_(first_sequence) {}
  // Each returns the frame's length in out (at least kMaxFrameBytes long).
  size_t sensors(const SensorSample& sample, uint8_t* out);
  size_t heartbeat(uint16_t status, uint8_t* out);
  // A command frame as the daemon sends it (for tests and the host tools).
  static size_t command(uint8_t system_id, uint8_t component_id, uint8_t sequence,
                        const WireCommand& command, uint8_t* out);

 private:
  uint8_t system_id_;
  uint8_t sequence_;
};

}  // namespace rg
