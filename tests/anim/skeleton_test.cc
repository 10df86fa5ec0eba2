#include "anim/skeleton.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "tests/anim/runtime_test_rigs.h"

namespace posecast::anim {
namespace {

// Breaks one thing in a valid rig and expects Validate to name it.
void ExpectRejected(const std::function<void(Skeleton&)>& breakage, const std::string& needle) {
  Skeleton rig = testing::MakeBranchingRig(8);
  rig.mesh_slot = 2;
  rig.rest_morph_weights = {0.0f, 1.0f};
  ASSERT_EQ(rig.Validate(), "");
  breakage(rig);
  const std::string error = rig.Validate();
  EXPECT_NE(error.find(needle), std::string::npos) << "error was: '" << error << "'";
}

TEST(SkeletonValidate, AcceptsHandBuiltRigs) {
  EXPECT_EQ(testing::MakeChain(1).Validate(), "");
  EXPECT_EQ(testing::MakeBranchingRig(40).Validate(), "");
  EXPECT_EQ(Skeleton{}.Validate(), "");
}

TEST(SkeletonValidate, RejectsEachBrokenRule) {
  ExpectRejected([](Skeleton& s) { s.names.pop_back(); }, "per-slot arrays disagree");
  ExpectRejected([](Skeleton& s) { s.source_nodes.push_back(3); }, "per-slot arrays disagree");
  ExpectRejected([](Skeleton& s) { s.rest_pose.pop_back(); }, "per-slot arrays disagree");
  ExpectRejected([](Skeleton& s) { s.parents[3] = 3; }, "parents[3]");
  ExpectRejected([](Skeleton& s) { s.parents[3] = 5; }, "parents-first");
  ExpectRejected([](Skeleton& s) { s.parents[4] = -2; }, "parents[4]");
  ExpectRejected([](Skeleton& s) { s.rest_pose[1].translation.y = NAN; }, "rest_pose[1]");
  ExpectRejected([](Skeleton& s) { s.rest_pose[2].scale.z = INFINITY; }, "rest_pose[2]");
  ExpectRejected([](Skeleton& s) { s.rest_pose[5].rotation = glm::quat(0, 0, 0, 0); },
                 "not a unit quaternion");
  ExpectRejected([](Skeleton& s) { s.rest_pose[5].rotation = glm::quat(1.1f, 0, 0, 0); },
                 "not a unit quaternion");
  ExpectRejected([](Skeleton& s) { s.inverse_binds.pop_back(); }, "inverse bind matrices");
  ExpectRejected([](Skeleton& s) { s.joint_slots[2] = 8; }, "joint_slots[2]");
  ExpectRejected([](Skeleton& s) { s.joint_slots[0] = -1; }, "joint_slots[0]");
  ExpectRejected([](Skeleton& s) { s.inverse_binds[1][2][2] = NAN; }, "inverse_binds[1]");
  ExpectRejected([](Skeleton& s) { s.mesh_slot = 8; }, "mesh_slot");
  ExpectRejected([](Skeleton& s) { s.mesh_slot = -3; }, "mesh_slot");
  ExpectRejected([](Skeleton& s) { s.rest_morph_weights[1] = NAN; }, "rest_morph_weights[1]");
  ExpectRejected([](Skeleton& s) { s = testing::MakeChain(kMaxSlots + 1); }, "more than the limit");
}

}  // namespace
}  // namespace posecast::anim
