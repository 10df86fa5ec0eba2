// Inertialization of a machine slot's output (transitions with mode = "inertialize"). The rules
// are written down in anim/README.md ("Inertialization"); in short, per skeleton slot:
//   fire tick k:     output = the last output extrapolated by its own velocity (C1 by design);
//                    the new state's pose is kept as `target`.
//   tick k+1:        the offset x0 = extrapolated output - new state's pose (rotation as a
//                    rotation vector, pre-multiplied: out.r = exp(x) * pose.r; translation as a
//                    difference) and v0 = output velocity - new state's velocity (now known from
//                    two of its poses) start a quintic that reaches 0 with zero velocity and
//                    acceleration at the end of the transition's duration;
//   later ticks:     output = new state's pose + quintic(tau); once the duration has passed the
//                    output is the new state's pose exactly.
// Scale is not inertialized (the new state's scale is taken). Everything works on whole steps of
// advance_ticks_ ticks, so Advance(n) extrapolates and decays over n ticks at once.
#include <algorithm>
#include <cmath>

#include "anim/graph/graph_instance.h"

namespace posecast::graph {
namespace {

// Times add up tick by tick in doubles: a duration reached up to that rounding has passed.
constexpr double kTimeTolerance = 1e-9;

// Rotation vector (axis * angle) of q, the short way.
glm::vec3 QuatLog(glm::quat q) {
  if (q.w < 0.0f) q = -q;
  const glm::vec3 v(q.x, q.y, q.z);
  const float s = glm::length(v);
  if (s < 1e-12f) return 2.0f * v;
  return v * (2.0f * std::atan2(s, q.w) / s);
}

glm::quat QuatExp(const glm::vec3& r) {
  const float angle = glm::length(r);
  if (angle < 1e-8f) return glm::normalize(glm::quat(1.0f, 0.5f * r.x, 0.5f * r.y, 0.5f * r.z));
  const float k = std::sin(0.5f * angle) / angle;
  return glm::quat(std::cos(0.5f * angle), k * r.x, k * r.y, k * r.z);
}

// Quintic from (x0, v0) at 0 to (0, 0, 0) with zero velocity and acceleration at `length` L
// (Bollo, "Inertialization", GDC 2016: a0 = (-8 v0 L - 20 x0) / L^2), per component. It is
// linear in (x0, v0): with s = t / L, x(t) = x0 (1 - 10 s^2 + 20 s^3 - 15 s^4 + 4 s^5) +
// v0 t (1 - s)^4, two weights taken once per tick for every slot.
struct QuinticWeights {
  double kp, kv;
  QuinticWeights(double length, double t) {
    const double s = t / length;
    const double s2 = s * s;
    const double q = (1.0 - s) * (1.0 - s);
    kp = 1.0 + s2 * (-10.0 + s * (20.0 + s * (-15.0 + 4.0 * s)));
    kv = t * q * q;
  }
};

glm::vec3 Quintic(const glm::vec3& x0, const glm::vec3& v0, const QuinticWeights& k) {
  glm::vec3 x;
  for (int c = 0; c < 3; ++c) x[c] = static_cast<float>(x0[c] * k.kp + v0[c] * k.kv);
  return x;
}

}  // namespace

bool GraphInstance::InertialRunning(int slot, int64_t tick, const TransitionDef** running) const {
  const int index = inertial_index_[slot];
  if (index < 0) return false;
  const InertialState& state = inertial_[index];
  if (state.phase == InertialState::kIdle || state.transition < 0) return false;
  if (static_cast<double>(tick - state.fire_tick) * graph_->dt + kTimeTolerance >= state.duration) {
    return false;
  }
  const MachineDef& machine = graph_->machines[graph_->machine_slots[slot].machine];
  *running = &machine.transitions[state.transition];
  return true;
}

void GraphInstance::Inertialize(int slot, std::span<anim::Transform> pose) {
  InertialState& st = inertial_[inertial_index_[slot]];
  const int64_t tick = next_tick_ - 1;
  const size_t n = pose.size();
  if (st.eval_tick == tick) {  // evaluated already this tick (a state stacked twice)
    for (size_t s = 0; s < n; ++s) {
      pose[s].translation = st.out[0][s].translation;
      pose[s].rotation = st.out[0][s].rotation;
    }
    return;
  }
  st.eval_tick = tick;
  const double h = graph_->dt * advance_ticks_;
  const bool continuous = st.out_tick[0] >= 0 && st.out_tick[0] == tick - advance_ticks_;
  // Per-slot output velocity over the last step (rotation vector / s, m / s); 0 without history.
  const bool has_velocity = continuous && st.out_tick[1] >= 0 && st.out_tick[1] < st.out_tick[0];
  const float inv_step =
      has_velocity ? static_cast<float>(1.0 / (graph_->dt * (st.out_tick[0] - st.out_tick[1])))
                   : 0.0f;
  auto velocity = [&](size_t s, glm::vec3* w, glm::vec3* v) {
    const anim::Transform& a = st.out[0][s];
    const anim::Transform& b = st.out[1][s];
    *w = has_velocity ? QuatLog(a.rotation * glm::conjugate(b.rotation)) * inv_step : glm::vec3(0);
    *v = has_velocity ? (a.translation - b.translation) * inv_step : glm::vec3(0);
  };
  auto extrapolate = [&](size_t s, anim::Transform* out) {
    glm::vec3 w, v;
    velocity(s, &w, &v);
    const float hf = static_cast<float>(h);
    out->rotation = glm::normalize(QuatExp(w * hf) * st.out[0][s].rotation);
    out->translation = st.out[0][s].translation + v * hf;
  };

  if (st.request_tick == tick) {
    st.request_tick = -1;
    if (continuous) {
      st.phase = InertialState::kExtrapolating;
      st.transition = st.request_transition;
      st.fire_tick = tick;
      st.duration = graph_->machines[graph_->machine_slots[slot].machine]
                        .transitions[st.request_transition]
                        .duration;
      st.elapsed = 0.0;
      st.target_tick = tick;
      for (size_t s = 0; s < n; ++s) {
        st.target[s] = pose[s];
        extrapolate(s, &pose[s]);
      }
    } else {
      st.phase = InertialState::kIdle;  // nothing to start from: a cut
    }
  } else if (st.phase == InertialState::kExtrapolating) {
    st.elapsed += h;
    if (st.elapsed + kTimeTolerance >= st.duration || !continuous ||
        st.target_tick != tick - advance_ticks_) {
      st.phase = InertialState::kIdle;
    } else {
      const float inv_h = static_cast<float>(1.0 / h);
      for (size_t s = 0; s < n; ++s) {
        glm::vec3 w, v;
        velocity(s, &w, &v);
        anim::Transform ext;
        extrapolate(s, &ext);
        const glm::vec3 target_w =
            QuatLog(pose[s].rotation * glm::conjugate(st.target[s].rotation)) * inv_h;
        const glm::vec3 target_v = (pose[s].translation - st.target[s].translation) * inv_h;
        st.x0[2 * s] = QuatLog(ext.rotation * glm::conjugate(pose[s].rotation));
        st.x0[2 * s + 1] = ext.translation - pose[s].translation;
        st.v0[2 * s] = w - target_w;
        st.v0[2 * s + 1] = v - target_v;
        pose[s].rotation = ext.rotation;
        pose[s].translation = ext.translation;
      }
      st.phase = InertialState::kDecaying;
      st.length = st.duration - st.elapsed;
      st.tau = 0.0;
    }
  } else if (st.phase == InertialState::kDecaying) {
    st.elapsed += h;
    st.tau += h;
    if (st.tau + kTimeTolerance >= st.length) {
      st.phase = InertialState::kIdle;
    } else {
      const QuinticWeights k(st.length, st.tau);
      for (size_t s = 0; s < n; ++s) {
        const glm::vec3 r = Quintic(st.x0[2 * s], st.v0[2 * s], k);
        const glm::vec3 t = Quintic(st.x0[2 * s + 1], st.v0[2 * s + 1], k);
        pose[s].rotation = glm::normalize(QuatExp(r) * pose[s].rotation);
        pose[s].translation += t;
      }
    }
  }
  if (st.phase == InertialState::kIdle) st.transition = -1;
  // Keep this output and the one before (buffers swap, nothing is allocated).
  std::swap(st.out[0], st.out[1]);
  st.out_tick[1] = st.out_tick[0];
  st.out_tick[0] = tick;
  std::copy(pose.begin(), pose.end(), st.out[0].begin());
}

// Root motion through an inertializing transition, following the pose's phases (Inertialize
// has just updated them): on the fire tick the output keeps the last output's root velocity
// (the pose is extrapolated there too); on the next the difference between that velocity and
// the new state's starts decaying with the pose's quintic (its position weight, from 1 to 0 with
// zero slope at both ends), so the entity's speed changes smoothly. Otherwise it passes.
void GraphInstance::InertializeRoot(int slot, anim::RootDelta& root) {
  InertialState& st = inertial_[inertial_index_[slot]];
  const int64_t tick = next_tick_ - 1;
  if (st.root_eval_tick == tick) {
    root = st.root_out;
    return;
  }
  const double h = graph_->dt * advance_ticks_;
  const anim::RootDelta velocity = anim::Scaled(root, static_cast<float>(1.0 / h));
  anim::RootDelta out = velocity;
  if (st.phase == InertialState::kExtrapolating) {
    out = st.root_velocity;
    st.root_offset = anim::RootDelta{};
  } else if (st.phase == InertialState::kDecaying) {
    if (st.tau == 0.0) {
      st.root_offset = anim::Added(st.root_velocity, anim::Scaled(velocity, -1.0f));
    }
    const QuinticWeights k(st.length, st.tau);
    out = anim::Added(velocity, anim::Scaled(st.root_offset, static_cast<float>(k.kp)));
  } else {
    st.root_offset = anim::RootDelta{};
  }
  st.root_velocity = out;
  root = anim::Scaled(out, static_cast<float>(h));
  st.root_out = root;
  st.root_eval_tick = tick;
}

}  // namespace posecast::graph
