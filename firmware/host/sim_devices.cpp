#include "sim_devices.hpp"

#include <cmath>
#include <cstring>

#include "bno055.hpp"
#include "ms5837.hpp"

namespace rg::host {

namespace {

constexpr uint32_t kAdcMax = 0xFFFFFF;  // 24-bit

int16_t to_int16(float value) {
  const float r = std::round(value);
  return static_cast<int16_t>(r > 32767.0f ? 32767.0f : (r < -32768.0f ? -32768.0f : r));
}

void put_le16(uint8_t* at, int16_t value) {
  const auto bits = static_cast<uint16_t>(value);
  at[0] = static_cast<uint8_t>(bits & 0xFF);
  at[1] = static_cast<uint8_t>(bits >> 8);
}

// Smallest raw value in [0, kAdcMax] whose output(raw) >= goal (output increases with raw).
template <typename Output>
uint32_t bisect(Output output, int32_t goal) {
  uint32_t low = 1;
  uint32_t high = kAdcMax;
  while (low < high) {
    const uint32_t mid = low + (high - low) / 2;
    if (output(mid) >= goal) {
      high = mid;
    } else {
      low = mid + 1;
    }
  }
  return low;
}

}  // namespace

void example_prom(uint16_t prom[7]) {
  const uint16_t coefficients[7] = {0, 34982, 36352, 20328, 22354, 26646, 26146};
  std::memcpy(prom, coefficients, sizeof coefficients);
  prom[0] = static_cast<uint16_t>(ms5837_crc4(prom) << 12);
}

void ms5837_raw_for(const uint16_t prom[7], float pressure_pa, float temperature_c, uint32_t& d1,
                    uint32_t& d2) {
  const auto temp_goal = static_cast<int32_t>(std::lround(temperature_c * 100.0f));
  const auto pressure_goal = static_cast<int32_t>(std::lround(pressure_pa / 10.0f));
  // D1 does not change the temperature; a mid-range D1 stands in while D2 is found.
  d2 = bisect([&](uint32_t raw) { return ms5837_compensate(prom, 1u << 23, raw).temp_centi_c; },
              temp_goal);
  const uint32_t found_d2 = d2;
  d1 = bisect(
      [&](uint32_t raw) { return ms5837_compensate(prom, raw, found_d2).pressure_deci_mbar; },
      pressure_goal);
}

SimBoard::SimBoard(const BoardConfig& board) : board_(board) {
  example_prom(prom_);
  bno_regs_[Bno055::kRegChipId] = Bno055::kChipId;
}

void SimBoard::set_readings(const Readings& readings) {
  if (readings_.imu_dead && !readings.imu_dead) {  // plugged back in: a power-on reset
    std::memset(bno_regs_, 0, sizeof bno_regs_);
    bno_regs_[Bno055::kRegChipId] = Bno055::kChipId;
  }
  if (readings_.baro_dead && !readings.baro_dead) conversion_ = Conversion::kNone;
  readings_ = readings;
}

void SimBoard::fill_bno_outputs() {
  uint8_t* r = bno_regs_;
  const bool fusing = r[Bno055::kRegOprMode] == Bno055::kModeImu;
  std::memset(r + 0x08, 0, 0x39 - 0x08 + 1);  // every output register, CONFIGMODE's zeros
  if (!fusing) return;
  // The inverse of bno055_decode: NED-from-FRD to ENU-from-RFU is the same swap.
  const float* q = readings_.quat_wxyz;
  put_le16(r + 0x20, to_int16(q[0] * 16384.0f));
  put_le16(r + 0x22, to_int16(q[2] * 16384.0f));
  put_le16(r + 0x24, to_int16(q[1] * 16384.0f));
  put_le16(r + 0x26, to_int16(-q[3] * 16384.0f));
  const float lsb_per_rad_s = 180.0f * 16.0f / 3.14159265358979f;
  const float* w = readings_.rate_rad_s;
  put_le16(r + 0x14, to_int16(w[1] * lsb_per_rad_s));
  put_le16(r + 0x16, to_int16(w[0] * lsb_per_rad_s));
  put_le16(r + 0x18, to_int16(-w[2] * lsb_per_rad_s));
  const uint8_t* c = readings_.calib;
  r[0x35] = static_cast<uint8_t>((c[0] & 3) << 6 | (c[1] & 3) << 4 | (c[2] & 3) << 2 | (c[3] & 3));
  r[0x39] = 5;  // sensor fusion algorithm running
}

bool SimBoard::bno_write(const uint8_t* data, size_t length) {
  if (length < 1) return false;
  for (size_t i = 1; i < length; ++i) {
    const size_t reg = data[0] + i - 1;
    if (reg >= sizeof bno_regs_) return false;
    if (reg != Bno055::kRegChipId) bno_regs_[reg] = data[i];
  }
  return true;
}

bool SimBoard::bno_read(uint8_t reg, uint8_t* rx, size_t length) {
  if (reg + length > sizeof bno_regs_) return false;
  fill_bno_outputs();
  std::memcpy(rx, bno_regs_ + reg, length);
  return true;
}

bool SimBoard::baro_command(uint8_t command, uint8_t* rx, size_t rx_length) {
  if (command == Ms5837::kCmdReset) {
    conversion_ = Conversion::kNone;
    return rx_length == 0;
  }
  if (command >= Ms5837::kCmdPromRead && command <= Ms5837::kCmdPromRead + 12 &&
      command % 2 == 0) {
    if (rx_length != 2) return rx_length == 0;
    const uint16_t word = prom_[(command - Ms5837::kCmdPromRead) / 2];
    rx[0] = static_cast<uint8_t>(word >> 8);
    rx[1] = static_cast<uint8_t>(word & 0xFF);
    return true;
  }
  if ((command & 0xF0) == 0x40 || (command & 0xF0) == 0x50) {
    conversion_ = (command & 0xF0) == 0x40 ? Conversion::kD1 : Conversion::kD2;
    return rx_length == 0;
  }
  if (command == Ms5837::kCmdAdcRead && rx_length == 3) {
    uint32_t value = 0;
    if (conversion_ != Conversion::kNone) {
      uint32_t d1 = 0;
      uint32_t d2 = 0;
      ms5837_raw_for(prom_, readings_.pressure_pa, readings_.temperature_c, d1, d2);
      value = conversion_ == Conversion::kD1 ? d1 : d2;
    }
    conversion_ = Conversion::kNone;  // a second read gives 0, as the chip does
    rx[0] = static_cast<uint8_t>(value >> 16);
    rx[1] = static_cast<uint8_t>(value >> 8);
    rx[2] = static_cast<uint8_t>(value);
    return true;
  }
  return false;
}

bool SimBoard::i2c_write(uint8_t address, const uint8_t* data, size_t length) {
  if (address == board_.bno055_address && !readings_.imu_dead) return bno_write(data, length);
  if (address == board_.ms5837_address && !readings_.baro_dead && length == 1) {
    return baro_command(data[0], nullptr, 0);
  }
  return false;
}

bool SimBoard::i2c_write_read(uint8_t address, const uint8_t* tx, size_t tx_length, uint8_t* rx,
                              size_t rx_length) {
  if (tx_length != 1) return false;
  if (address == board_.bno055_address && !readings_.imu_dead) {
    return bno_read(tx[0], rx, rx_length);
  }
  if (address == board_.ms5837_address && !readings_.baro_dead) {
    return baro_command(tx[0], rx, rx_length);
  }
  return false;
}

uint16_t SimBoard::adc_read(AdcChannel channel) {
  const float full_scale = static_cast<float>((1u << board_.adc_bits) - 1u);
  float counts = 0.0f;
  if (channel == AdcChannel::kBattery) {
    counts = readings_.battery_v / board_.battery_divider_ratio / board_.adc_reference_v *
             full_scale;
  } else {
    const auto piston = static_cast<uint8_t>(channel);
    const PotCalibration& calibration = board_.pot[piston];
    const float mm = readings_.piston_mm[piston];
    if (std::isnan(mm)) return 0;
    counts = static_cast<float>(calibration.counts_at_0_mm) +
             mm / 100.0f *
                 (static_cast<float>(calibration.counts_at_100_mm) -
                  static_cast<float>(calibration.counts_at_0_mm));
  }
  const float clamped = counts < 0.0f ? 0.0f : (counts > full_scale ? full_scale : counts);
  return static_cast<uint16_t>(std::lround(clamped));
}

}  // namespace rg::host
