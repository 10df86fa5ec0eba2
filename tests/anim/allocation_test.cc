// Counts every global operator new in this executable to show that a tick of the runtime
// pipeline (sample two clips, blend, FK, palette) allocates nothing once buffers are sized.
#include <gtest/gtest.h>

#include <vector>

#include "anim/blending_job.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"
#include "tests/anim/runtime_test_rigs.h"
#include "tests/support/alloc_counter.h"

namespace posecast::anim {
namespace {

TEST(Allocation, NoneAcrossAThousandTicksAfterSetup) {
  // Setup (allowed to allocate): a 24-slot rig, two clips, every buffer sized once.
  Skeleton rig = testing::MakeBranchingRig(24);
  rig.mesh_slot = 1;
  const Clip walk = testing::MakeWaveClip(rig, 30, 1.0f, 0.0f);
  const Clip run = testing::MakeWaveClip(rig, 17, 0.7f, 1.3f);
  ASSERT_EQ(rig.Validate(), "");
  ASSERT_EQ(walk.Validate(rig), "");
  ASSERT_EQ(run.Validate(rig), "");
  SamplingContext walk_context, run_context;
  walk_context.Resize(walk.num_tracks());
  run_context.Resize(run.num_tracks());
  const size_t slots = static_cast<size_t>(rig.num_slots());
  std::vector<Transform> walk_pose(slots), run_pose(slots), blended(slots);
  std::vector<glm::mat4> models(slots), palette(static_cast<size_t>(rig.num_joints()));
  std::vector<glm::mat3> normals(palette.size());
  std::vector<float> mask(slots, 1.0f);
  mask[3] = 0.25f;
  BlendLayer layers[2];
  layers[0].pose = walk_pose;
  layers[1].pose = run_pose;
  layers[1].joint_weights = mask;

  const long before = posecast::test::AllocationCount();
  bool all_ran = true;
  double checksum = 0.0;
  for (int tick = 0; tick < 1000; ++tick) {
    const float now = static_cast<float>(tick) / 60.0f;
    SamplingJob sample_walk;
    sample_walk.skeleton = &rig;
    sample_walk.clip = &walk;
    sample_walk.context = &walk_context;
    sample_walk.time = WrapTime(now, walk, WrapMode::kLoop);
    sample_walk.output = walk_pose;
    SamplingJob sample_run = sample_walk;
    sample_run.clip = &run;
    sample_run.context = &run_context;
    sample_run.time = WrapTime(now, run, WrapMode::kPingPong);
    sample_run.output = run_pose;
    layers[0].weight = 0.5f + 0.5f * std::sin(now);
    layers[1].weight = 1.0f - layers[0].weight;
    BlendingJob blend;
    blend.layers = layers;
    blend.rest_pose = rig.rest_pose;
    blend.output = blended;
    LocalToModelJob fk;
    fk.skeleton = &rig;
    fk.input = blended;
    fk.output = models;
    PaletteJob skin;
    skin.skeleton = &rig;
    skin.models = models;
    skin.palette = palette;
    skin.normals = normals;
    all_ran &= sample_walk.Run() && sample_run.Run() && blend.Run() && fk.Run() && skin.Run();
    checksum += palette.back()[3][0];
  }
  const long after = posecast::test::AllocationCount();
  EXPECT_TRUE(all_ran);
  EXPECT_EQ(after - before, 0) << "allocations during 1000 ticks";
  EXPECT_TRUE(std::isfinite(checksum));

  // The counter does count: one vector allocation is seen.
  std::vector<int>* probe = new std::vector<int>(3);
  EXPECT_GE(posecast::test::AllocationCount() - after, 2);
  delete probe;
}

}  // namespace
}  // namespace posecast::anim
