<?xml version="1.0"?>
<!--
  ReefGlider MCU link dialect: the serial link between the Teensy 4 firmware (or the SITL MCU
  emulator) and the autopilot daemon. MAVLink 2 only. docs/mcu-link.md describes every field, the
  rates, the tick and watchdog rules and the ids.

  Regenerate the committed Python module (and, with a flag, the firmware's C headers) with
  scripts/gen_mcu_dialect.py; never edit the generated files by hand.

  Message ids: 59000 - 59099 are reserved for this dialect. MAVLink 2 ids are 24 bit. The ranges
  allocated in mavlink/mavlink's all.xml are common 0 - 10000 (plus its 12900s), ASLUAV 8000s,
  uAvionix 10001 - 10999, loweheiser 10150s, ardupilotmega 11000 - 11999, icarous 42000s,
  cubepilot/Herelink 50000s, csAirLink 52000s, storm32 60000 - 60049, AVSSUAS 60050 - 60099, and
  all.xml names 52100 as the next range it will hand out, counting upwards. 59000 lies in no
  allocated range, far above that frontier and below storm32, so neither common.xml nor
  ardupilotmega.xml (nor any dialect a ground station may load) uses it now or soon.
-->
<mavlink>
  <include>minimal.xml</include>
  <version>1</version>
  <enums>
    <enum name="REEFGLIDER_MCU_STATUS" bitmask="true">
      <description>Status bits the MCU reports in every REEFGLIDER_MCU_SENSORS frame.</description>
      <entry value="1" name="REEFGLIDER_MCU_STATUS_WATCHDOG_SURFACING">
        <description>No valid command for 500 ms: every piston is driven to full extension (100 mm) until a valid command arrives.</description>
      </entry>
      <entry value="2" name="REEFGLIDER_MCU_STATUS_IMU_FAULT">
        <description>The BNO055 does not answer; attitude and rate fields are not to be trusted.</description>
      </entry>
      <entry value="4" name="REEFGLIDER_MCU_STATUS_BARO_FAULT">
        <description>The Bar30 does not answer; pressure and temperature are not to be trusted.</description>
      </entry>
      <entry value="8" name="REEFGLIDER_MCU_STATUS_PISTON_STALL">
        <description>A piston did not move while commanded to (stall detector).</description>
      </entry>
    </enum>
    <enum name="REEFGLIDER_COMMAND_FLAGS" bitmask="true">
      <description>Flags the autopilot sends in every REEFGLIDER_MCU_COMMAND frame.</description>
      <entry value="1" name="REEFGLIDER_COMMAND_FLAGS_ARMED">
        <description>The autopilot is armed; the targets are live.</description>
      </entry>
      <entry value="2" name="REEFGLIDER_COMMAND_FLAGS_HOLD">
        <description>Stop the piston motors where they are and ignore the targets.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="59000" name="REEFGLIDER_MCU_SENSORS">
      <description>One sensor sample per 20 ms MCU tick (50 Hz), sent by the MCU (component MAV_COMP_ID_PERIPHERAL). The autopilot answers each with one REEFGLIDER_MCU_COMMAND carrying the same tick.</description>
      <field type="uint32_t" name="tick">MCU tick counter (50 Hz); increases by one per frame and restarts at 0 when the MCU boots.</field>
      <field type="uint64_t" name="time_boot_us" units="us">MCU time of the sample since MCU boot.</field>
      <field type="float[4]" name="q">BNO055 fused attitude, NED-from-FRD unit quaternion (w, x, y, z order; zero rotation is 1, 0, 0, 0).</field>
      <field type="float" name="rollspeed" units="rad/s">Body roll rate p (FRD).</field>
      <field type="float" name="pitchspeed" units="rad/s">Body pitch rate q (FRD).</field>
      <field type="float" name="yawspeed" units="rad/s">Body yaw rate r (FRD).</field>
      <field type="uint8_t" name="calib_sys">BNO055 CALIB_STAT system calibration, 0 (uncalibrated) to 3 (fully calibrated).</field>
      <field type="uint8_t" name="calib_gyro">BNO055 CALIB_STAT gyroscope calibration, 0 to 3.</field>
      <field type="uint8_t" name="calib_accel">BNO055 CALIB_STAT accelerometer calibration, 0 to 3.</field>
      <field type="uint8_t" name="calib_mag">BNO055 CALIB_STAT magnetometer calibration, 0 to 3.</field>
      <field type="float" name="pressure" units="Pa">Bar30 absolute pressure.</field>
      <field type="float" name="temperature" units="degC">Bar30 water temperature.</field>
      <field type="float[4]" name="piston" units="mm">Measured piston extensions FL, BL, BR, FR (0 = retracted, 100 = fully out); NaN where no potentiometer is wired.</field>
      <field type="float" name="voltage_battery" units="V">Battery voltage.</field>
      <field type="uint8_t" name="leak">1 when the leak sensor is wet, else 0.</field>
      <field type="uint16_t" name="status" enum="REEFGLIDER_MCU_STATUS" display="bitmask">MCU status bits.</field>
    </message>
    <message id="59001" name="REEFGLIDER_MCU_COMMAND">
      <description>The autopilot's answer to the REEFGLIDER_MCU_SENSORS frame of the same tick, sent by the autopilot (component MAV_COMP_ID_AUTOPILOT1) to the MCU.</description>
      <field type="uint8_t" name="target_system">System ID of the MCU.</field>
      <field type="uint8_t" name="target_component">Component ID of the MCU (MAV_COMP_ID_PERIPHERAL).</field>
      <field type="uint32_t" name="tick">Tick of the sensor frame this command answers.</field>
      <field type="float[4]" name="target" units="mm">Piston targets FL, BL, BR, FR, each within 0 to 100.</field>
      <field type="uint8_t" name="flags" enum="REEFGLIDER_COMMAND_FLAGS" display="bitmask">Command flags.</field>
    </message>
  </messages>
</mavlink>
