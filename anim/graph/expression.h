// Typed condition / weight expressions of a graph file (`speed > 0.1 && consume(jump)`).
// Compiled once at load into a flat node array; evaluation walks it recursively with no
// allocation. Grammar (lowest to highest precedence):
//   ternary  := or ('?' ternary ':' ternary)?
//   or       := and ('||' and)*          and := cmp ('&&' cmp)*
//   cmp      := sum (('=='|'!='|'<'|'<='|'>'|'>=') sum)?
//   sum      := prod (('+'|'-') prod)*   prod := unary (('*'|'/') unary)*
//   unary    := ('!'|'-') unary | postfix
//   postfix  := primary ('.x'|'.y'|'.z')?
//   primary  := number | true | false | 'string' | name | name '(' args ')' | '(' ternary ')'
// Functions: abs, min, max, clamp, length(vec2|vec3), consume(trigger), state_time(),
// normalized_time(). Strings are enum values, only valid compared with an enum parameter.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace posecast::graph {

// kVec3 comes last so the numbering of the older types (part of snapshot identity) is kept.
enum class ValueType : uint8_t { kFloat, kInt, kBool, kEnum, kVec2, kTrigger, kVec3 };

std::string_view ToString(ValueType type);

// One runtime value. float uses x; vec2 uses x, y; vec3 x, y, z; int, bool (0/1) and enum
// (value index) use i. Unused components stay 0.
struct Value {
  float x = 0.0f;
  float y = 0.0f;
  int32_t i = 0;
  float z = 0.0f;
};

// What an expression may name: the graph's parameters in declaration order.
struct ParamSignature {
  std::string name;
  ValueType type = ValueType::kFloat;
  std::vector<std::string> enum_values;  // kEnum only
  int trigger_bit = -1;                  // kTrigger only: bit in EvalContext::pending_triggers
};

// Inputs of one evaluation. params has one Value per declared parameter.
struct EvalContext {
  std::span<const Value> params;
  uint64_t pending_triggers = 0;
  double state_time = 0.0;       // seconds since the current state was entered
  double normalized_time = 0.0;  // the current state's normalised time (loops count up)
  uint64_t* consumed = nullptr;  // consume() calls that returned true set their bit here
};

class Expression {
 public:
  // Compiles `text` against `params`. On failure returns false and sets *error to one line
  // (e.g. "unknown parameter 'sped'"). `used` (one flag per param) is set for every name read.
  bool Compile(std::string_view text, std::span<const ParamSignature> params, std::string* error,
               std::vector<bool>* used);

  // A constant expression (e.g. a layer weight given as a number).
  void SetConstant(float value);

  bool empty() const { return nodes_.empty(); }
  ValueType type() const { return type_; }
  // Bits of every trigger this expression can consume.
  uint64_t consumable_triggers() const { return consumable_; }

  Value Evaluate(const EvalContext& ctx) const;
  bool EvaluateBool(const EvalContext& ctx) const { return Evaluate(ctx).i != 0; }
  // kFloat or kInt as a float.
  float EvaluateNumber(const EvalContext& ctx) const;

  enum class Op : uint8_t {
    kConst,
    kParam,
    kConsume,
    kStateTime,
    kNormalizedTime,
    kNot,
    kNeg,
    kAnd,
    kOr,
    kAdd,
    kSub,
    kMul,
    kDiv,
    kEq,
    kNe,
    kLt,
    kLe,
    kGt,
    kGe,
    kSelect,
    kAbs,
    kMin,
    kMax,
    kClamp,
    kLength,
    kCompX,
    kCompY,
    kCompZ,
    kToFloat
  };
  struct Node {
    Op op = Op::kConst;
    ValueType type = ValueType::kFloat;
    int16_t a = -1, b = -1, c = -1;  // child node indices
    int32_t param = -1;              // kParam / kConsume
    Value constant;
  };

 private:
  Value Eval(int index, const EvalContext& ctx) const;

  std::vector<Node> nodes_;
  int root_ = -1;
  ValueType type_ = ValueType::kFloat;
  uint64_t consumable_ = 0;
  friend class ExpressionParser;
};

}  // namespace posecast::graph
