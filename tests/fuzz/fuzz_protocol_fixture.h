// Shared by the protocol fuzz targets and their seed generator (make_protocol_seeds.cc): a fixed
// rig (the synthetic test rig) and the baseline poses a receiver holds (ticks 1000..1003, with a
// travelling model matrix, ModelAt), so fuzzed compact blocks can reach every decoding path.
// What a receiver would show must be finite: a raw block that decodes, and a compact block that
// decodes and whose palette ReconstructPalette accepts (it refuses, by returning false, the
// non-finite matrices extreme in-range integers from a hostile sender can produce). Stages
// (fuzz_reach.h): "frame" (the frame body parsed), "raw_block", "compact_block", "palette", and
// "model_predicted_c1" / "model_predicted_c2" (a compact block with a predicted model, §7.4,
// decoded against one or two baselines).
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <span>
#include <vector>

#include "protocol/frame.h"
#include "protocol/palette_codec.h"
#include "tests/fuzz/fuzz_reach.h"
#include "tests/protocol/synthetic_rig.h"

namespace posecast::protocol::fuzzing {

inline constexpr uint32_t kFirstBaselineTick = 1000;
inline constexpr int kBaselines = 4;

// The entity's model matrix at a tick: walking and turning (root motion).
inline glm::mat4 ModelAt(uint32_t tick) {
  const float t = static_cast<float>(tick) / 60.0f;
  const glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(1.4f * t, 0.0f, -0.7f * t));
  return glm::rotate(m, 0.01f * static_cast<float>(tick), glm::vec3(0.0f, 1.0f, 0.0f));
}

struct Receiver {
  testing::SyntheticRig rig = testing::MakeSyntheticRig();
  PoseHistory history{rig.codec, 8};
  QuantizedPose staging;
  std::vector<glm::mat4> palette, scratch;
  std::vector<float> morphs;

  Receiver() {
    staging.Resize(rig.codec);
    palette.resize(rig.num_joints());
    scratch.resize(rig.num_joints());
    morphs.resize(rig.codec.num_morph_weights);
    QuantizedPose previous;
    previous.Resize(rig.codec);
    for (int i = 0; i < kBaselines; ++i) {
      const uint32_t tick = kFirstBaselineTick + static_cast<uint32_t>(i);
      std::vector<glm::mat4> p;
      rig.Palette(tick / 60.0, p);
      PoseInput in;
      in.tick = tick;
      in.palette = p;
      in.model = ModelAt(tick);
      QuantizedPose* slot = history.Insert(tick);
      QuantizePose(rig.codec, in, i > 0 ? &previous : nullptr, scratch, *slot);
      previous = *slot;
    }
  }

  static bool Finite(std::span<const float> values) {
    for (float v : values) {
      if (!std::isfinite(v)) return false;
    }
    return true;
  }
  static bool Finite(std::span<const glm::mat4> matrices) {
    for (const glm::mat4& m : matrices) {
      if (!Finite(std::span<const float>(&m[0][0], 16))) return false;
    }
    return true;
  }

  // A decoded block whose model field (its first bits, §7.4) is changed and predicted.
  static void MarkPredictedModel(const BlockHeader& h) {
    if (h.baseline_count == 0 || (h.piece && h.range.first != 0)) return;
    BitReader bits(h.payload);
    uint32_t changed = 0, predicted = 0;
    if (bits.Bits(changed, 1) && changed != 0 && bits.Bits(predicted, 1) && predicted != 0) {
      ::posecast::fuzzing::Reached(h.baseline_count == 1 ? "model_predicted_c1"
                                                         : "model_predicted_c2");
    }
  }

  // Decodes every block of a frame body; returns how many decoded.
  int DecodeFrame(std::span<const uint8_t> body) {
    FrameView view;
    if (ReadFrame(body, view) != WireError::kNone) return 0;
    ::posecast::fuzzing::Reached("frame");
    ByteReader r(view.blocks);
    int decoded = 0;
    for (int i = 0; i < view.block_count; ++i) {
      BlockHeader h;
      if (!ReadBlockHeader(r, h)) return decoded;  // ReadFrame checked them: cannot happen
      if (h.encoding == Encoding::kRaw) {
        glm::mat4 model(1.0f);  // a piece (range.first > 0) leaves it as it is
        if (DecodeRawBlock(rig.codec, h, palette, model, morphs) == WireError::kNone) {
          if (!Finite(palette) || !Finite(std::span<const glm::mat4>(&model, 1)) ||
              !Finite(morphs)) {
            __builtin_trap();
          }
          ::posecast::fuzzing::Reached("raw_block");
          ++decoded;
        }
        continue;
      }
      Baselines base;
      if (h.baseline_count >= 1) base.a = history.Find(view.tick - h.age_a);
      if (h.baseline_count >= 2) base.b = history.Find(view.tick - h.age_a - h.gap_b);
      if (DecodeCompactBlock(rig.codec, h, view.tick, base, staging) != WireError::kNone) {
        // A refused block may have been written in part: the receiver discards it.
        staging = QuantizedPose();
        staging.Resize(rig.codec);
        continue;
      }
      ++decoded;
      ::posecast::fuzzing::Reached("compact_block");
      MarkPredictedModel(h);
      if (ReconstructPalette(rig.codec, staging, palette, scratch)) {
        if (!Finite(palette) || !Finite(staging.morph_weights) || !Finite(staging.model)) {
          __builtin_trap();
        }
        ::posecast::fuzzing::Reached("palette");
      } else {
        // Refused: the receiver drops the pose, so nothing of it stays in what it shows.
        std::fill(palette.begin(), palette.end(), glm::mat4(1.0f));
      }
    }
    return decoded;
  }
};

}  // namespace posecast::protocol::fuzzing
