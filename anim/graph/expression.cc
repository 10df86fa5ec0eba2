#include "anim/graph/expression.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <string>

namespace posecast::graph {

std::string_view ToString(ValueType type) {
  switch (type) {
    case ValueType::kFloat:
      return "float";
    case ValueType::kInt:
      return "int";
    case ValueType::kBool:
      return "bool";
    case ValueType::kEnum:
      return "enum";
    case ValueType::kVec2:
      return "vec2";
    case ValueType::kVec3:
      return "vec3";
    case ValueType::kTrigger:
      return "trigger";
  }
  return "?";
}

namespace {
// Nesting bound (each parenthesis level costs ~9), so evaluation recursion is bounded too.
constexpr int kMaxDepth = 320;
constexpr int kMaxNodes = 30000;  // node indices are int16
}  // namespace

// Recursive-descent parser that type-checks while it builds nodes. The first error wins.
class ExpressionParser {
 public:
  ExpressionParser(std::string_view text, std::span<const ParamSignature> params,
                   std::vector<bool>* used, Expression* out)
      : text_(text), params_(params), used_(used), out_(out) {}

  bool Run(std::string* error) {
    const int root = Ternary(0);
    SkipSpace();
    if (ok_ && pos_ != text_.size()) Fail("unexpected '" + std::string(1, text_[pos_]) + "'");
    if (!ok_) {
      *error = error_;
      return false;
    }
    for (size_t i = 0; i < nodes().size(); ++i) {
      if (IsUnresolvedLiteral(static_cast<int>(i))) {
        *error = "a string is only valid compared with an enum parameter";
        return false;
      }
    }
    out_->root_ = root;
    out_->type_ = nodes()[root].type;
    return true;
  }

 private:
  using Op = Expression::Op;
  using Node = Expression::Node;
  std::vector<Node>& nodes() { return out_->nodes_; }

  void Fail(std::string message) {
    if (ok_) error_ = std::move(message);
    ok_ = false;
  }
  void SkipSpace() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  bool Accept(std::string_view token) {
    SkipSpace();
    if (text_.substr(pos_, token.size()) != token) return false;
    // '<' must not swallow the first half of '<=' etc.: callers try longer tokens first.
    pos_ += token.size();
    return true;
  }
  int Add(Node node) {
    if (static_cast<int>(nodes().size()) >= kMaxNodes) {
      Fail("expression too long");
      return 0;
    }
    nodes().push_back(node);
    return static_cast<int>(nodes().size()) - 1;
  }
  ValueType TypeOf(int n) { return ok_ ? nodes()[n].type : ValueType::kFloat; }
  bool IsNumber(ValueType t) { return t == ValueType::kFloat || t == ValueType::kInt; }
  bool IsVector(ValueType t) { return t == ValueType::kVec2 || t == ValueType::kVec3; }
  int ToFloat(int n) {
    if (!ok_ || TypeOf(n) == ValueType::kFloat) return n;
    Node node;
    node.op = Op::kToFloat;
    node.a = static_cast<int16_t>(n);
    return Add(node);
  }
  int Binary(Op op, ValueType type, int a, int b, int c = -1) {
    if (!ok_) return 0;
    Node node;
    node.op = op;
    node.type = type;
    node.a = static_cast<int16_t>(a);
    node.b = static_cast<int16_t>(b);
    node.c = static_cast<int16_t>(c);
    return Add(node);
  }
  bool Deep(int depth) {
    if (depth > kMaxDepth) Fail("expression nested too deeply");
    return ok_;
  }

