#include "anim/root_motion.h"

#include <cmath>

namespace posecast::anim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A ground placement in double: position (x, z) and yaw. Composition a ∘ b is "b in a's frame".
struct Ground {
  double x = 0.0, z = 0.0, yaw = 0.0;
};

double WrapAngle(double a) {
  if (a > -kPi && a <= kPi) return a;
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

// Rotation about +Y by yaw applied to (x, z): x' = c x + s z, z' = -s x + c z.
void Rotate(double yaw, double x, double z, double* ox, double* oz) {
  if (yaw == 0.0) {  // the usual case (a root that walks straight): no trigonometry
    *ox = x;
    *oz = z;
    return;
  }
  const double c = std::cos(yaw), s = std::sin(yaw);
  *ox = c * x + s * z;
  *oz = -s * x + c * z;
}

Ground Compose(const Ground& a, const Ground& b) {
  Ground r;
  Rotate(a.yaw, b.x, b.z, &r.x, &r.z);
  r.x += a.x;
  r.z += a.z;
  r.yaw = a.yaw + b.yaw;
  return r;
}

Ground Inverse(const Ground& a) {
  Ground r;
  Rotate(-a.yaw, -a.x, -a.z, &r.x, &r.z);
  r.yaw = -a.yaw;
  return r;
}

Ground ToGround(const RootPlacement& p) { return {p.position.x, p.position.z, p.yaw}; }

Ground SampleGround(const RootMotionJob& job, double normalized) {
  const Clip& c = *job.clip;
  const float t = static_cast<float>(c.start_time + normalized * c.duration());
  return ToGround(SampleRootPlacement(c, job.translation_track, job.rotation_track, job.rest, t));
}

// Folds an unwrapped normalised time into [0, 1] for a clip that plays forth and back.
double PingPong(double c) {
  const double m = c - 2.0 * std::floor(c * 0.5);  // [0, 2)
  return m <= 1.0 ? m : 2.0 - m;
}

}  // namespace

RootDelta Lerp(const RootDelta& a, const RootDelta& b, float u) {
  return {a.translation + (b.translation - a.translation) * u, a.yaw + (b.yaw - a.yaw) * u};
}
RootDelta Scaled(const RootDelta& a, float w) { return {a.translation * w, a.yaw * w}; }
RootDelta Added(const RootDelta& a, const RootDelta& b) {
  return {a.translation + b.translation, a.yaw + b.yaw};
}

RootPlacement Apply(const RootPlacement& p, const RootDelta& d) {
  double x, z;
  Rotate(p.yaw, d.translation.x, d.translation.z, &x, &z);  // in double
  RootPlacement r;
  r.position = p.position + glm::dvec3(x, d.translation.y, z);
  r.yaw = WrapAngle(p.yaw + d.yaw);
  return r;
}

glm::mat4 ToMatrix(const RootPlacement& p) {
  const float c = static_cast<float>(std::cos(p.yaw)), s = static_cast<float>(std::sin(p.yaw));
  glm::mat4 m(1.0f);  // columns: R_y's, then the position
  m[0] = glm::vec4(c, 0.0f, -s, 0.0f);
  m[2] = glm::vec4(s, 0.0f, c, 0.0f);
  m[3] = glm::vec4(glm::vec3(p.position), 1.0f);
  return m;
}

float YawOf(const glm::quat& q) { return 2.0f * std::atan2(q.y, q.w); }

void RemoveHorizontalMotion(const Transform& rest, Transform& joint) {
  joint.translation.x = rest.translation.x;
  joint.translation.z = rest.translation.z;
  const float half = 0.5f * YawOf(joint.rotation);
  const glm::quat unyaw(std::cos(half), 0.0f, -std::sin(half), 0.0f);
  joint.rotation = glm::normalize(unyaw * joint.rotation);
}

int FindTrack(const Clip& clip, int slot, TrackPath path) {
  for (size_t i = 0; i < clip.tracks.size(); ++i) {
    if (clip.tracks[i].slot == slot && clip.tracks[i].path == path) return static_cast<int>(i);
  }
  return -1;
}

RootPlacement SampleRootPlacement(const Clip& clip, int translation_track, int rotation_track,
                                  const Transform& rest, float time) {
  RootPlacement p;
  glm::vec3 t = rest.translation;
  glm::quat r = rest.rotation;
  uint32_t cursor = 0;
  if (translation_track >= 0) {
    float v[3];
    SampleTrack(clip, clip.tracks[translation_track], time, cursor, v);
    t = glm::vec3(v[0], v[1], v[2]);
  }
  if (rotation_track >= 0) {
    float v[4];
    cursor = 0;
    SampleTrack(clip, clip.tracks[rotation_track], time, cursor, v);
    r = glm::quat(v[3], v[0], v[1], v[2]);
  }
  p.position = glm::dvec3(t.x, 0.0, t.z);
  p.yaw = r.y == 0.0f ? 0.0 : YawOf(r);
  return p;
}

bool RootMotionJob::Validate() const {
  if (clip == nullptr || output == nullptr) return false;
  const auto track_ok = [&](int index, TrackPath path) {
    if (index == -1) return true;
    if (index < 0 || index >= clip->num_tracks()) return false;
    const Track& t = clip->tracks[index];
    return t.path == path && t.slot == slot;
  };
  if (!track_ok(translation_track, TrackPath::kTranslation) ||
      !track_ok(rotation_track, TrackPath::kRotation)) {
    return false;
  }
  if (!std::isfinite(from_cycles) || !std::isfinite(to_cycles)) return false;
  if (std::fabs(to_cycles - from_cycles) > kMaxCycles) return false;
  return clip->duration() > 0.0f;
}

bool RootMotionJob::Run() const {
  if (!Validate()) return false;
  if (translation_track < 0 && rotation_track < 0) {
    *output = RootDelta{};
    return true;
  }
  Ground delta;
  switch (wrap) {
    case WrapMode::kClamp:
    case WrapMode::kPingPong: {
      const auto fold = [&](double c) {
        return wrap == WrapMode::kClamp ? std::fmin(1.0, std::fmax(0.0, c)) : PingPong(c);
      };
      delta = Compose(Inverse(SampleGround(*this, fold(from_cycles))),
                      SampleGround(*this, fold(to_cycles)));
      break;
    }
    case WrapMode::kLoop: {
      const bool backwards = to_cycles < from_cycles;
      const double lo = backwards ? to_cycles : from_cycles;
      const double hi = backwards ? from_cycles : to_cycles;
      const double n0 = std::floor(lo), n1 = std::floor(hi);
      Ground d;
      if (n0 == n1) {  // within one cycle (most ticks): P(f0)^-1 ∘ P(f1)
        d = Compose(Inverse(SampleGround(*this, lo - n0)), SampleGround(*this, hi - n1));
      } else {  // P(f0)^-1 ∘ S ∘ C^(n1 - n0) ∘ S^-1 ∘ P(f1)
        const Ground start = SampleGround(*this, 0.0);
        const Ground cycle = Compose(Inverse(start), SampleGround(*this, 1.0));
        d = Compose(Inverse(SampleGround(*this, lo - n0)), start);
        for (double k = n0; k < n1; k += 1.0) d = Compose(d, cycle);
        d = Compose(d, Compose(Inverse(start), SampleGround(*this, hi - n1)));
      }
      delta = backwards ? Inverse(d) : d;
      break;
    }
  }
  output->translation = glm::vec3(static_cast<float>(delta.x), 0.0f, static_cast<float>(delta.z));
  output->yaw = static_cast<float>(WrapAngle(delta.yaw));
  return true;
}

}  // namespace posecast::anim
