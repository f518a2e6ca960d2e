// libFuzzer harness: the capture nodes' messages (nodes/node_protocol.cc, docs/nodes.md), every
// decoder on every input; a message that decodes must encode back to the same bytes' length and
// decode again to the same fields.

#include <cstdint>
#include <cstdlib>
#include <string>

#include "nodes/node_protocol.h"

namespace {

template <typename Message, typename Decode, typename Encode>
void RoundTrip(const uint8_t* data, size_t size, Decode decode, Encode encode) {
  Message m;
  std::string error;
  if (!decode(data, size, &m, &error)) {
    if (error.empty()) std::abort();  // a refusal always says why
    return;
  }
  const std::vector<uint8_t> again = encode(m);
  Message m2;
  if (!decode(again.data(), again.size(), &m2, &error)) std::abort();
  if (encode(m2) != again) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace glint::nodes;
  PeekMessageType(data, size);
  RoundTrip<HelloMessage>(data, size, DecodeHello, EncodeHello);
  RoundTrip<PongMessage>(data, size, DecodePong, EncodePong);
  RoundTrip<FrameMessage>(data, size, DecodeFrame, EncodeFrame);
  RoundTrip<NodeCameraStatus>(data, size, DecodeStatus, EncodeStatus);
  RoundTrip<PictureMessage>(data, size, DecodePicture, EncodePicture);
  RoundTrip<ControlMessage>(data, size, DecodeControl, EncodeControl);
  RoundTrip<ReplyMessage>(data, size, DecodeReply, EncodeReply);
  return 0;
}
