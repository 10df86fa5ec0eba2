// Work handed to the tick thread, applied at the start of the next tick in the order pushed.
// Structural changes (entities, subscriptions) arrive fully built in `prepared` (allocated by
// the pushing thread), so applying one only moves pointers within reserved capacity: the tick
// thread never allocates.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "anim/graph/graph_def.h"
#include "anim/graph/graph_instance.h"
#include "protocol/messages.h"
#include "protocol/palette_codec.h"
#include "server/daemon/outbox.h"

namespace posecast::daemon {

struct Command {
  enum class Kind : uint8_t {
    kSetParam,
    kFire,
    kSubscribe,
    kUnsubscribe,
    kSessionClosed,
    kAddEntity,
    kRemoveEntity,  // pushed by the entity registry only
    kSetJointOverride,
    kClearJointOverride,
    kSetTarget,
    kClearTarget,
    kReserveStreams,  // internal: a bigger stream table for a subscriber
  };
  Kind kind = Kind::kSetParam;
  uint64_t session_id = 0;
  uint32_t entity_id = 0;
  int param = -1;  // parameter, joint (overrides) or target slot
  graph::Value value;
  // kSetJointOverride (graph::JointOverride fields) / kSetTarget (target in the entity's
  // placement frame: model space before root motion, which the tick thread undoes on applying).
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 translation{0.0f};
  bool has_translation = false;
  bool model_space = false;
  glm::vec3 target{0.0f};
  float weight = 1.0f;
  // kSubscribe: frames go to `outbox` (the session's TCP outbox, or its UDP outbox with
  // transport udp); graph events always go over TCP, to `events_outbox` (null: `outbox` for a
  // TCP subscription, none for UDP).
  std::shared_ptr<Outbox> outbox;
  std::shared_ptr<Outbox> events_outbox;
  protocol::Encoding encoding = protocol::Encoding::kCompact;
  int rate_divisor = 1;
  protocol::Transport transport = protocol::Transport::kTcp;
  std::vector<uint32_t> entity_ids;  // kSubscribe (adds) / kUnsubscribe (removes); empty = all
  std::shared_ptr<void> prepared;    // internal: the built entity or subscription state
};

// The applied-input view of a command for observers (takes record these).
inline bool IsEntityInput(Command::Kind kind) {
  switch (kind) {
    case Command::Kind::kSetParam:
    case Command::Kind::kFire:
    case Command::Kind::kSetJointOverride:
    case Command::Kind::kClearJointOverride:
    case Command::Kind::kSetTarget:
    case Command::Kind::kClearTarget:
      return true;
    default:
      return false;
  }
}

// Applies an entity input command to its instance (tick thread).
void ApplyEntityInput(graph::GraphInstance& instance, const Command& c);

// Converts a wire value to the graph parameter's type. False with *error on a mismatch.
bool ToGraphValue(const graph::ParamSignature& param, const protocol::ParamValue& in,
                  graph::Value* out, std::string* error);

// The IK target slot a graph declares under `name` (GraphInstance::FindTarget), or -1.
int FindTargetSlot(const graph::GraphDef& def, std::string_view name);

// Commands from any thread to the tick: Push appends under a short lock; the tick swaps the
// whole batch out at the start of a tick (both vectors keep their capacity).
class CommandQueue {
 public:
  CommandQueue() {
    pending_.reserve(1024);
    applying_.reserve(1024);
  }
  void Push(Command command) {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_.push_back(std::move(command));
  }
  // Tick thread: the commands pushed since the last call (valid until the next call).
  std::vector<Command>& Take() {
    applying_.clear();
    std::lock_guard<std::mutex> lock(mutex_);
    applying_.swap(pending_);
    return applying_;
  }

 private:
  std::mutex mutex_;
  std::vector<Command> pending_, applying_;
};

}  // namespace posecast::daemon
