#include "check.hpp"
#include "ms5837.hpp"
#include "sim_devices.hpp"

namespace {

const uint16_t kExample[7] = {0, 34982, 36352, 20328, 22354, 26646, 26146};

}  // namespace

// The datasheet's worked example (MS5837-30BA REV C2, "PRESSURE AND TEMPERATURE CALCULATION").
TEST(ms5837_first_order_is_the_datasheet_example) {
  const rg::Ms5837Intermediate v = rg::ms5837_first_order(kExample, 4958179, 6815414);
  CHECK_EQ(v.dT, -5962);
  CHECK_EQ(v.temp, 1981);            // 19.81 degC
  CHECK_EQ(v.off, 2381323464LL);     // the table prints 2381326464 (a typo; see ms5837.hpp)
  CHECK_EQ(v.sens, 1145816755LL);
  CHECK_EQ(v.p, 39998);              // 3999.8 mbar
}

// Second order at 19.81 degC (below 20: the low-temperature branch): Ti = 3 dT^2 / 2^33 = 0,
// OFFi = 3 (TEMP - 2000)^2 / 2 = 541, SENSi = 5 (TEMP - 2000)^2 / 8 = 225, by hand.
TEST(ms5837_second_order_low_temperature_by_hand) {
  const rg::Ms5837Result r = rg::ms5837_compensate(kExample, 4958179, 6815414);
  CHECK_EQ(r.temp_centi_c, 1981);
  // P2 = ((D1 * (SENS - 225)) / 2^21 - (OFF - 541)) / 2^13, floor divisions.
  const long long sens2 = 1145816755LL - 225;
  const long long off2 = 2381323464LL - 541;
  const long long scaled = (4958179LL * sens2) >> 21;
  CHECK_EQ(r.pressure_deci_mbar, (scaled - off2) >> 13);
}

// Above 20 degC: Ti = 2 dT^2 / 2^37, OFFi = (TEMP - 2000)^2 / 16, SENSi = 0.
TEST(ms5837_second_order_high_temperature) {
  const uint32_t d2 = 7000000;  // dT = 178624, TEMP = 2000 + 556 = 2556
  const rg::Ms5837Intermediate v = rg::ms5837_first_order(kExample, 4958179, d2);
  CHECK_EQ(v.dT, 178624);
  const long long ti = (2LL * v.dT * v.dT) >> 37;
  const long long offi = (static_cast<long long>(v.temp - 2000) * (v.temp - 2000)) >> 4;
  const rg::Ms5837Result r = rg::ms5837_compensate(kExample, 4958179, d2);
  CHECK_EQ(r.temp_centi_c, v.temp - ti);
  const long long scaled = (4958179LL * v.sens) >> 21;
  CHECK_EQ(r.pressure_deci_mbar, (scaled - (v.off - offi)) >> 13);
}

// Below -15 degC the very-low-temperature terms add on.
TEST(ms5837_second_order_very_low_temperature) {
  const uint32_t d2 = 5600000;  // well below -15 degC
  const rg::Ms5837Intermediate v = rg::ms5837_first_order(kExample, 4958179, d2);
  CHECK(v.temp < -1500);
  const long long below = v.temp - 2000;
  const long long very = v.temp + 1500;
  const long long offi = ((3 * below * below) >> 1) + 7 * very * very;
  const long long sensi = ((5 * below * below) >> 3) + 4 * very * very;
  const rg::Ms5837Result r = rg::ms5837_compensate(kExample, 4958179, d2);
  const long long ti = (3LL * v.dT * v.dT) >> 33;
  CHECK_EQ(r.temp_centi_c, v.temp - ti);
  const long long scaled = (4958179LL * (v.sens - sensi)) >> 21;
  CHECK_EQ(r.pressure_deci_mbar, (scaled - (v.off - offi)) >> 13);
}

TEST(ms5837_prom_crc4_detects_a_flipped_bit) {
  uint16_t prom[7];
  rg::host::example_prom(prom);
  CHECK_EQ(rg::ms5837_crc4(prom), prom[0] >> 12);
  prom[3] ^= 0x0100;
  CHECK(rg::ms5837_crc4(prom) != (prom[0] >> 12));
}

// The host's chip model inverts the compensation: its D1/D2 give back the pressure asked for.
TEST(ms5837_raw_values_round_trip_through_the_compensation) {
  uint16_t prom[7];
  rg::host::example_prom(prom);
  const float cases[][2] = {{101325.0f, 20.0f}, {150000.0f, 12.5f}, {2900000.0f, 4.0f}};
  for (const auto& c : cases) {
    uint32_t d1 = 0;
    uint32_t d2 = 0;
    rg::host::ms5837_raw_for(prom, c[0], c[1], d1, d2);
    const rg::Ms5837Result r = rg::ms5837_compensate(prom, d1, d2);
    CHECK_NEAR(r.pressure_deci_mbar * 10.0, c[0], 5.0);
    CHECK_NEAR(r.temp_centi_c / 100.0, c[1], 0.005);
  }
}
