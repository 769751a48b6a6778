#!/usr/bin/env bash
# Cross-compile the portable core for the Teensy 4's Cortex-M7 and print its flash and RAM.
#
#   firmware/tools/cross_size.sh BUILD_DIR MAVLINK_DIR
#
# Compiles firmware/core/*.cpp with Debian's arm-none-eabi-g++ (the flags of the Teensy 4 core),
# links them with a do-nothing board (firmware/tools/size_probe.cpp) and newlib-nano so that
# only what the core uses is counted, checks that no heap function is linked in, and prints
# arm-none-eabi-size: text + data is flash, data + bss is RAM. Exits 0 with a clear SKIPPED line
# when the compiler is absent.
set -euo pipefail
build="$1"
mavlink="$2"
here="$(cd "$(dirname "$0")/.." && pwd)"
if ! command -v arm-none-eabi-g++ >/dev/null 2>&1; then
  echo "firmware: SKIPPED the Cortex-M7 cross-compile: arm-none-eabi-g++ not found" \
       "(Debian/Ubuntu: apt-get install gcc-arm-none-eabi; CI installs it)"
  exit 0
fi
mkdir -p "$build"
flags=(-std=c++17 -mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16 -Os
       -fno-exceptions -fno-rtti -ffunction-sections -fdata-sections
       -Wall -Wextra -Werror -Wshadow -Wdouble-promotion
       -I"$here/core" -isystem "$mavlink")
objects=()
for source in "$here"/core/*.cpp "$here/tools/size_probe.cpp"; do
  object="$build/$(basename "${source%.cpp}").o"
  arm-none-eabi-g++ "${flags[@]}" -c "$source" -o "$object"
  objects+=("$object")
done
arm-none-eabi-g++ -mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16 \
  --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections -o "$build/core.elf" "${objects[@]}"
# No heap: neither the allocator nor operator new/delete may be linked in.
heap="$(arm-none-eabi-nm "$build/core.elf" | grep -E ' (malloc|free|_sbrk|_Znwj|_Znaj|_ZdlPv|_ZdaPv)$' || true)"
if [ -n "$heap" ]; then
  echo "firmware: the core links the heap in:" >&2
  echo "$heap" >&2
  exit 1
fi
echo "firmware: no heap linked in (no malloc, free, _sbrk, operator new or delete)"
echo "firmware: Cortex-M7 core (arm-none-eabi-g++ $(arm-none-eabi-g++ -dumpversion), -Os):"
arm-none-eabi-size "$build/core.elf"
arm-none-eabi-size "$build/core.elf" | awk 'NR == 2 {
  printf "firmware: flash %d bytes (text + data), RAM %d bytes (data + bss) of the linked probe\n",
         $1 + $2, $2 + $3 }'
