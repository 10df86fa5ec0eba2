// Internal to the graph loader (graph_loader.cc: params, clips, masks; machine_loader.cc:
// machines, transitions, layers, reachability and the machine-slot tree).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "anim/graph/graph_def.h"
#include "anim/graph/loader_util.h"

namespace posecast::graph::internal {

inline constexpr int kDefaultTriggerTtl = 6;
inline constexpr int kMaxMachineSlots = 256;

class Loader {
 public:
  Loader(GraphDef* def, const Rig* rig, Problems& problems)
      : def_(def), rig_(rig), problems_(problems) {}
  void Run(const toml::table& root);

 private:
  void ReadParams(const toml::table& root);
  void ReadParamBody(const toml::table& t, const std::string& where, ParamDef& param);
  void ReadDefault(const toml::table& t, const std::string& where, ParamDef& param);
  void ReadClips(const toml::table& root);
  void ReadClipBody(const toml::table& t, const std::string& where, ClipDef& clip,
                    int& event_source);
  void ReadMasks(const toml::table& root);
  void ReadChannels(const toml::table& root);  // channel_loader.cc
  void ReadRootMotion(const toml::table& root);  // root_motion_loader.cc
  bool ReadFloatOrExpression(const toml::node& node, const std::string& where, Expression& out);
  int FindJoint(std::string_view name) const;
  void ApplySubtree(int root_slot, int taper, bool include, std::vector<float>& weights);

  void ReadMachineStates(const toml::table& t, int machine, const std::string& where);
  void ReadMotion(const toml::table& t, const std::string& where, StateDef& state);
  void ReadBlendSpace(const toml::table& t, const std::string& where, bool two_d, Motion& motion);
  void ReadTransitions(const toml::table& t, int machine, const std::string& where);
  void ReadTransition(const toml::table& t, int machine, const std::string& where,
                      TransitionDef& transition);
  bool ResolveFrom(const toml::node& node, int machine, const std::string& where,
                   TransitionDef& transition);
  void CheckExitTime(const TransitionDef& transition, int machine, const std::string& where);
  void CheckReachable(int machine, const std::string& where);
  void ReadLayers(const toml::table& root);
  void BuildMachineSlots();
  int AddMachineSlot(int machine, int parent, int layer, const std::string& prefix,
                     std::vector<int>& path, const std::string& where);
  int PoseBuffersFor(int machine, int depth) const;
  // IK nodes (ik_loader.cc).
  void ReadIk(const toml::table& root);
  void ReadIkNode(const toml::table& t, const std::string& where, IkNodeDef& node);
  bool ReadPointSource(const toml::node& n, const std::string& where, bool allow_slot,
                       IkPointSource& out, std::string* slot);
  bool IsAncestor(int ancestor, int slot) const;
  void CheckUnused();
  bool CompileExpression(std::string_view text, const std::string& where, Expression& out);
  int FindMachine(std::string_view name) const;

  GraphDef* def_;
  const Rig* rig_;
  Problems& problems_;
  std::vector<ParamSignature> signatures_;
  std::vector<bool> param_used_;
  std::map<std::string, int> clip_index_;
  std::map<std::string, std::vector<float>> masks_;
  std::vector<bool> machine_used_;
};

}  // namespace posecast::graph::internal
