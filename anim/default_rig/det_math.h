// Deterministic math for the default-character generator. The generated GLB is identified by
// its content hash, so every number must come out bit-identical on every machine: libm's
// sin/cos/pow may differ between platforms, while IEEE +, -, *, / and sqrt are correctly
// rounded everywhere (the build uses -ffp-contract=off, so no fused multiply-adds either).
// Everything here is built from those operations only, in double precision.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace posecast::default_rig::dmath {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;

// sin/cos by quadrant reduction and Taylor series on [-pi/4, pi/4]. Absolute error below
// 1e-15 + 2e-16 |x| (the reduction's rounding grows with |x|); the generator's arguments stay
// within a few turns.
double Sin(double x);
double Cos(double x);

// Smooth 0..1 ramp (3s^2 - 2s^3) of s clamped to [0, 1].
double SmoothStep(double s);

// Unit quaternion rotating by `angle` radians about the unit vector `axis`.
glm::dquat AxisAngle(const glm::dvec3& axis, double angle);
inline glm::dquat RotX(double angle) { return AxisAngle(glm::dvec3(1, 0, 0), angle); }
inline glm::dquat RotY(double angle) { return AxisAngle(glm::dvec3(0, 1, 0), angle); }
inline glm::dquat RotZ(double angle) { return AxisAngle(glm::dvec3(0, 0, 1), angle); }

// Unit quaternion of the rotation matrix with orthonormal columns x, y, z (Shepperd's method).
glm::dquat FromBasis(const glm::dvec3& x, const glm::dvec3& y, const glm::dvec3& z);

// The frame every generated joint uses: local +Y along the bone (towards `bone_direction`),
// local +Z the part of `hint` perpendicular to it, +X = Y x Z. Same construction at bind time
// and in the IK solver, so solved rotations agree with the rest rotations they replace.
glm::dquat BoneFrame(const glm::dvec3& bone_direction, const glm::dvec3& hint);

// q or -q, whichever is in the hemisphere of `reference` (keeps key sequences continuous).
glm::dquat SameHemisphere(const glm::dquat& q, const glm::dquat& reference);

}  // namespace posecast::default_rig::dmath
