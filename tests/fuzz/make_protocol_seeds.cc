// Writes the protocol fuzz seeds that exercise the predicted model matrix (PROTOCOL.md §7.4 item
// 1) against the fixture's baselines (fuzz_protocol_fixture.h): compact frames of a travelling
// entity coded against one baseline, two consecutive ones, and two whose ages need RoundDiv, as
// frame bodies and as a sealed frame datagram. Run when the fixture or the format changes:
//   cmake --build build --target make_protocol_seeds
//   build/tests/fuzz/make_protocol_seeds tests/fuzz/corpus
// then list the seeds' stages in corpus/<target>.reach (the replay test checks them).
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "protocol/datagram.h"
#include "tests/fuzz/fuzz_protocol_fixture.h"

namespace {

using namespace posecast::protocol;

// A frame body at `tick` with one compact block of the fixture's entity against baselines at
// ticks a and b (0: none).
std::vector<uint8_t> Frame(fuzzing::Receiver& rx, uint32_t tick, uint32_t a_tick, uint32_t b_tick) {
  std::vector<glm::mat4> palette, scratch(rx.rig.num_joints());
  rx.rig.Palette(tick / 60.0, palette);
  PoseInput in;
  in.tick = tick;
  in.palette = palette;
  in.model = fuzzing::ModelAt(tick);
  const QuantizedPose* a = a_tick != 0 ? rx.history.Find(a_tick) : nullptr;
  const QuantizedPose* b = b_tick != 0 ? rx.history.Find(b_tick) : nullptr;
  QuantizedPose cur;
  cur.Resize(rx.rig.codec);
  if (QuantizePose(rx.rig.codec, in, a, scratch, cur) != WireError::kNone) return {};
  std::vector<uint8_t> body(4096);
  FrameBuilder frame(body, tick);
  size_t written = 0;
  if (WriteCompactBlock(rx.rig.codec, 1, cur, {a, b}, {}, frame.remaining(), written) !=
          WireError::kNone ||
      !frame.Commit(written)) {
    return {};
  }
  body.resize(frame.Finish());
  return body;
}

bool Save(const std::string& path, const std::vector<uint8_t>& bytes) {
  if (bytes.empty()) return false;
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  std::printf("%s: %zu bytes\n", path.c_str(), bytes.size());
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_protocol_seeds CORPUS_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  fuzzing::Receiver rx;
  const std::vector<uint8_t> c1 = Frame(rx, 1004, 1003, 0);
  const std::vector<uint8_t> c2 = Frame(rx, 1004, 1003, 1002);
  const std::vector<uint8_t> rounddiv = Frame(rx, 1006, 1003, 1001);  // age 3, gap 2
  std::vector<uint8_t> datagram(kDatagramHeaderBytes);
  datagram.insert(datagram.end(), c2.begin(), c2.end());
  const DatagramHeader header{DatagramType::kFrame, 41, 7, 0x5u};
  bool ok = SealDatagram(header, datagram);
  ok = Save(dir + "/fuzz_protocol_frames/frame_model_c1", c1) && ok;
  ok = Save(dir + "/fuzz_protocol_frames/frame_model_c2", c2) && ok;
  ok = Save(dir + "/fuzz_protocol_frames/frame_model_rounddiv", rounddiv) && ok;
  ok = Save(dir + "/fuzz_protocol_datagram/frame_model_c2", datagram) && ok;
  return ok ? 0 : 1;
}
