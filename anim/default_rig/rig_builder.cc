// Skeleton, skinned mesh, skin weights and morph target of the default character.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>

#include "anim/default_rig/det_math.h"
#include "anim/default_rig/raw_character.h"

namespace posecast::default_rig {
namespace {

using glm::dquat;
using glm::dvec3;

// Bind pose (an A-pose with slightly bent knees and elbows), joint by joint in world space.
// `tip` is where the bone ends (the next joint of its chain, or the end of a leaf); `hint` is
// the direction local +Z leans towards (see dmath::BoneFrame).
struct JointSpec {
  std::string name;
  std::string parent;
  dvec3 position;
  dvec3 tip;
  dvec3 hint;
};

constexpr dvec3 kForward(0.0, 0.0, 1.0);
constexpr dvec3 kUp(0.0, 1.0, 0.0);

// Arm directions of the A-pose: the upper arm 53 degrees below horizontal, the forearm a little
// forward (bent elbow). x is mirrored for the right side.
constexpr dvec3 kShoulderL(0.175, 1.435, -0.015);
constexpr dvec3 kUpperArmDir(0.6, -0.8, 0.0);
constexpr double kUpperArmLength = 0.28;
constexpr double kForearmLength = 0.26;
constexpr double kHandLength = 0.17;

dvec3 Mirror(const dvec3& v) { return dvec3(-v.x, v.y, v.z); }

std::vector<JointSpec> Specs() {
  const dvec3 elbow_l = kShoulderL + kUpperArmLength * kUpperArmDir;
  const dvec3 forearm_dir = glm::normalize(dvec3(0.6, -0.8, 0.12));
  const dvec3 wrist_l = elbow_l + kForearmLength * forearm_dir;
  const dvec3 finger_l = wrist_l + kHandLength * forearm_dir;
  const dvec3 clavicle_l(0.035, 1.45, 0.0);
  const dvec3 hip_l(0.09, 0.91, 0.0);
  const dvec3 knee_l(0.09, 0.49, 0.02);
  const dvec3 ankle_l(0.09, 0.08, -0.01);
  const dvec3 ball_l(0.09, 0.025, 0.13);
  const dvec3 toe_tip_l(0.09, 0.02, 0.2);

  std::vector<JointSpec> s = {
      {"root", "", dvec3(0, 0, 0), dvec3(0, 1, 0), kForward},
      {"pelvis", "root", dvec3(0, 0.95, 0.0), dvec3(0, 1.05, -0.01), kForward},
      {"spine_01", "pelvis", dvec3(0, 1.05, -0.01), dvec3(0, 1.17, -0.018), kForward},
      {"spine_02", "spine_01", dvec3(0, 1.17, -0.018), dvec3(0, 1.3, -0.012), kForward},
      {"spine_03", "spine_02", dvec3(0, 1.3, -0.012), dvec3(0, 1.5, -0.005), kForward},
      {"neck", "spine_03", dvec3(0, 1.5, -0.005), dvec3(0, 1.59, 0.005), kForward},
      {"head", "neck", dvec3(0, 1.59, 0.005), dvec3(0, 1.8, 0.012), kForward},
  };
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    auto m = [&](const dvec3& v) { return left ? v : Mirror(v); };
    auto n = [&](const char* base) { return std::string(base) + (left ? "_l" : "_r"); };
    s.push_back({n("clavicle"), "spine_03", m(clavicle_l), m(kShoulderL), kForward});
    s.push_back({n("upperarm"), n("clavicle"), m(kShoulderL), m(elbow_l), kForward});
    s.push_back({n("lowerarm"), n("upperarm"), m(elbow_l), m(wrist_l), kForward});
    s.push_back({n("hand"), n("lowerarm"), m(wrist_l), m(finger_l), kForward});
  }
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    auto m = [&](const dvec3& v) { return left ? v : Mirror(v); };
    auto n = [&](const char* base) { return std::string(base) + (left ? "_l" : "_r"); };
    s.push_back({n("thigh"), "pelvis", m(hip_l), m(knee_l), kForward});
    s.push_back({n("calf"), n("thigh"), m(knee_l), m(ankle_l), kForward});
    s.push_back({n("foot"), n("calf"), m(ankle_l), m(ball_l), kUp});
    s.push_back({n("toe"), n("foot"), m(ball_l), m(toe_tip_l), kUp});
  }
  return s;
}

