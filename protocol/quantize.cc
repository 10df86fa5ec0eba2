// The compact encoder's per-entity half (QuantizePose / QuantizePoses, PROTOCOL.md §7.6) and the
// receiver's rebuild (ReconstructPalette, §7.3).
//
// Where the time goes. A joint is quantised relative to its parent *as the receiver rebuilds it*
// (closed loop), then rebuilt and checked against the bound: per joint a 4x4 product for the
// target, the parent's inverse and another product, a decomposition with square roots and
// divisions, the rebuild (two square roots, four divisions) and a third product. One joint after
// another that is a long chain of dependent operations with little for the processor to overlap.
// So the kernel (quantize_kernel.inc) computes several (entity, joint) pairs at once, one per SIMD
// lane, in structure-of-arrays form: a step holds joints whose parents were finished in earlier
// steps -- the same joint of several entities (QuantizePoses) or, for one entity, siblings of one
// FK level. It is compiled twice: SSE2 (the x86-64 baseline, four lanes) and AVX2 (eight lanes,
// three-operand instructions: about half the instructions per pair), chosen at run time.
//
// Exactness. Lanes use only IEEE basic operations with no contraction (no FMA is enabled; the
// project builds with -ffp-contract=off), so a lane computes bit for bit what the same scalar
// expression computes, in either instruction set. The rebuild below is written operation for
// operation as DequantizeJoint followed by glm's matrix product (the decoder), so the bound is
// checked on exactly what a decoder will show (tests/protocol/quantize_test.cc compares them). The
// decomposition that picks the integers is float and free to differ from QuantizeJoint: it only
// chooses; the check decides. The rare joints whose nearest lattice point misses the cheap
// (Frobenius) bound take the scalar path (the exact spectral norm, the 26 neighbouring rotation
// points), built from the decoder's own functions.
#include <immintrin.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstring>

#include "protocol/palette_codec.h"

