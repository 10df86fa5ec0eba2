#include "anim/default_rig/det_math.h"

#include <cmath>

namespace posecast::default_rig::dmath {
namespace {

// pi/2 split in two doubles so that the reduction keeps precision for moderate arguments.
constexpr double kHalfPiHi = 1.5707963267948966192313216916398;
constexpr double kHalfPiLo = 6.123233995736766e-17;

// Taylor series on |r| <= pi/4, Horner form, terms up to r^17 / r^16.
double SinKernel(double r) {
  const double r2 = r * r;
  double p = 1.0 / 355687428096000.0;          // 1/17!
  p = p * r2 - 1.0 / 1307674368000.0;          // 1/15!
  p = p * r2 + 1.0 / 6227020800.0;             // 1/13!
  p = p * r2 - 1.0 / 39916800.0;               // 1/11!
  p = p * r2 + 1.0 / 362880.0;                 // 1/9!
  p = p * r2 - 1.0 / 5040.0;                   // 1/7!
  p = p * r2 + 1.0 / 120.0;                    // 1/5!
  p = p * r2 - 1.0 / 6.0;                      // 1/3!
  return r + r * r2 * p;
}

double CosKernel(double r) {
  const double r2 = r * r;
  double p = 1.0 / 20922789888000.0;           // 1/16!
  p = p * r2 - 1.0 / 87178291200.0;            // 1/14!
  p = p * r2 + 1.0 / 479001600.0;              // 1/12!
  p = p * r2 - 1.0 / 3628800.0;                // 1/10!
  p = p * r2 + 1.0 / 40320.0;                  // 1/8!
  p = p * r2 - 1.0 / 720.0;                    // 1/6!
  p = p * r2 + 1.0 / 24.0;                     // 1/4!
  p = p * r2 - 0.5;                            // 1/2!
  return 1.0 + r2 * p;
}

// x = k * pi/2 + r with |r| <= pi/4; returns r and the quadrant k mod 4.
double Reduce(double x, int& quadrant) {
  // floor is exact, so the quadrant choice is deterministic.
  const double k = std::floor(x / kHalfPiHi + 0.5);
  const double r = (x - k * kHalfPiHi) - k * kHalfPiLo;
  const long long ki = static_cast<long long>(k);
  quadrant = static_cast<int>(((ki % 4) + 4) % 4);
  return r;
}

}  // namespace

double Sin(double x) {
  int quadrant = 0;
  const double r = Reduce(x, quadrant);
  switch (quadrant) {
    case 0: return SinKernel(r);
    case 1: return CosKernel(r);
    case 2: return -SinKernel(r);
    default: return -CosKernel(r);
  }
}

double Cos(double x) {
  int quadrant = 0;
  const double r = Reduce(x, quadrant);
  switch (quadrant) {
    case 0: return CosKernel(r);
    case 1: return -SinKernel(r);
    case 2: return -CosKernel(r);
    default: return SinKernel(r);
  }
}

double SmoothStep(double s) {
  if (s <= 0.0) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * (3.0 - 2.0 * s);
}

glm::dquat AxisAngle(const glm::dvec3& axis, double angle) {
  const double s = Sin(0.5 * angle);
  return glm::dquat(Cos(0.5 * angle), axis.x * s, axis.y * s, axis.z * s);
}

glm::dquat FromBasis(const glm::dvec3& x, const glm::dvec3& y, const glm::dvec3& z) {
  // Rotation matrix m[col][row] with columns x, y, z.
  const double m00 = x.x, m11 = y.y, m22 = z.z;
  const double trace = m00 + m11 + m22;
  glm::dquat q;
  if (trace > 0.0) {
    const double s = std::sqrt(trace + 1.0) * 2.0;
    q = glm::dquat(0.25 * s, (y.z - z.y) / s, (z.x - x.z) / s, (x.y - y.x) / s);
  } else if (m00 > m11 && m00 > m22) {
    const double s = std::sqrt(1.0 + m00 - m11 - m22) * 2.0;
    q = glm::dquat((y.z - z.y) / s, 0.25 * s, (y.x + x.y) / s, (z.x + x.z) / s);
  } else if (m11 > m22) {
    const double s = std::sqrt(1.0 + m11 - m00 - m22) * 2.0;
    q = glm::dquat((z.x - x.z) / s, (y.x + x.y) / s, 0.25 * s, (z.y + y.z) / s);
  } else {
    const double s = std::sqrt(1.0 + m22 - m00 - m11) * 2.0;
    q = glm::dquat((x.y - y.x) / s, (z.x + x.z) / s, (z.y + y.z) / s, 0.25 * s);
  }
  return glm::normalize(q);
}

glm::dquat BoneFrame(const glm::dvec3& bone_direction, const glm::dvec3& hint) {
  const glm::dvec3 y = glm::normalize(bone_direction);
  const glm::dvec3 z = glm::normalize(hint - glm::dot(hint, y) * y);
  const glm::dvec3 x = glm::cross(y, z);
  return FromBasis(x, y, z);
}

glm::dquat SameHemisphere(const glm::dquat& q, const glm::dquat& reference) {
  return glm::dot(q, reference) < 0.0 ? -q : q;
}

}  // namespace posecast::default_rig::dmath