  int Ternary(int depth) {
    if (!Deep(depth)) return 0;
    int cond = Or(depth + 1);
    if (!Accept("?")) return cond;
    int a = Ternary(depth + 1);
    if (!Accept(":")) Fail("expected ':' in 'cond ? a : b'");
    int b = Ternary(depth + 1);
    if (!ok_) return 0;
    if (TypeOf(cond) != ValueType::kBool) Fail("condition of '?' must be bool");
    ValueType ta = TypeOf(a), tb = TypeOf(b);
    if (IsNumber(ta) && IsNumber(tb) && ta != tb) {
      a = ToFloat(a);
      b = ToFloat(b);
      ta = tb = ValueType::kFloat;
    }
    if (ta != tb)
      Fail("branches of '?' have different types " + std::string(ToString(ta)) + " and " +
           std::string(ToString(tb)));
    return Binary(Op::kSelect, ta, cond, a, b);
  }
  int Or(int depth) {
    int a = And(depth + 1);
    while (ok_ && Accept("||")) {
      int b = And(depth + 1);
      a = Logic(Op::kOr, a, b, "||");
    }
    return a;
  }
  int And(int depth) {
    int a = Compare(depth + 1);
    while (ok_ && Accept("&&")) {
      int b = Compare(depth + 1);
      a = Logic(Op::kAnd, a, b, "&&");
    }
    return a;
  }
  int Logic(Op op, int a, int b, std::string_view name) {
    if (!ok_) return 0;
    if (TypeOf(a) != ValueType::kBool || TypeOf(b) != ValueType::kBool) {
      Fail("operands of '" + std::string(name) + "' must be bool, got " +
           std::string(ToString(TypeOf(a))) + " and " + std::string(ToString(TypeOf(b))));
    }
    return Binary(op, ValueType::kBool, a, b);
  }
  int Compare(int depth) {
    int a = Sum(depth + 1);
    static constexpr std::pair<std::string_view, Op> kOps[] = {{"==", Op::kEq}, {"!=", Op::kNe},
                                                               {"<=", Op::kLe}, {">=", Op::kGe},
                                                               {"<", Op::kLt},  {">", Op::kGt}};
    for (const auto& [token, op] : kOps) {
      if (!ok_ || !Accept(token)) continue;
      int b = Sum(depth + 1);
      if (!ok_) return 0;
      return CompareNodes(op, token, a, b);
    }
    return a;
  }
  // Enum string literals are resolved against the other operand's enum parameter here.
  bool ResolveEnumLiteral(int literal, int other) {
    Node& lit = nodes()[literal];
    const Node& param = nodes()[other];
    if (param.op != Op::kParam || param.type != ValueType::kEnum) {
      Fail("a string can only be compared with an enum parameter");
      return false;
    }
    const ParamSignature& sig = params_[param.param];
    for (size_t i = 0; i < sig.enum_values.size(); ++i) {
      if (sig.enum_values[i] == literal_text_[lit.constant.i]) {
        lit.constant.i = static_cast<int32_t>(i);
        lit.constant.x = 1.0f;  // marks the literal as resolved
        return true;
      }
    }
    Fail("'" + literal_text_[lit.constant.i] + "' is not a value of enum '" + sig.name + "'");
    return false;
  }
  bool IsUnresolvedLiteral(int n) {
    const Node& node = nodes()[n];
    return node.op == Op::kConst && node.type == ValueType::kEnum && node.constant.x == 0.0f;
  }
  int CompareNodes(Op op, std::string_view token, int a, int b) {
    const bool equality = op == Op::kEq || op == Op::kNe;
    if (IsUnresolvedLiteral(a) && !ResolveEnumLiteral(a, b)) return 0;
    if (IsUnresolvedLiteral(b) && !ResolveEnumLiteral(b, a)) return 0;
    ValueType ta = TypeOf(a), tb = TypeOf(b);
    if (IsNumber(ta) && IsNumber(tb)) {
      if (ta != tb) {
        a = ToFloat(a);
        b = ToFloat(b);
      }
      return Binary(op, ValueType::kBool, a, b);
    }
    if (equality && ta == tb && (ta == ValueType::kBool || ta == ValueType::kEnum)) {
      if (ta == ValueType::kEnum && nodes()[a].op == Op::kParam && nodes()[b].op == Op::kParam &&
          nodes()[a].param != nodes()[b].param) {
        Fail("cannot compare two different enums");
        return 0;
      }
      return Binary(op, ValueType::kBool, a, b);
    }
    Fail("cannot apply '" + std::string(token) + "' to " + std::string(ToString(ta)) + " and " +
         std::string(ToString(tb)));
    return 0;
  }
  int Sum(int depth) {
    int a = Product(depth + 1);
    while (ok_) {
      Op op;
      if (Accept("+"))
        op = Op::kAdd;
      else if (Accept("-"))
        op = Op::kSub;
      else
        break;
      int b = Product(depth + 1);
      a = Arith(op, a, b, op == Op::kAdd ? "+" : "-");
    }
    return a;
  }
  int Product(int depth) {
    int a = Unary(depth + 1);
    while (ok_) {
      Op op;
      if (Accept("*"))
        op = Op::kMul;
      else if (Accept("/"))
        op = Op::kDiv;
      else
        break;
      int b = Unary(depth + 1);
      a = Arith(op, a, b, op == Op::kMul ? "*" : "/");
    }
    return a;
  }
  // Arithmetic is float (ints are promoted) or component-wise vec2 / vec3 (with a float scalar
  // for * /).
  int Arith(Op op, int a, int b, std::string_view name) {
    if (!ok_) return 0;
    ValueType ta = TypeOf(a), tb = TypeOf(b);
    if (IsNumber(ta) && IsNumber(tb)) return Binary(op, ValueType::kFloat, ToFloat(a), ToFloat(b));
    const bool scale = (op == Op::kMul || op == Op::kDiv);
    if ((IsVector(ta) && tb == ta && !scale) || (IsVector(ta) && IsNumber(tb) && scale)) {
      return Binary(op, ta, a, ToFloat(b));
    }
    Fail("cannot apply '" + std::string(name) + "' to " + std::string(ToString(ta)) + " and " +
         std::string(ToString(tb)));
    return 0;
  }
  int Unary(int depth) {
    if (!Deep(depth)) return 0;
    if (Accept("!")) {
      int a = Unary(depth + 1);
      if (ok_ && TypeOf(a) != ValueType::kBool) Fail("operand of '!' must be bool");
      return Binary(Op::kNot, ValueType::kBool, a, -1);
    }
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == '-' &&
        !(pos_ + 1 < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_ + 1])))) {
      ++pos_;
      int a = Unary(depth + 1);
      ValueType t = TypeOf(a);
      if (ok_ && !IsNumber(t) && !IsVector(t)) Fail("operand of '-' must be a number");
      return Binary(Op::kNeg, t == ValueType::kInt ? ValueType::kFloat : t,
                    t == ValueType::kInt ? ToFloat(a) : a, -1);
    }
    return Postfix(depth + 1);
  }
  int Postfix(int depth) {
    int a = Primary(depth + 1);
    while (ok_ && Accept(".")) {
      std::string name = Identifier();
      const ValueType t = TypeOf(a);
      if (!IsVector(t)) {
        Fail("'." + name + "' needs a vec2 or vec3");
        return 0;
      }
      if (name == "x")
        a = Binary(Op::kCompX, ValueType::kFloat, a, -1);
      else if (name == "y")
        a = Binary(Op::kCompY, ValueType::kFloat, a, -1);
      else if (name == "z" && t == ValueType::kVec3)
        a = Binary(Op::kCompZ, ValueType::kFloat, a, -1);
      else
        Fail("unknown component '." + name + "' of a " + std::string(ToString(t)) +
             (t == ValueType::kVec3 ? " (use .x, .y or .z)" : " (use .x or .y)"));
    }
    return a;
  }
  std::string Identifier() {
    SkipSpace();
    size_t start = pos_;
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_')) {
      ++pos_;
    }
    return std::string(text_.substr(start, pos_ - start));
  }
  int FindParam(const std::string& name) {
    for (size_t i = 0; i < params_.size(); ++i) {
      if (params_[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }
  int Primary(int depth) {
    if (!Deep(depth)) return 0;
    SkipSpace();
    if (pos_ >= text_.size()) {
      Fail("unexpected end of expression");
      return 0;
    }
    const char c = text_[pos_];
    if (c == '(') {
      ++pos_;
      int a = Ternary(depth + 1);
      if (!Accept(")")) Fail("expected ')'");
      return a;
    }
    if (c == '\'' || c == '"') return StringLiteral(c);
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '.') return NumberLiteral();
    std::string name = Identifier();
    if (name.empty()) {
      Fail("unexpected '" + std::string(1, c) + "'");
      return 0;
    }
    if (name == "true" || name == "false") {
      Node node;
      node.type = ValueType::kBool;
      node.constant.i = name == "true" ? 1 : 0;
      return Add(node);
    }
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == '(') {
      ++pos_;
      return Call(name, depth);
    }
    const int index = FindParam(name);
    if (index < 0) {
      Fail("unknown parameter '" + name + "'");
      return 0;
    }
    if (used_ != nullptr) (*used_)[index] = true;
    if (params_[index].type == ValueType::kTrigger) {
      Fail("trigger '" + name + "' can only be read with consume(" + name + ")");
      return 0;
    }
    Node node;
    node.op = Op::kParam;
    node.type = params_[index].type;
    node.param = index;
    return Add(node);
  }
  int StringLiteral(char quote) {
    ++pos_;
    size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != quote) ++pos_;
    if (pos_ >= text_.size()) {
      Fail("unterminated string");
      return 0;
    }
    literal_text_.emplace_back(text_.substr(start, pos_ - start));
    ++pos_;
    Node node;
    node.type = ValueType::kEnum;
    node.constant.i = static_cast<int32_t>(literal_text_.size() - 1);  // resolved by Compare
    node.constant.x = 0.0f;
    return Add(node);
  }
  int NumberLiteral() {
    size_t start = pos_;
    if (text_[pos_] == '-') ++pos_;
    bool is_float = false;
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (std::isdigit(static_cast<unsigned char>(c))) {
        ++pos_;
      } else if (c == '.' || c == 'e' || c == 'E') {
        is_float = true;
        ++pos_;
        if ((c == 'e' || c == 'E') && pos_ < text_.size() &&
            (text_[pos_] == '-' || text_[pos_] == '+')) {
          ++pos_;
        }
      } else {
        break;
      }
    }
    const std::string token(text_.substr(start, pos_ - start));
    char* end = nullptr;
    Node node;
    if (is_float) {
      const float value = std::strtof(token.c_str(), &end);
      if (end != token.c_str() + token.size() || !std::isfinite(value)) {
        Fail("bad number '" + token + "'");
        return 0;
      }
      node.type = ValueType::kFloat;
      node.constant.x = value;
    } else {
      const long long value = std::strtoll(token.c_str(), &end, 10);
      if (end != token.c_str() + token.size() || value > 1000000000LL || value < -1000000000LL) {
        Fail("bad integer '" + token + "'");
        return 0;
      }
      node.type = ValueType::kInt;
      node.constant.i = static_cast<int32_t>(value);
    }
    return Add(node);
  }
  int Call(const std::string& name, int depth) {
    if (name == "consume") {
      std::string trigger = Identifier();
      if (!Accept(")")) {
        Fail("consume() takes one trigger name");
        return 0;
      }
      const int index = FindParam(trigger);
      if (index < 0) {
        Fail("unknown parameter '" + trigger + "'");
        return 0;
      }
      if (used_ != nullptr) (*used_)[index] = true;
      if (params_[index].type != ValueType::kTrigger) {
        Fail("consume(" + trigger + ") needs a trigger, '" + trigger + "' is " +
             std::string(ToString(params_[index].type)));
        return 0;
      }
      Node node;
      node.op = Op::kConsume;
      node.type = ValueType::kBool;
      node.param = params_[index].trigger_bit;
      out_->consumable_ |= uint64_t{1} << params_[index].trigger_bit;
      return Add(node);
    }
    std::vector<int> args;
    SkipSpace();
    if (!Accept(")")) {
      do {
        args.push_back(Ternary(depth + 1));
      } while (ok_ && Accept(","));
      if (ok_ && !Accept(")")) Fail("expected ')' after arguments of " + name + "()");
    }
    if (!ok_) return 0;
    auto arity = [&](size_t n) {
      if (args.size() != n) Fail(name + "() takes " + std::to_string(n) + " argument(s)");
      return ok_;
    };
    auto numbers = [&]() {
      for (int& a : args) {
        if (!IsNumber(TypeOf(a))) {
          Fail(name + "() needs number arguments, got " + std::string(ToString(TypeOf(a))));
          return false;
        }
        a = ToFloat(a);
      }
      return true;
    };
    if (name == "state_time" || name == "normalized_time") {
      if (!arity(0)) return 0;
      return Binary(name == "state_time" ? Op::kStateTime : Op::kNormalizedTime, ValueType::kFloat,
                    -1, -1);
    }
    if (name == "abs") {
      if (!arity(1) || !numbers()) return 0;
      return Binary(Op::kAbs, ValueType::kFloat, args[0], -1);
    }
    if (name == "min" || name == "max") {
      if (!arity(2) || !numbers()) return 0;
      return Binary(name == "min" ? Op::kMin : Op::kMax, ValueType::kFloat, args[0], args[1]);
    }
    if (name == "clamp") {
      if (!arity(3) || !numbers()) return 0;
      return Binary(Op::kClamp, ValueType::kFloat, args[0], args[1], args[2]);
    }
    if (name == "length") {
      if (!arity(1)) return 0;
      if (!IsVector(TypeOf(args[0]))) {
        Fail("length() needs a vec2 or vec3");
        return 0;
      }
      return Binary(Op::kLength, ValueType::kFloat, args[0], -1);
    }
    Fail("unknown function '" + name + "()'");
    return 0;
  }

  std::string_view text_;
  std::span<const ParamSignature> params_;
  std::vector<bool>* used_;
  Expression* out_;
  std::vector<std::string> literal_text_;
  size_t pos_ = 0;
  bool ok_ = true;
  std::string error_;
};

