#include "anim/graph/default_graph.h"

namespace posecast::graph {

namespace {

// Start, stop and the wave inertialize instead of crossfading (anim/README.md, section 5): the
// new state plays at full weight from its first tick, so walk's feet are placed by walk alone
// (a crossfade of idle and an unsynchronised walk cycle slides the feet) and the arm keeps its
// momentum into and out of the wave (a slerp from the base pose lags, then catches up).
//
// The locomotion state's match_speed makes `speed` metres per second of root motion at any
// speed (the blend of walk's and run's strides alone would be off between and outside them).
//
// Walk and run: the default character's clips are one two-step cycle each, the left foot
// landing at 0 and the right at 0.5, and move at speed_mps 1.4 and 4.0 (their glTF extras), so
// the blend space places them at those speeds and syncs them by the two foot-down markers.
constexpr std::string_view kDefaultGraph =
    R"toml(# posecast default graph for the embedded default character.
format = "posecast-graph/1"
rig = "default"
tick_hz = 60
max_transitions_per_tick = 1

# Root motion: the root joint's forward translation in walk and run moves the entity.
[root_motion]
from = "joint"
joint = "root"

[params.speed]
type = "float"
default = 0.0
range = [0.0, 8.0]

[params.wave]
type = "trigger"
ttl_ticks = 30

[clips.idle]
source = "idle"
loop = "repeat"

[clips.walk]
source = "walk"
loop = "repeat"
sync_markers = [0.0, 0.5]
events = [{ name = "footstep_l", at = 0.0 }, { name = "footstep_r", at = 0.5 }]

[clips.run]
source = "run"
loop = "repeat"
sync_markers = [0.0, 0.5]
events = [{ name = "footstep_l", at = 0.0 }, { name = "footstep_r", at = 0.5 }]

[clips.wave]
source = "wave"
loop = "once"

[masks.upper_body]
include = [{ joint = "spine_02", taper = 1 }]

[[layers]]
name = "base"
machine = "base"
blend = "override"
weight = 1.0

[[layers]]
name = "upper_body"
machine = "upper_body"
blend = "override"
weight = 1.0
mask = "upper_body"

[machines.base]
entry = "idle"

[machines.base.states.idle]
clip = "idle"

[machines.base.states.locomotion]
blend1d = { by = "speed", samples = [{ clip = "walk", at = 1.4 }, { clip = "run", at = 4.0 }] }
match_speed = "speed"  # playback rate set so the entity moves at `speed` m/s

[[machines.base.transitions]]
from = "idle"
to = "locomotion"
when = "speed > 0.1"
mode = "inertialize"
duration_seconds = 0.3

[[machines.base.transitions]]
from = "locomotion"
to = "idle"
when = "speed < 0.05"
mode = "inertialize"
duration_seconds = 0.35

[machines.upper_body]
entry = "none"

[machines.upper_body.states.none]

[machines.upper_body.states.wave]
clip = "wave"

[[machines.upper_body.transitions]]
from = "none"
to = "wave"
when = "consume(wave)"
mode = "inertialize"
duration_seconds = 0.25

[[machines.upper_body.transitions]]
from = "wave"
to = "none"
exit_time_normalized = 1.0
mode = "inertialize"
duration_seconds = 0.3

# Look-at on the head, off until a point is set on the "look" target slot
# (GraphInstance::SetTarget, model space), so the authored motion is unchanged by default.
[[ik]]
name = "look"
kind = "aim"
joint = "head"
forward = [0.0, 0.0, 1.0]
max_angle_degrees = 70
target = { slot = "look" }
)toml";

}  // namespace

std::string_view DefaultGraphToml() { return kDefaultGraph; }

}  // namespace posecast::graph
