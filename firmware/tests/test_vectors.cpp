// The shared vectors (firmware/tests/vectors.txt, written by scripts/gen_link_vectors.py from the
// Python link): the firmware decodes and encodes the same bytes as the daemon and the emulator,
// and counts a stream's bytes exactly as the emulator does.
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "check.hpp"
#include "fake_board.hpp"
#include "reefglider_mcu/mavlink.h"

namespace {

struct Vector {
  std::string kind;
  std::string name;
  std::vector<uint8_t> bytes;
  std::map<std::string, std::string> fields;
};

std::vector<Vector> load() {
  std::vector<Vector> vectors;
  std::ifstream file(VECTORS_FILE);
  std::string line;
  while (std::getline(file, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    Vector v;
    std::string hex;
    words >> v.kind >> v.name >> hex;
    for (size_t i = 0; i + 1 < hex.size(); i += 2) {
      v.bytes.push_back(static_cast<uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
    }
    std::string pair;
    while (words >> pair) {
      const size_t eq = pair.find('=');
      v.fields[pair.substr(0, eq)] = pair.substr(eq + 1);
    }
    vectors.push_back(v);
  }
  return vectors;
}

std::vector<double> numbers(const std::string& text) {
  std::vector<double> out;
  std::istringstream parts(text);
  std::string part;
  while (std::getline(parts, part, ',')) out.push_back(std::strtod(part.c_str(), nullptr));
  return out;
}

long long integer(const Vector& v, const char* key) { return std::stoll(v.fields.at(key)); }

bool same_float(double expected, float got) {
  return std::isnan(expected) ? std::isnan(got) : static_cast<double>(got) == expected;
}

// Decode bytes holding exactly one valid frame.
bool decode_one(const std::vector<uint8_t>& bytes, rg::Frame& frame) {
  rg::FrameReceiver receiver;
  rg::LinkStats stats;
  int frames = 0;
  for (uint8_t b : bytes) {
    receiver.push(b);
    while (receiver.next(stats)) {
      frame = receiver.frame();
      ++frames;
    }
  }
  return frames == 1 && stats.garbage_bytes == 0 && stats.crc_errors == 0;
}

}  // namespace

TEST(vectors_file_has_every_kind) {
  int kinds[4] = {};
  for (const Vector& v : load()) {
    kinds[0] += v.kind == "sensors";
    kinds[1] += v.kind == "heartbeat";
    kinds[2] += v.kind == "command";
    kinds[3] += v.kind == "stream";
  }
  CHECK(kinds[0] >= 3);
  CHECK(kinds[1] >= 2);
  CHECK(kinds[2] >= 3);
  CHECK(kinds[3] >= 20);
}

TEST(vectors_sensor_frames_decode_and_encode_byte_for_byte) {
  for (const Vector& v : load()) {
    if (v.kind != "sensors") continue;
    rg::Frame frame{};
    CHECK(decode_one(v.bytes, frame));
    CHECK_EQ(frame.msgid, rg::kSensorsMsgId);
    CHECK_EQ(frame.seq, integer(v, "seq"));
    mavlink_message_t message{};
    message.len = frame.length;
    std::memcpy(_MAV_PAYLOAD_NON_CONST(&message), frame.payload, sizeof frame.payload);
    mavlink_reefglider_mcu_sensors_t d{};
    mavlink_msg_reefglider_mcu_sensors_decode(&message, &d);
    rg::SensorSample s{};
    s.tick = static_cast<uint32_t>(integer(v, "tick"));
    s.time_boot_us = static_cast<uint64_t>(integer(v, "time_boot_us"));
    CHECK_EQ(d.tick, s.tick);
    CHECK_EQ(d.time_boot_us, s.time_boot_us);
    const std::vector<double> q = numbers(v.fields.at("q"));
    const std::vector<double> rates = numbers(v.fields.at("rates"));
    const std::vector<double> calib = numbers(v.fields.at("calib"));
    const std::vector<double> piston = numbers(v.fields.at("piston"));
    for (int i = 0; i < 4; ++i) {
      CHECK(same_float(q[i], d.q[i]));
      CHECK(same_float(piston[i], d.piston[i]));
      s.quat_wxyz[i] = static_cast<float>(q[i]);
      s.piston_mm[i] = static_cast<float>(piston[i]);
    }
    for (int i = 0; i < 3; ++i) s.rate_rad_s[i] = static_cast<float>(rates[i]);
    CHECK(same_float(rates[0], d.rollspeed));
    CHECK(same_float(rates[2], d.yawspeed));
    s.calib_sys = static_cast<uint8_t>(calib[0]);
    s.calib_gyro = static_cast<uint8_t>(calib[1]);
    s.calib_accel = static_cast<uint8_t>(calib[2]);
    s.calib_mag = static_cast<uint8_t>(calib[3]);
    CHECK_EQ(d.calib_accel, s.calib_accel);
    s.pressure_pa = static_cast<float>(std::strtod(v.fields.at("pressure").c_str(), nullptr));
    s.temperature_c =
        static_cast<float>(std::strtod(v.fields.at("temperature").c_str(), nullptr));
    s.battery_v = static_cast<float>(std::strtod(v.fields.at("battery").c_str(), nullptr));
    CHECK(same_float(s.pressure_pa, d.pressure));
    CHECK(same_float(s.battery_v, d.voltage_battery));
    s.leak = static_cast<uint8_t>(integer(v, "leak"));
    s.status = static_cast<uint16_t>(integer(v, "status"));
    CHECK_EQ(d.status, s.status);
    rg::FrameSender sender(1, static_cast<uint8_t>(integer(v, "seq")));
    uint8_t out[rg::kMaxFrameBytes];
    const size_t length = sender.sensors(s, out);
    CHECK(std::vector<uint8_t>(out, out + length) == v.bytes);
  }
}

TEST(vectors_heartbeats_encode_byte_for_byte) {
  for (const Vector& v : load()) {
    if (v.kind != "heartbeat") continue;
    rg::FrameSender sender(1, static_cast<uint8_t>(integer(v, "seq")));
    uint8_t out[rg::kMaxFrameBytes];
    const size_t length = sender.heartbeat(static_cast<uint16_t>(integer(v, "status")), out);
    CHECK(std::vector<uint8_t>(out, out + length) == v.bytes);
  }
}

TEST(vectors_commands_decode_and_encode_byte_for_byte) {
  for (const Vector& v : load()) {
    if (v.kind != "command") continue;
    rg::Frame frame{};
    CHECK(decode_one(v.bytes, frame));
    const rg::WireCommand c = rg::decode_command(frame);
    CHECK_EQ(c.target_system, integer(v, "target_system"));
    CHECK_EQ(c.target_component, integer(v, "target_component"));
    CHECK_EQ(c.tick, integer(v, "tick"));
    CHECK_EQ(c.flags, integer(v, "flags"));
    const std::vector<double> target = numbers(v.fields.at("target"));
    for (int i = 0; i < 4; ++i) CHECK(same_float(target[i], c.target_mm[i]));
    uint8_t out[rg::kMaxFrameBytes];
    const size_t length = rg::FrameSender::command(
        1, rg::kAutopilotComponentId, static_cast<uint8_t>(integer(v, "seq")), c, out);
    CHECK(std::vector<uint8_t>(out, out + length) == v.bytes);
  }
}

// Each stream fed to a firmware that has sent ticks 0..9: the emulator's counters.
TEST(vectors_streams_are_counted_as_the_emulator_counts_them) {
  for (const Vector& v : load()) {
    if (v.kind != "stream") continue;
    rg::test::Rig rig;
    rig.ticks(0, 10);
    rig.board.feed(v.bytes);
    rig.at(190000);
    const rg::LinkStats& s = rig.firmware.stats();
    const long long got[7] = {s.frames_received, s.crc_errors,     s.garbage_bytes,
                              s.sequence_gaps,   s.frames_lost,    s.other_messages,
                              s.frames_rejected};
    const char* keys[7] = {"frames_received", "crc_errors",     "garbage_bytes",
                           "sequence_gaps",   "frames_lost",    "other_messages",
                           "frames_rejected"};
    for (int i = 0; i < 7; ++i) {
      if (got[i] != integer(v, keys[i])) {
        std::printf("    stream %s: %s %lld, the emulator's %lld\n", v.name.c_str(), keys[i],
                    got[i], integer(v, keys[i]));
        CHECK(got[i] == integer(v, keys[i]));
      }
    }
  }
}

// Every stream at once, fed a byte per main-loop pass and in one piece: the same counts, and
// every byte is in a frame, in the garbage count, or still pending.
TEST(vectors_byte_by_byte_equals_one_piece_and_every_byte_is_accounted_for) {
  std::vector<uint8_t> all;
  for (const Vector& v : load()) {
    if (v.kind == "stream") all.insert(all.end(), v.bytes.begin(), v.bytes.end());
  }
  rg::test::Rig whole;
  whole.ticks(0, 10);
  whole.board.feed(all);
  whole.at(190000);
  rg::test::Rig bytes;
  bytes.ticks(0, 10);
  for (uint8_t b : all) {
    bytes.board.feed({b});
    bytes.at(190000);
  }
  const rg::LinkStats& a = whole.firmware.stats();
  const rg::LinkStats& b = bytes.firmware.stats();
  CHECK_EQ(a.frames_received, b.frames_received);
  CHECK_EQ(a.frames_rejected, b.frames_rejected);
  CHECK_EQ(a.crc_errors, b.crc_errors);
  CHECK_EQ(a.garbage_bytes, b.garbage_bytes);
  CHECK_EQ(a.sequence_gaps, b.sequence_gaps);
  CHECK_EQ(a.other_messages, b.other_messages);

  rg::FrameReceiver receiver;
  rg::LinkStats stats;
  size_t in_frames = 0;
  for (uint8_t byte : all) {
    receiver.push(byte);
    while (receiver.next(stats)) in_frames += receiver.frame().wire_length;
  }
  CHECK_EQ(in_frames + stats.garbage_bytes + receiver.pending_bytes(), all.size());
}