void BuildSkeleton(RawCharacter& c) {
  const std::vector<JointSpec> specs = Specs();
  for (const JointSpec& spec : specs) {
    RawJoint j;
    j.name = spec.name;
    for (size_t p = 0; p < c.joints.size(); ++p) {
      if (c.joints[p].name == spec.parent) j.parent = static_cast<int>(p);
    }
    j.world_position = spec.position;
    j.world_rotation = dmath::BoneFrame(spec.tip - spec.position, spec.hint);
    j.bone_tip = spec.tip;
    j.weighted = j.parent >= 0;
    if (j.parent < 0) {
      j.translation = spec.position;
      j.rotation = j.world_rotation;
    } else {
      const RawJoint& p = c.joints[static_cast<size_t>(j.parent)];
      const dquat inv_parent = glm::conjugate(p.world_rotation);
      j.translation = inv_parent * (spec.position - p.world_position);
      j.rotation = glm::normalize(inv_parent * j.world_rotation);
    }
    c.joints.push_back(j);
  }
  // Inverse bind matrices from the world frames the file's rest pose reproduces.
  for (const RawJoint& j : c.joints) {
    const glm::dmat3 r = glm::mat3_cast(j.world_rotation);
    glm::dmat4 world(1.0);
    world[0] = glm::dvec4(r[0], 0.0);
    world[1] = glm::dvec4(r[1], 0.0);
    world[2] = glm::dvec4(r[2], 0.0);
    world[3] = glm::dvec4(j.world_position, 1.0);
    // Rigid transform: inverse is R^T and -R^T p (exact last row 0 0 0 1).
    const glm::dmat3 rt = glm::transpose(r);
    const dvec3 t = -(rt * j.world_position);
    glm::mat4 inv(1.0f);
    for (int col = 0; col < 3; ++col) {
      for (int row = 0; row < 3; ++row) inv[col][row] = static_cast<float>(rt[col][row]);
    }
    inv[3] = glm::vec4(static_cast<float>(t.x), static_cast<float>(t.y),
                       static_cast<float>(t.z), 1.0f);
    c.inverse_binds.push_back(inv);
  }
}

// ---- Mesh: capsules (swept circles with hemispherical caps) around the body parts. ----

struct Part {
  dvec3 a;
  dvec3 b;
  double radius_a;
  double radius_b;
  bool chest = false;  // moved by the breathing morph target
};

constexpr int kAround = 16;      // vertices per ring
constexpr int kCapRings = 4;     // rings per hemisphere (excluding the pole)
constexpr int kBodyRings = 6;    // segments along the straight part

std::vector<Part> Parts(const RawCharacter& c) {
  auto pos = [&](std::string_view name) {
    for (const RawJoint& j : c.joints) {
      if (j.name == name) return j.world_position;
    }
    return dvec3(0.0);
  };
  auto tip = [&](std::string_view name) {
    for (const RawJoint& j : c.joints) {
      if (j.name == name) return j.bone_tip;
    }
    return dvec3(0.0);
  };
  std::vector<Part> parts = {
      {dvec3(-0.075, 0.93, -0.005), dvec3(0.075, 0.93, -0.005), 0.115, 0.115},  // hips
      {pos("pelvis") + dvec3(0, 0.03, 0), pos("spine_02"), 0.12, 0.115},         // belly
      {pos("spine_02"), dvec3(0, 1.4, -0.01), 0.125, 0.135, true},               // chest
      {dvec3(-0.14, 1.42, -0.015), dvec3(0.14, 1.42, -0.015), 0.07, 0.07},       // shoulders
      {pos("neck") - dvec3(0, 0.03, 0), pos("head"), 0.052, 0.048},              // neck
      {pos("head") + dvec3(0, 0.06, 0.012), pos("head") + dvec3(0, 0.13, 0.012), 0.1,
       0.095},  // head
  };
  for (std::string_view s : {"_l", "_r"}) {
    auto n = [&](std::string_view base) { return std::string(base) + std::string(s); };
    parts.push_back({pos(n("upperarm")), pos(n("lowerarm")), 0.052, 0.042});
    parts.push_back({pos(n("lowerarm")), pos(n("hand")), 0.04, 0.032});
    parts.push_back({pos(n("hand")), tip(n("hand")) - 0.03 * glm::normalize(tip(n("hand")) -
                                                                        pos(n("hand"))),
                     0.034, 0.026});
    parts.push_back({pos(n("thigh")), pos(n("calf")), 0.08, 0.056});
    parts.push_back({pos(n("calf")), pos(n("foot")), 0.055, 0.04});
    parts.push_back({pos(n("foot")) + dvec3(0, -0.02, -0.03), pos(n("toe")) + dvec3(0, 0.005, 0),
                     0.045, 0.034});
    parts.push_back({pos(n("toe")) + dvec3(0, 0.005, 0), tip(n("toe")) + dvec3(0, 0.005, -0.02),
                     0.032, 0.026});
  }
  return parts;
}