namespace posecast::protocol {

namespace {

// Largest singular value of a 3x3 matrix: sqrt of the largest eigenvalue of d^T d, from the
// closed form for symmetric 3x3 matrices (trigonometric solution), in double precision, plus a
// small relative margin for rounding so the result never underestimates.
float SpectralNorm(const glm::mat3& d) {
  const glm::dmat3 m(d);
  const glm::dmat3 a = glm::transpose(m) * m;
  const double p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
  const double q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
  double largest = 0.0;
  if (p1 <= 1e-300) {
    largest = std::max({a[0][0], a[1][1], a[2][2]});
  } else {
    const double p2 = (a[0][0] - q) * (a[0][0] - q) + (a[1][1] - q) * (a[1][1] - q) +
                      (a[2][2] - q) * (a[2][2] - q) + 2.0 * p1;
    const double p = std::sqrt(p2 / 6.0);
    const glm::dmat3 b = (a - q * glm::dmat3(1.0)) * (1.0 / p);
    const double r = std::clamp(glm::determinant(b) / 2.0, -1.0, 1.0);
    largest = q + 2.0 * p * std::cos(std::acos(r) / 3.0);
  }
  return static_cast<float>(std::sqrt(std::max(largest, 0.0)) * (1.0 + 1e-6));
}

// Frobenius norm (an upper bound of the spectral norm), with a margin for float rounding.
float FrobeniusNormBound(const glm::mat3& d) {
  float sum = 0.0f;
  for (int c = 0; c < 3; ++c) sum += glm::dot(d[c], d[c]);
  return std::sqrt(sum) * (1.0f + 1e-5f);
}

// The scalar path for one joint (PROTOCOL.md §7.6 in full, from `q`, its nearest lattice point):
// exact errors through the decoder's own rebuild, the 26 neighbouring rotation points when the
// nearest misses the bound, then the previous tick's translation and scale when they still meet
// it. False when nothing meets the bound.
bool SlowJoint(const RigCodec& rig, int j, const glm::mat4& target, const glm::mat4* parent,
               const QuantizedJoint* last, QuantizedJoint& q, glm::mat4& mesh) {
  const float lever = rig.lever_arms.empty() ? 0.0f : rig.lever_arms[j];
  auto rebuild = [&](const QuantizedJoint& k, glm::mat4& rebuilt, bool exact) {
    const glm::mat4 local = DequantizeJoint(rig, j, k);
    rebuilt = parent != nullptr ? *parent * local : local;
    const glm::mat3 d(glm::mat3(rebuilt) - glm::mat3(target));
    const float translation_error = glm::length(glm::vec3(rebuilt[3]) - glm::vec3(target[3]));
    if (!exact) {
      const float cheap = translation_error + FrobeniusNormBound(d) * lever;
      if (cheap <= rig.tolerance) return cheap;
    }
    return translation_error + SpectralNorm(d) * lever;
  };
  float error = rebuild(q, mesh, false);
  // Rounding each component to nearest can leave the joint just over its bound (the step
  // analysis is not worst-case tight): search the neighbouring rotation lattice points.
  if (!(error <= rig.tolerance)) {
    const QuantizedJoint nearest = q;
    for (int d = 0; d < 27; ++d) {
      QuantizedJoint candidate = nearest;
      candidate.rotation[0] += d % 3 - 1;
      candidate.rotation[1] += (d / 3) % 3 - 1;
      candidate.rotation[2] += d / 9 - 1;
      if (!InRange(candidate)) continue;
      glm::mat4 rebuilt;
      const float candidate_error = rebuild(candidate, rebuilt, true);
      if (candidate_error < error) {
        q = candidate;
        mesh = rebuilt;
        error = candidate_error;
      }
    }
  }
  if (last != nullptr) {
    QuantizedJoint sticky = q;
    std::memcpy(sticky.translation, last->translation, sizeof(sticky.translation));
    std::memcpy(sticky.scale, last->scale, sizeof(sticky.scale));
    if (!(sticky == q)) {
      glm::mat4 rebuilt;
      if (rebuild(sticky, rebuilt, false) <= rig.tolerance) {
        q = sticky;
        mesh = rebuilt;
        return true;
      }
    }
  }
  return error <= rig.tolerance;
}

const glm::mat4 kIdentity(1.0f);

// Stands in for a missing previous pose: rotation_index 0xFF means "none".
constexpr std::array<QuantizedJoint, kMaxJoints> NoPreviousPose() {
  std::array<QuantizedJoint, kMaxJoints> pose{};
  for (QuantizedJoint& q : pose) q.rotation_index = 0xFF;
  return pose;
}
constexpr std::array<QuantizedJoint, kMaxJoints> kNoPreviousPose = NoPreviousPose();

// Per job, what a step's lanes index by joint.
struct JobLanes {
  const glm::mat4* palette;
  glm::mat4* mesh;
  QuantizedJoint* out;
  const QuantizedJoint* last;  // the previous pose's joints, or kNoPreviousPose
  bool has_previous;
};

// What every step of one QuantizePoses call shares.
struct StepContext {
  const RigCodec& rig;
  const JobLanes* jobs;
  const glm::vec4* constants;  // per joint: rotation, translation, scale step, lever arm
  bool* failed;
};

// One (job, joint) pair of a step.
struct Pair {
  int job = 0;
  int joint = 0;
};

}  // namespace

namespace quantize_sse2 {
namespace {
// The lanes first, then the kernel that uses them.
// clang-format off
#include "protocol/simd_lanes_sse2.inc"
#include "protocol/quantize_kernel.inc"
// clang-format on
}  // namespace
}  // namespace quantize_sse2

// Functions defined from here to the matching pop are compiled for AVX2 (not FMA); they run only
// when the processor reports AVX2. Everything they call from outside stays baseline code.
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2")
#endif
namespace quantize_avx2 {
namespace {
// clang-format off
#include "protocol/simd_lanes_avx2.inc"
#include "protocol/quantize_kernel.inc"
// clang-format on
}  // namespace
}  // namespace quantize_avx2
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

namespace {

struct Kernel {
  int lanes;
  void (*step)(const StepContext&, const Pair*, int);
};
constexpr Kernel kSse2{quantize_sse2::kLanes, quantize_sse2::QuantizeStep};
constexpr Kernel kAvx2{quantize_avx2::kLanes, quantize_avx2::QuantizeStep};
constexpr int kMaxLanes = 8;
static_assert(kSse2.lanes <= kMaxLanes && kAvx2.lanes <= kMaxLanes);

bool HasAvx2() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return has;
}

}  // namespace

bool QuantizeIsaSupported(QuantizeIsa isa) { return isa != QuantizeIsa::kAvx2 || HasAvx2(); }