bool Expression::Compile(std::string_view text, std::span<const ParamSignature> params,
                         std::string* error, std::vector<bool>* used) {
  nodes_.clear();
  consumable_ = 0;
  root_ = -1;
  ExpressionParser parser(text, params, used, this);
  if (!parser.Run(error)) {
    nodes_.clear();
    consumable_ = 0;
    return false;
  }
  return true;
}

void Expression::SetConstant(float value) {
  nodes_.clear();
  Node node;
  node.type = ValueType::kFloat;
  node.constant.x = value;
  nodes_.push_back(node);
  root_ = 0;
  type_ = ValueType::kFloat;
  consumable_ = 0;
}

Value Expression::Evaluate(const EvalContext& ctx) const {
  if (root_ < 0) return Value{};
  return Eval(root_, ctx);
}

float Expression::EvaluateNumber(const EvalContext& ctx) const {
  const Value v = Evaluate(ctx);
  return type_ == ValueType::kInt ? static_cast<float>(v.i) : v.x;
}

Value Expression::Eval(int index, const EvalContext& ctx) const {
  const Node& n = nodes_[index];
  Value r;
  auto boolean = [&](bool b) {
    r.i = b ? 1 : 0;
    return r;
  };
  switch (n.op) {
    case Op::kConst:
      return n.constant;
    case Op::kParam:
      return ctx.params[n.param];
    case Op::kConsume: {
      const uint64_t bit = uint64_t{1} << n.param;
      const bool pending = (ctx.pending_triggers & bit) != 0;
      if (pending && ctx.consumed != nullptr) *ctx.consumed |= bit;
      return boolean(pending);
    }
    case Op::kStateTime:
      r.x = static_cast<float>(ctx.state_time);
      return r;
    case Op::kNormalizedTime:
      r.x = static_cast<float>(ctx.normalized_time);
      return r;
    case Op::kNot:
      return boolean(Eval(n.a, ctx).i == 0);
    case Op::kNeg: {
      const Value a = Eval(n.a, ctx);
      r.x = -a.x;
      r.y = -a.y;
      r.z = -a.z;
      return r;
    }
    case Op::kAnd:
      return boolean(Eval(n.a, ctx).i != 0 && Eval(n.b, ctx).i != 0);
    case Op::kOr:
      return boolean(Eval(n.a, ctx).i != 0 || Eval(n.b, ctx).i != 0);
    case Op::kAdd:
    case Op::kSub:
    case Op::kMul:
    case Op::kDiv: {
      const Value a = Eval(n.a, ctx);
      const Value b = Eval(n.b, ctx);
      const ValueType tb = nodes_[n.b].type;
      const bool vec_b = tb == ValueType::kVec2 || tb == ValueType::kVec3;
      const float bx = b.x, by = vec_b ? b.y : b.x, bz = vec_b ? b.z : b.x;
      if (n.op == Op::kAdd) {
        r.x = a.x + bx;
        r.y = a.y + by;
        r.z = a.z + bz;
      }
      if (n.op == Op::kSub) {
        r.x = a.x - bx;
        r.y = a.y - by;
        r.z = a.z - bz;
      }
      if (n.op == Op::kMul) {
        r.x = a.x * bx;
        r.y = a.y * by;
        r.z = a.z * bz;
      }
      if (n.op == Op::kDiv) {  // division by zero gives 0, never inf/NaN into the graph
        r.x = bx == 0.0f ? 0.0f : a.x / bx;
        r.y = by == 0.0f ? 0.0f : a.y / by;
        r.z = bz == 0.0f ? 0.0f : a.z / bz;
      }
      if (n.type != ValueType::kVec2 && n.type != ValueType::kVec3) r.y = 0.0f;
      if (n.type != ValueType::kVec3) r.z = 0.0f;
      return r;
    }
    case Op::kEq:
    case Op::kNe:
    case Op::kLt:
    case Op::kLe:
    case Op::kGt:
    case Op::kGe: {
      const Value a = Eval(n.a, ctx);
      const Value b = Eval(n.b, ctx);
      const ValueType t = nodes_[n.a].type;
      // Ints, bools and enums compare their integer; floats compare x.
      const bool integral = t != ValueType::kFloat;
      const double av = integral ? a.i : a.x, bv = integral ? b.i : b.x;
      switch (n.op) {
        case Op::kEq:
          return boolean(av == bv);
        case Op::kNe:
          return boolean(av != bv);
        case Op::kLt:
          return boolean(av < bv);
        case Op::kLe:
          return boolean(av <= bv);
        case Op::kGt:
          return boolean(av > bv);
        default:
          return boolean(av >= bv);
      }
    }
    case Op::kSelect:
      return Eval(n.a, ctx).i != 0 ? Eval(n.b, ctx) : Eval(n.c, ctx);
    case Op::kAbs:
      r.x = std::fabs(Eval(n.a, ctx).x);
      return r;
    case Op::kMin: {
      const float a = Eval(n.a, ctx).x, b = Eval(n.b, ctx).x;
      r.x = b < a ? b : a;
      return r;
    }
    case Op::kMax: {
      const float a = Eval(n.a, ctx).x, b = Eval(n.b, ctx).x;
      r.x = b > a ? b : a;
      return r;
    }
    case Op::kClamp: {
      const float v = Eval(n.a, ctx).x, lo = Eval(n.b, ctx).x, hi = Eval(n.c, ctx).x;
      r.x = v < lo ? lo : (v > hi ? hi : v);
      return r;
    }
    case Op::kLength: {
      const Value a = Eval(n.a, ctx);
      r.x = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z);  // z is 0 for a vec2
      return r;
    }
    case Op::kCompX:
      r.x = Eval(n.a, ctx).x;
      return r;
    case Op::kCompY:
      r.x = Eval(n.a, ctx).y;
      return r;
    case Op::kCompZ:
      r.x = Eval(n.a, ctx).z;
      return r;
    case Op::kToFloat:
      r.x = static_cast<float>(Eval(n.a, ctx).i);
      return r;
  }
  return r;
}

}  // namespace posecast::graph