// Appends one capsule (vertices to `positions`, triangles to mesh.indices); the chest part also
// lists its vertices in `chest_vertices` for the morph target.
void AddCapsule(const Part& part, RawMesh& mesh, std::vector<dvec3>& positions,
                std::vector<size_t>& chest_vertices) {
  const dvec3 axis_vec = part.b - part.a;
  const double length = glm::length(axis_vec);
  const dvec3 e = axis_vec / length;
  // A perpendicular u that does not depend on which way the part points.
  const dvec3 seed = std::abs(e.y) < 0.9 ? dvec3(0, 1, 0) : dvec3(0, 0, 1);
  const dvec3 u = glm::normalize(seed - glm::dot(seed, e) * e);
  const dvec3 w = glm::cross(e, u);

  // Profile: (distance along the axis from a, ring radius), pole to pole.
  std::vector<std::pair<double, double>> rings;
  for (int i = 1; i <= kCapRings; ++i) {
    const double theta = 0.5 * dmath::kPi * i / kCapRings;
    rings.emplace_back(-part.radius_a * dmath::Cos(theta), part.radius_a * dmath::Sin(theta));
  }
  for (int i = 1; i < kBodyRings; ++i) {
    const double s = static_cast<double>(i) / kBodyRings;
    rings.emplace_back(length * s, part.radius_a + (part.radius_b - part.radius_a) * s);
  }
  for (int i = kCapRings; i >= 1; --i) {
    const double theta = 0.5 * dmath::kPi * i / kCapRings;
    rings.emplace_back(length + part.radius_b * dmath::Cos(theta),
                       part.radius_b * dmath::Sin(theta));
  }

  const size_t base = positions.size();
  const size_t south = base;
  positions.push_back(part.a - part.radius_a * e);
  for (const auto& [s, rho] : rings) {
    for (int k = 0; k < kAround; ++k) {
      const double phi = dmath::kTwoPi * k / kAround;
      positions.push_back(part.a + s * e + rho * (dmath::Cos(phi) * u + dmath::Sin(phi) * w));
    }
  }
  const size_t north = positions.size();
  positions.push_back(part.b + part.radius_b * e);
  if (part.chest) {
    for (size_t v = base; v <= north; ++v) chest_vertices.push_back(v);
  }

  auto ring_vertex = [&](size_t ring, int k) {
    return static_cast<uint16_t>(base + 1 + ring * kAround + static_cast<size_t>(k % kAround));
  };
  const size_t num_rings = rings.size();
  for (int k = 0; k < kAround; ++k) {
    mesh.indices.insert(mesh.indices.end(), {static_cast<uint16_t>(south), ring_vertex(0, k + 1),
                                             ring_vertex(0, k)});
  }
  for (size_t r = 0; r + 1 < num_rings; ++r) {
    for (int k = 0; k < kAround; ++k) {
      mesh.indices.insert(mesh.indices.end(),
                          {ring_vertex(r, k), ring_vertex(r, k + 1), ring_vertex(r + 1, k + 1)});
      mesh.indices.insert(mesh.indices.end(),
                          {ring_vertex(r, k), ring_vertex(r + 1, k + 1), ring_vertex(r + 1, k)});
    }
  }
  for (int k = 0; k < kAround; ++k) {
    mesh.indices.insert(mesh.indices.end(), {ring_vertex(num_rings - 1, k),
                                             ring_vertex(num_rings - 1, k + 1),
                                             static_cast<uint16_t>(north)});
  }
}

// Smooth normals: area-weighted sum of the face normals around each vertex.
std::vector<dvec3> VertexNormals(const std::vector<dvec3>& positions,
                                 const std::vector<uint16_t>& indices) {
  std::vector<dvec3> sums(positions.size(), dvec3(0.0));
  for (size_t i = 0; i + 2 < indices.size(); i += 3) {
    const dvec3& p0 = positions[indices[i]];
    const dvec3& p1 = positions[indices[i + 1]];
    const dvec3& p2 = positions[indices[i + 2]];
    const dvec3 n = glm::cross(p1 - p0, p2 - p0);
    for (size_t k = 0; k < 3; ++k) sums[indices[i + k]] += n;
  }
  for (dvec3& n : sums) n = glm::normalize(n);
  return sums;
}

