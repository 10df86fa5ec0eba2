#include "anim/clip.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "tests/anim/runtime_test_rigs.h"

namespace posecast::anim {
namespace {

using testing::AddTrack;
using testing::AppendQuat;

// A valid 4-slot skeleton with 2 morph targets on slot 0, and a clip with one track of each
// kind: 0 translation LINEAR, 1 rotation STEP, 2 scale CUBICSPLINE, 3 weights LINEAR.
struct Fixture {
  Skeleton skeleton = testing::MakeChain(4);
  Clip clip;
  Fixture() {
    skeleton.mesh_slot = 0;
    skeleton.rest_morph_weights = {0.0f, 0.0f};
    clip.name = "fixture";
    AddTrack(clip, 1, TrackPath::kTranslation, Interpolation::kLinear, {0.0f, 0.5f, 1.0f},
             {0, 0, 0, 1, 1, 1, 2, 2, 2});
    std::vector<float> rotations;
    AppendQuat(rotations, glm::quat(1, 0, 0, 0));
    AppendQuat(rotations, testing::AxisAngle(1.0f, {0, 0, 1}));
    AddTrack(clip, 2, TrackPath::kRotation, Interpolation::kStep, {0.25f, 0.75f}, rotations);
    AddTrack(clip, 3, TrackPath::kScale, Interpolation::kCubicSpline, {0.0f, 2.0f},
             {0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 2, 2, 2, 0, 0, 0});
    AddTrack(clip, 0, TrackPath::kWeights, Interpolation::kLinear, {0.0f, 1.0f}, {0, 0, 1, 1});
  }
};

void ExpectRejected(const std::function<void(Fixture&)>& breakage, const std::string& needle) {
  Fixture f;
  ASSERT_EQ(f.clip.Validate(f.skeleton), "");
  breakage(f);
  const std::string error = f.clip.Validate(f.skeleton);
  EXPECT_NE(error.find(needle), std::string::npos) << "error was: '" << error << "'";
}

TEST(ClipValidate, AcceptsHandBuiltClips) {
  Fixture f;
  EXPECT_EQ(f.clip.Validate(f.skeleton), "");
  EXPECT_FLOAT_EQ(f.clip.duration(), 2.0f);
  const Skeleton rig = testing::MakeBranchingRig(19);
  EXPECT_EQ(testing::MakeWaveClip(rig, 10, 1.0f, 0.0f).Validate(rig), "");
  EXPECT_EQ(Clip{}.Validate(rig), "");
}

TEST(ClipValidate, RejectsEachBrokenRule) {
  ExpectRejected([](Fixture& f) { f.clip.end_time = NAN; }, "finite, ordered range");
  ExpectRejected([](Fixture& f) { f.clip.start_time = 3.0f; }, "finite, ordered range");
  ExpectRejected([](Fixture& f) { f.clip.tracks[0].slot = 4; }, "tracks[0]: slot 4");
  ExpectRejected([](Fixture& f) { f.clip.tracks[0].slot = -1; }, "tracks[0]: slot -1");
  ExpectRejected([](Fixture& f) { f.clip.tracks[0].width = 4; }, "translation width");
  ExpectRejected([](Fixture& f) { f.clip.tracks[1].width = 3; }, "rotation width");
  ExpectRejected([](Fixture& f) { f.clip.tracks[3].width = 1; }, "morph targets");
  ExpectRejected([](Fixture& f) { f.clip.tracks[3].width = 0; }, "at least 1");
  ExpectRejected([](Fixture& f) { f.clip.tracks[0].path = static_cast<TrackPath>(9); },
                 "unknown path");
  ExpectRejected([](Fixture& f) { f.clip.tracks[0].interpolation = static_cast<Interpolation>(7); },
                 "unknown interpolation");
  ExpectRejected(
      [](Fixture& f) {
        f.clip.tracks[0].slot = 3;
        f.clip.tracks[0].path = TrackPath::kScale;
      },
      "second scale track");
  ExpectRejected([](Fixture& f) { f.clip.tracks[1].num_keys = 0; }, "has no keys");
  ExpectRejected([](Fixture& f) { f.clip.tracks[3].first_key = 9; }, "run past");
  ExpectRejected([](Fixture& f) { f.clip.tracks[3].num_keys = 0xffffffffu; }, "run past");
  ExpectRejected([](Fixture& f) { f.clip.values.pop_back(); }, "needs 4 values");
  ExpectRejected([](Fixture& f) { f.clip.tracks[2].first_value = 0xfffffff0u; }, "values from");
  ExpectRejected([](Fixture& f) { f.clip.times[1] = NAN; }, "key 1 time is not finite");
  ExpectRejected([](Fixture& f) { f.clip.times[2] = 0.5f; }, "not after the previous key");
  ExpectRejected([](Fixture& f) { f.clip.times[0] = -1.0f; }, "outside the clip");
  ExpectRejected([](Fixture& f) { f.clip.values[4] = INFINITY; }, "value 4 is not finite");
  ExpectRejected([](Fixture& f) { f.clip.values[9] = 2.0f; }, "rotation key 0");
  // Cubic rotation tangents are free, the values must be unit.
  Fixture cubic;
  std::vector<float> values;
  for (int k = 0; k < 2; ++k) {
    AppendQuat(values, glm::quat(3, 3, 3, 3));
    AppendQuat(values, glm::quat(1, 0, 0, 0));
    AppendQuat(values, glm::quat(0, 0, 0, 0));
  }
  AddTrack(cubic.clip, 1, TrackPath::kRotation, Interpolation::kCubicSpline, {0.0f, 1.0f}, values);
  EXPECT_EQ(cubic.clip.Validate(cubic.skeleton), "");
  cubic.clip.values[cubic.clip.values.size() - 8] = 0.5f;  // second key's value
  EXPECT_NE(cubic.clip.Validate(cubic.skeleton).find("rotation key 1"), std::string::npos);
}

}  // namespace
}  // namespace posecast::anim
