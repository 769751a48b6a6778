#include "fake_board.hpp"

#include "link.hpp"

namespace rg::test {

std::vector<uint8_t> command_frame(uint32_t tick, float fl, float bl, float br, float fr,
                                   uint8_t flags, uint8_t sequence) {
  WireCommand command{1, kMcuComponentId, tick, {fl, bl, br, fr}, flags};
  uint8_t out[kMaxFrameBytes];
  const size_t length = FrameSender::command(1, kAutopilotComponentId, sequence, command, out);
  return std::vector<uint8_t>(out, out + length);
}

}  // namespace rg::test
