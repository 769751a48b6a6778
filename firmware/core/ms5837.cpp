#include "ms5837.hpp"

#include <cmath>

namespace rg {

namespace {

// floor(x / 2^n) for any sign (a right shift of a negative value is implementation-defined
// before C++20).
int64_t floor_shift(int64_t x, unsigned n) {
  const int64_t divisor = int64_t{1} << n;
  return x >= 0 ? x / divisor : -((-x + divisor - 1) / divisor);
}

}  // namespace

Ms5837Intermediate ms5837_first_order(const uint16_t c[7], uint32_t d1, uint32_t d2) {
  Ms5837Intermediate v{};
  v.dT = static_cast<int32_t>(static_cast<int64_t>(d2) - (static_cast<int64_t>(c[5]) << 8));
  v.temp = static_cast<int32_t>(2000 + floor_shift(static_cast<int64_t>(v.dT) * c[6], 23));
  v.off = (static_cast<int64_t>(c[2]) << 16) + floor_shift(static_cast<int64_t>(c[4]) * v.dT, 7);
  v.sens = (static_cast<int64_t>(c[1]) << 15) + floor_shift(static_cast<int64_t>(c[3]) * v.dT, 8);
  v.p = static_cast<int32_t>(
      floor_shift(floor_shift(static_cast<int64_t>(d1) * v.sens, 21) - v.off, 13));
  return v;
}

Ms5837Result ms5837_compensate(const uint16_t c[7], uint32_t d1, uint32_t d2) {
  const Ms5837Intermediate v = ms5837_first_order(c, d1, d2);
  const int64_t dT = v.dT;
  const int64_t below = v.temp - 2000;
  int64_t ti = 0;
  int64_t offi = 0;
  int64_t sensi = 0;
  if (v.temp < 2000) {  // low temperature
    ti = floor_shift(3 * dT * dT, 33);
    offi = floor_shift(3 * below * below, 1);
    sensi = floor_shift(5 * below * below, 3);
    if (v.temp < -1500) {  // very low temperature
      const int64_t very = v.temp + 1500;
      offi += 7 * very * very;
      sensi += 4 * very * very;
    }
  } else {  // high temperature
    ti = floor_shift(2 * dT * dT, 37);
    offi = floor_shift(below * below, 4);
  }
  const int64_t off2 = v.off - offi;
  const int64_t sens2 = v.sens - sensi;
  Ms5837Result r{};
  r.temp_centi_c = static_cast<int32_t>(v.temp - ti);
  r.pressure_deci_mbar = static_cast<int32_t>(
      floor_shift(floor_shift(static_cast<int64_t>(d1) * sens2, 21) - off2, 13));
  return r;
}

uint8_t ms5837_crc4(const uint16_t prom[7]) {
  const uint16_t words[8] = {static_cast<uint16_t>(prom[0] & 0x0FFF), prom[1], prom[2], prom[3],
                       prom[4], prom[5], prom[6], 0};
  uint16_t remainder = 0;
  for (unsigned count = 0; count < 16; ++count) {
    const uint16_t word = words[count >> 1];
    remainder ^= (count % 2 == 1) ? (word & 0x00FF) : (word >> 8);
    for (unsigned bit = 8; bit > 0; --bit) {
      remainder = (remainder & 0x8000) ? static_cast<uint16_t>((remainder << 1) ^ 0x3000)
                                       : static_cast<uint16_t>(remainder << 1);
    }
  }
  return static_cast<uint8_t>((remainder >> 12) & 0x0F);
}

void Ms5837::fail() {
  state_ = State::kDead;
  pending_ = Pending::kNone;
  have_d2_ = false;
  have_pressure_ = false;
  retry_in_ = kRetryTicks;
}

bool Ms5837::start(uint8_t command, Pending pending) {
  if (!hal_.i2c_write(address_, &command, 1)) return false;
  pending_ = pending;
  return true;
}

bool Ms5837::read_prom() {
  for (uint8_t word = 0; word < 7; ++word) {
    const uint8_t command = static_cast<uint8_t>(kCmdPromRead + 2 * word);
    uint8_t bytes[2] = {};
    if (!hal_.i2c_write_read(address_, &command, 1, bytes, 2)) return false;
    prom_[word] = static_cast<uint16_t>((bytes[0] << 8) | bytes[1]);
  }
  return ms5837_crc4(prom_) == (prom_[0] >> 12);
}

// One ADC result; false on a failed transaction or a 0 (no conversion had run: the sensor
// restarted under us).
bool Ms5837::read_adc(uint32_t& adc) {
  const uint8_t command = kCmdAdcRead;
  uint8_t bytes[3] = {};
  if (!hal_.i2c_write_read(address_, &command, 1, bytes, 3)) return false;
  adc = (static_cast<uint32_t>(bytes[0]) << 16) | (static_cast<uint32_t>(bytes[1]) << 8) |
        bytes[2];
  return adc != 0;
}

bool Ms5837::begin() {
  if (begin_steps()) return true;
  fail();
  return false;
}

bool Ms5837::begin_steps() {
  constexpr uint32_t kResetUs = 3000;       // 2.8 ms
  constexpr uint32_t kConversionUs = 5000;  // 4.54 ms at OSR 2048
  const uint8_t reset = kCmdReset;
  uint32_t d1 = 0;
  if (!hal_.i2c_write(address_, &reset, 1)) return false;
  hal_.delay_us(kResetUs);
  if (!read_prom() || !start(kCmdConvertD2, Pending::kD2)) return false;
  hal_.delay_us(kConversionUs);
  if (!read_adc(d2_) || !start(kCmdConvertD1, Pending::kD1)) return false;
  hal_.delay_us(kConversionUs);
  if (!read_adc(d1) || !start(kCmdConvertD1, Pending::kD1)) return false;
  have_d2_ = true;
  result_ = ms5837_compensate(prom_, d1, d2_);
  have_pressure_ = true;
  state_ = State::kRunning;
  return true;
}

void Ms5837::tick() {
  ++ticks_;
  switch (state_) {
    case State::kDead:
      if (--retry_in_ == 0) state_ = State::kReset;
      return;
    case State::kReset: {
      const uint8_t command = kCmdReset;
      if (hal_.i2c_write(address_, &command, 1)) {
        state_ = State::kProm;  // the reset takes 2.8 ms: the PROM is read next tick
      } else {
        fail();
      }
      return;
    }
    case State::kProm:
      if (!read_prom() || !start(kCmdConvertD2, Pending::kD2)) {
        fail();
        return;
      }
      state_ = State::kRunning;
      return;
    case State::kRunning:
      break;
  }
  uint32_t adc = 0;
  if (!read_adc(adc)) {
    fail();
    return;
  }
  if (pending_ == Pending::kD2) {
    d2_ = adc;
    have_d2_ = true;
  } else if (pending_ == Pending::kD1 && have_d2_) {
    result_ = ms5837_compensate(prom_, adc, d2_);
    have_pressure_ = true;
  }
  const bool temperature_due = !have_d2_ || ticks_ % kTemperatureEveryTicks == 0;
  if (!(temperature_due ? start(kCmdConvertD2, Pending::kD2) : start(kCmdConvertD1, Pending::kD1))) {
    fail();
  }
}

float Ms5837::pressure_pa() const {
  return healthy() ? static_cast<float>(result_.pressure_deci_mbar) * 10.0f : NAN;
}

float Ms5837::temperature_c() const {
  return healthy() ? static_cast<float>(result_.temp_centi_c) / 100.0f : NAN;
}

}  // namespace rg