double PointSegmentDistance(const dvec3& p, const dvec3& a, const dvec3& b) {
  const dvec3 ab = b - a;
  const double t = std::clamp(glm::dot(p - a, ab) / glm::dot(ab, ab), 0.0, 1.0);
  return glm::length(p - (a + t * ab));
}

}  // namespace

// Skin binding: point-to-line distance weights with falloff. Each weighted joint's bone is the
// segment from the joint to its tip. A bone within kFalloff of the nearest bone's distance gets
// (1 - excess / kFalloff)^2, so the nearest bone has 1 and bones at a joint blend evenly; the
// four largest are kept and normalised, then quantised to multiples of 2^-16 so that they sum
// to exactly 1 in float.
constexpr double kFalloff = 0.05;

void BindVertex(const RawCharacter& c, const dvec3& p, std::array<uint8_t, 4>& joints,
                std::array<float, 4>& weights) {
  std::vector<std::pair<double, int>> dist;  // (distance, joint)
  for (size_t j = 0; j < c.joints.size(); ++j) {
    const RawJoint& joint = c.joints[j];
    if (!joint.weighted) continue;
    dist.emplace_back(PointSegmentDistance(p, joint.world_position, joint.bone_tip),
                      static_cast<int>(j));
  }
  double nearest = dist[0].first;
  for (const auto& d : dist) nearest = std::min(nearest, d.first);
  std::vector<std::pair<double, int>> candidates;  // (weight, joint)
  for (const auto& [d, j] : dist) {
    const double excess = d - nearest;
    if (excess >= kFalloff) continue;
    const double f = 1.0 - excess / kFalloff;
    candidates.emplace_back(f * f, j);
  }
  // Largest weight first; ties by joint index so the order is fully determined.
  std::sort(candidates.begin(), candidates.end(), [](const auto& x, const auto& y) {
    return x.first != y.first ? x.first > y.first : x.second < y.second;
  });
  if (candidates.size() > 4) candidates.resize(4);
  double total = 0.0;
  for (const auto& cand : candidates) total += cand.first;
  constexpr int kUnits = 65536;
  int units[4] = {0, 0, 0, 0};
  int used = 0;
  for (size_t i = 1; i < candidates.size(); ++i) {
    units[i] = static_cast<int>(std::floor(candidates[i].first / total * kUnits + 0.5));
    used += units[i];
  }
  units[0] = kUnits - used;
  joints = {0, 0, 0, 0};
  weights = {0.0f, 0.0f, 0.0f, 0.0f};
  int out = 0;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (units[i] == 0) continue;  // a zero weight needs no influence slot
    joints[static_cast<size_t>(out)] = static_cast<uint8_t>(candidates[i].second);
    weights[static_cast<size_t>(out)] = static_cast<float>(units[i]) / kUnits;
    ++out;
  }
}

void BuildRig(RawCharacter& c) {
  BuildSkeleton(c);
  c.mesh_node = static_cast<int>(c.joints.size());

  std::vector<dvec3> positions;
  std::vector<size_t> chest;
  for (const Part& part : Parts(c)) AddCapsule(part, c.mesh, positions, chest);
  const std::vector<dvec3> normals = VertexNormals(positions, c.mesh.indices);

  RawMesh& mesh = c.mesh;
  for (size_t v = 0; v < positions.size(); ++v) {
    mesh.positions.emplace_back(glm::vec3(positions[v]));
    mesh.normals.emplace_back(glm::vec3(normals[v]));
    std::array<uint8_t, 4> joints{};
    std::array<float, 4> weights{};
    BindVertex(c, positions[v], joints, weights);
    mesh.joints.push_back(joints);
    mesh.weights.push_back(weights);
  }

  // Breathing: the chest swells along its normals, most at mid-height and in front.
  RawMorphTarget breathe;
  breathe.name = "breathe";
  breathe.position_deltas.assign(positions.size(), glm::vec3(0.0f));
  const dvec3 chest_low(0, 1.17, -0.018), chest_high(0, 1.4, -0.01);
  for (size_t v : chest) {
    const dvec3& p = positions[v];
    const double s = std::clamp((p.y - chest_low.y) / (chest_high.y - chest_low.y), 0.0, 1.0);
    const double bell = 4.0 * s * (1.0 - s);
    const double front = p.z > chest_low.z ? 1.0 : 0.35;
    breathe.position_deltas[v] = glm::vec3(normals[v] * (0.018 * bell * front));
  }
  mesh.targets.push_back(std::move(breathe));
}

}  // namespace posecast::default_rig