void QuantizePoses(const RigCodec& rig, std::span<PoseJob> jobs, QuantizeIsa isa) {
  const Kernel& kernel = isa != QuantizeIsa::kSse2 && HasAvx2() ? kAvx2 : kSse2;
  const int n = rig.num_joints();
  constexpr int kMaxBatch = 256;
  bool failed[kMaxBatch];
  if (jobs.size() > static_cast<size_t>(kMaxBatch)) {
    QuantizePoses(rig, jobs.subspan(kMaxBatch), isa);
    jobs = jobs.first(kMaxBatch);
  }
  int valid = 0;
  int valid_jobs[kMaxBatch];
  JobLanes views[kMaxBatch];
  for (size_t e = 0; e < jobs.size(); ++e) {
    PoseJob& job = jobs[e];
    failed[e] = false;
    job.result = WireError::kNone;
    if (job.out == nullptr || job.in.palette.size() != static_cast<size_t>(n) ||
        job.joint_mesh.size() != static_cast<size_t>(n) ||
        job.in.morph_weights.size() != static_cast<size_t>(rig.num_morph_weights) ||
        job.out->joints.size() != static_cast<size_t>(n) ||
        job.out->morph_weights.size() != static_cast<size_t>(rig.num_morph_weights) ||
        rig.binds.size() != static_cast<size_t>(n) || n > kMaxJoints) {
      job.result = WireError::kRigMismatch;
      continue;
    }
    const bool has_previous =
        job.previous != nullptr && job.previous->joints.size() == static_cast<size_t>(n);
    bool finite = true;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) finite = finite && std::isfinite(job.in.model[c][r]);
    }
    for (float f : job.in.morph_weights) finite = finite && std::isfinite(f);
    if (!finite) {
      job.result = WireError::kNotRepresentable;
      continue;
    }
    views[e] = {job.in.palette.data(), job.joint_mesh.data(), job.out->joints.data(),
                has_previous ? job.previous->joints.data() : kNoPreviousPose.data(), has_previous};
    valid_jobs[valid++] = static_cast<int>(e);
  }
  if (valid == 0) return;
  glm::vec4 constants[kMaxJoints];
  for (int j = 0; j < n; ++j) {
    constants[j] = {rig.rotation_steps[j], rig.translation_steps[j], rig.scale_steps[j],
                    rig.lever_arms.empty() ? 0.0f : rig.lever_arms[j]};
  }
  const StepContext context{rig, views, constants, failed};
  // Steps of up to kernel.lanes (job, joint) pairs in FK order, joint by joint: a pair joins the
  // step being filled unless its parent is in it (conservatively: the parent joint of any job).
  int last_step[kMaxJoints];
  std::fill(last_step, last_step + n, -1);
  Pair step[kMaxLanes];
  int count = 0;
  int step_index = 0;
  for (int i = 0; i < n; ++i) {
    const int j = rig.order[i];
    const int p = rig.parents[j];
    for (int v = 0; v < valid; ++v) {
      if (count == kernel.lanes || (p >= 0 && last_step[p] == step_index)) {
        kernel.step(context, step, count);
        count = 0;
        ++step_index;
      }
      step[count++] = {valid_jobs[v], j};
      last_step[j] = step_index;
    }
  }
  if (count > 0) kernel.step(context, step, count);
  for (int v = 0; v < valid; ++v) {
    PoseJob& job = jobs[static_cast<size_t>(valid_jobs[v])];
    if (failed[valid_jobs[v]]) {
      job.result = WireError::kNotRepresentable;
      continue;
    }
    job.out->tick = job.in.tick;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) job.out->model[c * 3 + r] = job.in.model[c][r];
    }
    std::copy(job.in.morph_weights.begin(), job.in.morph_weights.end(),
              job.out->morph_weights.begin());
  }
}

WireError QuantizePose(const RigCodec& rig, const PoseInput& in, const QuantizedPose* previous,
                       std::span<glm::mat4> joint_mesh, QuantizedPose& out) {
  PoseJob job;
  job.in = in;
  job.previous = previous;
  job.joint_mesh = joint_mesh;
  job.out = &out;
  QuantizePoses(rig, {&job, 1});
  return job.result;
}

bool ReconstructPalette(const RigCodec& rig, const QuantizedPose& pose,
                        std::span<glm::mat4> palette, std::span<glm::mat4> joint_mesh) {
  const int n = rig.num_joints();
  bool finite = true;
  for (int i = 0; i < n; ++i) {
    const int j = rig.order[i];
    const int p = rig.parents[j];
    const glm::mat4 local = DequantizeJoint(rig, j, pose.joints[j]);
    joint_mesh[j] = p >= 0 ? joint_mesh[p] * local : local;
    palette[j] = joint_mesh[j] * rig.inverse_binds[j];
    for (int c = 0; c < 4; ++c) {
      finite = finite && std::isfinite(palette[j][c][0]) && std::isfinite(palette[j][c][1]) &&
               std::isfinite(palette[j][c][2]);
    }
  }
  return finite;
}

}  // namespace posecast::protocol
