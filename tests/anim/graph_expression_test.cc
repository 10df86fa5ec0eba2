// Expressions: parsing, type checking, evaluation and trigger consumption.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "anim/graph/expression.h"

namespace posecast::graph {
namespace {

std::vector<ParamSignature> Params() {
  std::vector<ParamSignature> p(6);
  p[0] = {"speed", ValueType::kFloat, {}, -1};
  p[1] = {"grounded", ValueType::kBool, {}, -1};
  p[2] = {"count", ValueType::kInt, {}, -1};
  p[3] = {"weapon", ValueType::kEnum, {"none", "rifle", "pistol"}, -1};
  p[4] = {"move", ValueType::kVec2, {}, -1};
  p[5] = {"jump", ValueType::kTrigger, {}, 3};
  return p;
}

struct Fixture {
  std::vector<ParamSignature> params = Params();
  std::vector<Value> values = std::vector<Value>(6);
  std::vector<bool> used = std::vector<bool>(6, false);
  EvalContext Context(uint64_t* consumed = nullptr) {
    EvalContext ctx;
    ctx.params = values;
    ctx.consumed = consumed;
    return ctx;
  }
  std::string Error(std::string_view text) {
    Expression e;
    std::string error;
    EXPECT_FALSE(e.Compile(text, params, &error, &used)) << text;
    return error;
  }
  Expression Ok(std::string_view text) {
    Expression e;
    std::string error;
    EXPECT_TRUE(e.Compile(text, params, &error, &used)) << text << ": " << error;
    return e;
  }
};

TEST(GraphExpression, EvaluatesComparisonsAndLogic) {
  Fixture f;
  Expression e = f.Ok("speed > 0.1 && grounded");
  EXPECT_EQ(e.type(), ValueType::kBool);
  f.values[0].x = 0.2f;
  EXPECT_FALSE(e.EvaluateBool(f.Context()));
  f.values[1].i = 1;
  EXPECT_TRUE(e.EvaluateBool(f.Context()));
  f.values[0].x = 0.1f;
  EXPECT_FALSE(e.EvaluateBool(f.Context()));
  EXPECT_TRUE(f.used[0] && f.used[1]);
  EXPECT_FALSE(f.used[2]);
}

TEST(GraphExpression, ArithmeticFunctionsTernaryEnumsAndVectors) {
  Fixture f;
  f.values[0].x = 3.0f;
  f.values[2].i = 2;
  f.values[3].i = 1;
  f.values[4].x = 3.0f;
  f.values[4].y = 4.0f;
  EXPECT_FLOAT_EQ(f.Ok("speed * 2 + count / 4").EvaluateNumber(f.Context()), 6.5f);
  EXPECT_FLOAT_EQ(f.Ok("clamp(speed, 0, 1.5) - abs(-2)").EvaluateNumber(f.Context()), -0.5f);
  EXPECT_FLOAT_EQ(f.Ok("max(min(speed, 1), 0.25)").EvaluateNumber(f.Context()), 1.0f);
  EXPECT_FLOAT_EQ(f.Ok("weapon == 'rifle' ? 1.0 : 0.0").EvaluateNumber(f.Context()), 1.0f);
  EXPECT_FLOAT_EQ(f.Ok("weapon != \"none\" ? 2 : 3").EvaluateNumber(f.Context()), 2.0f);
  EXPECT_FLOAT_EQ(f.Ok("length(move)").EvaluateNumber(f.Context()), 5.0f);
  EXPECT_FLOAT_EQ(f.Ok("(move * 2).y").EvaluateNumber(f.Context()), 8.0f);
  EXPECT_TRUE(f.Ok("count >= 2 && !(count > 2) || false").EvaluateBool(f.Context()));
  EXPECT_FLOAT_EQ(f.Ok("speed / 0").EvaluateNumber(f.Context()), 0.0f);
  EXPECT_FLOAT_EQ(f.Ok("-speed").EvaluateNumber(f.Context()), -3.0f);
}

TEST(GraphExpression, StateTimeAndNormalizedTime) {
  Fixture f;
  EvalContext ctx = f.Context();
  ctx.state_time = 1.5;
  ctx.normalized_time = 0.75;
  EXPECT_TRUE(f.Ok("state_time() > 1 && normalized_time() >= 0.75").EvaluateBool(ctx));
}

TEST(GraphExpression, ConsumeReportsOnlyTriggersThatWereTrue) {
  Fixture f;
  Expression e = f.Ok("grounded && consume(jump)");
  EXPECT_EQ(e.consumable_triggers(), uint64_t{1} << 3);
  uint64_t consumed = 0;
  EvalContext ctx = f.Context(&consumed);
  ctx.pending_triggers = uint64_t{1} << 3;
  EXPECT_FALSE(e.EvaluateBool(ctx));  // grounded false: short-circuit, nothing consumed
  EXPECT_EQ(consumed, 0u);
  f.values[1].i = 1;
  ctx = f.Context(&consumed);
  ctx.pending_triggers = uint64_t{1} << 3;
  EXPECT_TRUE(e.EvaluateBool(ctx));
  EXPECT_EQ(consumed, uint64_t{1} << 3);
}

TEST(GraphExpression, ReportsNamesAndTypeErrors) {
  Fixture f;
  EXPECT_EQ(f.Error("sped > 0.1"), "unknown parameter 'sped'");
  EXPECT_EQ(f.Error("speed && grounded"), "operands of '&&' must be bool, got float and bool");
  EXPECT_EQ(f.Error("jump"), "trigger 'jump' can only be read with consume(jump)");
  EXPECT_EQ(f.Error("consume(speed)"), "consume(speed) needs a trigger, 'speed' is float");
  EXPECT_EQ(f.Error("weapon == 'sword'"), "'sword' is not a value of enum 'weapon'");
  EXPECT_EQ(f.Error("speed == 'rifle'"), "a string can only be compared with an enum parameter");
  EXPECT_EQ(f.Error("grounded ? 1 : true"), "branches of '?' have different types int and bool");
  EXPECT_EQ(f.Error("move > 1"), "cannot apply '>' to vec2 and int");
  EXPECT_EQ(f.Error("speed > "), "unexpected end of expression");
  EXPECT_EQ(f.Error("speed > 1)"), "unexpected ')'");
  EXPECT_EQ(f.Error("foo(1)"), "unknown function 'foo()'");
  EXPECT_EQ(f.Error("min(1)"), "min() takes 2 argument(s)");
  EXPECT_EQ(f.Error("speed.x"), "'.x' needs a vec2 or vec3");
  EXPECT_EQ(f.Error(std::string(200, '(') + "1" + std::string(200, ')')),
            "expression nested too deeply");
}

}  // namespace
}  // namespace posecast::graph
