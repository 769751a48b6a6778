#include "link.hpp"

#include <algorithm>
#include <cstring>
#include <iterator>

#include "reefglider_mcu/mavlink.h"  // generated at build time from the dialect XML

namespace rg {

namespace {

constexpr uint8_t kStxV2 = MAVLINK_STX;           // 0xFD
constexpr uint8_t kStxV1 = MAVLINK_STX_MAVLINK1;  // 0xFE
constexpr size_t kHeaderV2 = MAVLINK_CORE_HEADER_LEN + 1;          // 10, with the marker
constexpr size_t kHeaderV1 = MAVLINK_CORE_HEADER_MAVLINK1_LEN + 1;  // 6
constexpr size_t kChecksum = MAVLINK_NUM_CHECKSUM_BYTES;             // 2
constexpr size_t kSignature = MAVLINK_SIGNATURE_BLOCK_LEN;           // 13

static_assert(kSensorsMsgId == MAVLINK_MSG_ID_REEFGLIDER_MCU_SENSORS, "dialect id");
static_assert(kCommandMsgId == MAVLINK_MSG_ID_REEFGLIDER_MCU_COMMAND, "dialect id");
static_assert(kAutopilotComponentId == MAV_COMP_ID_AUTOPILOT1, "dialect id");
static_assert(kMcuComponentId == MAV_COMP_ID_PERIPHERAL, "dialect id");
static_assert(kMaxFrameBytes == MAVLINK_MAX_PACKET_LEN, "frame size");

bool is_marker(uint8_t byte) { return byte == kStxV2 || byte == kStxV1; }

}  // namespace

bool FrameReceiver::next(LinkStats& stats) {
  for (;;) {
    const Step result = step(stats);
    if (result != Step::kConsumed) return result == Step::kFrame;
  }
}

void FrameReceiver::drop_front(size_t count) {
  std::memmove(buffer_, buffer_ + count, length_ - count);
  length_ -= count;
}

FrameReceiver::Step FrameReceiver::step(LinkStats& stats) {
  if (length_ == 0) return Step::kNeedMore;
  if (!is_marker(buffer_[0])) {
    size_t run = 1;
    while (run < length_ && !is_marker(buffer_[run])) ++run;
    stats.garbage_bytes += static_cast<uint32_t>(run);
    drop_front(run);
    return Step::kConsumed;
  }
  if (length_ < 3) return Step::kNeedMore;
  const bool v2 = buffer_[0] == kStxV2;
  const uint8_t incompat = v2 ? buffer_[2] : 0;
  const bool signed_frame = v2 && (incompat & MAVLINK_IFLAG_SIGNED) != 0;
  const size_t header = v2 ? kHeaderV2 : kHeaderV1;
  const size_t payload_length = buffer_[1];
  const size_t signature = signed_frame ? kSignature : 0;
  const size_t expected = header + payload_length + kChecksum + signature;
  if (length_ < expected) return Step::kNeedMore;

  const uint32_t msgid = v2 ? (static_cast<uint32_t>(buffer_[7]) |
                               (static_cast<uint32_t>(buffer_[8]) << 8) |
                               (static_cast<uint32_t>(buffer_[9]) << 16))
                            : buffer_[5];
  const mavlink_msg_entry_t* entry = mavlink_get_msg_entry(msgid);
  bool valid = entry != nullptr && (incompat & ~MAVLINK_IFLAG_SIGNED) == 0;
  if (valid) {
    uint16_t crc = crc_calculate(buffer_ + 1, static_cast<uint16_t>(header - 1 + payload_length));
    crc_accumulate(entry->crc_extra, &crc);
    const size_t at = header + payload_length;
    const uint16_t sent = static_cast<uint16_t>(buffer_[at] | (buffer_[at + 1] << 8));
    valid = crc == sent;
  }
  if (!valid) {
    stats.crc_errors += 1;
    stats.garbage_bytes += 1;
    drop_front(1);
    return Step::kConsumed;
  }
  if (!v2) {
    stats.garbage_bytes += static_cast<uint32_t>(expected);
    drop_front(expected);
    return Step::kConsumed;
  }
  frame_.msgid = msgid;
  frame_.seq = buffer_[4];
  frame_.sysid = buffer_[5];
  frame_.compid = buffer_[6];
  frame_.length = static_cast<uint8_t>(payload_length);
  frame_.wire_length = static_cast<uint16_t>(expected);
  std::memset(frame_.payload, 0, sizeof frame_.payload);
  std::memcpy(frame_.payload, buffer_ + header, payload_length);
  if (track_sequence(frame_.sysid, frame_.compid, frame_.seq)) stats.sequence_gaps += 1;
  drop_front(expected);
  return Step::kFrame;
}

bool FrameReceiver::track_sequence(uint8_t sysid, uint8_t compid, uint8_t seq) {
  ++frames_seen_;
  Sender* const known =
      std::find_if(std::begin(senders_), std::end(senders_), [&](const Sender& sender) {
        return sender.used && sender.sysid == sysid && sender.compid == compid;
      });
  if (known != std::end(senders_)) {
    const bool gap = seq != static_cast<uint8_t>(known->last_seq + 1);
    known->last_seq = seq;
    known->last_use = frames_seen_;
    return gap;
  }
  Sender* slot = &senders_[0];  // a new sender: a free slot, or the least recently heard
  for (Sender& sender : senders_) {
    if (!sender.used) {
      slot = &sender;
      break;
    }
    if (sender.last_use < slot->last_use) slot = &sender;
  }
  *slot = Sender{true, sysid, compid, seq, frames_seen_};
  return false;
}

WireCommand decode_command(const Frame& frame) {
  mavlink_message_t message{};
  message.msgid = frame.msgid;
  message.len = frame.length;
  std::memcpy(_MAV_PAYLOAD_NON_CONST(&message), frame.payload, sizeof frame.payload);
  mavlink_reefglider_mcu_command_t decoded{};
  mavlink_msg_reefglider_mcu_command_decode(&message, &decoded);
  WireCommand command{};
  command.target_system = decoded.target_system;
  command.target_component = decoded.target_component;
  command.tick = decoded.tick;
  std::memcpy(command.target_mm, decoded.target, sizeof command.target_mm);
  command.flags = decoded.flags;
  return command;
}

size_t FrameSender::sensors(const SensorSample& s, uint8_t* out) {
  mavlink_status_t status{};
  status.current_tx_seq = sequence_++;
  mavlink_message_t message{};
  mavlink_msg_reefglider_mcu_sensors_pack_status(
      system_id_, kMcuComponentId, &status, &message, s.tick, s.time_boot_us, s.quat_wxyz,
      s.rate_rad_s[0], s.rate_rad_s[1], s.rate_rad_s[2], s.calib_sys, s.calib_gyro, s.calib_accel,
      s.calib_mag, s.pressure_pa, s.temperature_c, s.piston_mm, s.battery_v, s.leak, s.status);
  return mavlink_msg_to_send_buffer(out, &message);
}

size_t FrameSender::heartbeat(uint16_t status_bits, uint8_t* out) {
  mavlink_status_t status{};
  status.current_tx_seq = sequence_++;
  mavlink_message_t message{};
  const uint8_t state = status_bits != 0 ? MAV_STATE_CRITICAL : MAV_STATE_ACTIVE;
  mavlink_msg_heartbeat_pack_status(system_id_, kMcuComponentId, &status, &message,
                                    MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0,
                                    state);
  return mavlink_msg_to_send_buffer(out, &message);
}

size_t FrameSender::command(uint8_t system_id, uint8_t component_id, uint8_t sequence,
                            const WireCommand& c, uint8_t* out) {
  mavlink_status_t status{};
  status.current_tx_seq = sequence;
  mavlink_message_t message{};
  mavlink_msg_reefglider_mcu_command_pack_status(system_id, component_id, &status, &message,
                                                 c.target_system, c.target_component, c.tick,
                                                 c.target_mm, c.flags);
  return mavlink_msg_to_send_buffer(out, &message);
}

}  // namespace rg
