# The firmware's host build: the portable core, the host firmware process for SITL, and the unit
# tests (firmware/README.md). The MAVLink C headers are generated here, into the build directory,
# from autopilot/protocol/dialect/reefglider_mcu.xml by scripts/gen_mcu_dialect.py, so the XML
# stays the single source of the daemon's module and the firmware's headers.
cmake_minimum_required(VERSION 3.16)
project(reefglider_firmware CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

find_package(Python3 REQUIRED COMPONENTS Interpreter)
get_filename_component(REPO_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
set(DIALECT_XML "${REPO_ROOT}/autopilot/protocol/dialect/reefglider_mcu.xml")
set(GENERATOR "${REPO_ROOT}/scripts/gen_mcu_dialect.py")
set(MAVLINK_DIR "${CMAKE_CURRENT_BINARY_DIR}/generated/mavlink")
set(MAVLINK_STAMP "${MAVLINK_DIR}/reefglider_mcu/mavlink.h")

# --check: the build also fails when the committed Python module is stale against the XML.
add_custom_command(
  OUTPUT "${MAVLINK_STAMP}"
  COMMAND "${CMAKE_COMMAND}" -E rm -rf "${MAVLINK_DIR}"
  COMMAND "${Python3_EXECUTABLE}" "${GENERATOR}" --check --c-out "${MAVLINK_DIR}" > generate.log
  DEPENDS "${DIALECT_XML}" "${GENERATOR}"
  WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}"
  COMMENT "Generating the MAVLink C headers from reefglider_mcu.xml"
  VERBATIM)
add_custom_target(mavlink_headers DEPENDS "${MAVLINK_STAMP}")

set(WARNINGS -Wall -Wextra -Werror -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
             -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
set(EMBEDDED -fno-exceptions -fno-rtti)

add_library(rg_core STATIC
  core/bno055.cpp core/firmware.cpp core/link.cpp core/ms5837.cpp core/pistons.cpp)
add_dependencies(rg_core mavlink_headers)
target_include_directories(rg_core PUBLIC core)
target_include_directories(rg_core SYSTEM PRIVATE "${MAVLINK_DIR}")
target_compile_options(rg_core PRIVATE ${WARNINGS} ${EMBEDDED})

add_library(rg_sim STATIC host/sim_devices.cpp)
target_link_libraries(rg_sim PUBLIC rg_core)
target_include_directories(rg_sim PUBLIC host)
target_compile_options(rg_sim PRIVATE ${WARNINGS} ${EMBEDDED})

add_executable(reefglider-mcu-host host/host_main.cpp)
target_link_libraries(reefglider-mcu-host PRIVATE rg_sim)
target_compile_options(reefglider-mcu-host PRIVATE ${WARNINGS} ${EMBEDDED})

file(GLOB TEST_SOURCES CONFIGURE_DEPENDS tests/*.cpp)
add_executable(firmware_tests ${TEST_SOURCES})
target_link_libraries(firmware_tests PRIVATE rg_sim)
target_include_directories(firmware_tests SYSTEM PRIVATE "${MAVLINK_DIR}")
target_compile_options(firmware_tests PRIVATE ${WARNINGS} ${EMBEDDED})
target_compile_definitions(firmware_tests PRIVATE
  REPO_ROOT="${REPO_ROOT}" VECTORS_FILE="${CMAKE_CURRENT_SOURCE_DIR}/tests/vectors.txt")

enable_testing()
add_test(NAME firmware_tests COMMAND firmware_tests)
