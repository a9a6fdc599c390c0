#include "cotrans/expression.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string>

namespace cotrans {

// ---------------------------------------------------------------------------------------
// Truncated Taylor series. Each recurrence follows from the ODE its function satisfies:
//   exp: c' = c a'          log: a c' = a'          sin/cos: s' = c a', c' = -s a'
//   sqrt: c c = a           tan: c' = (1 + c^2) a'  tanh: c' = (1 - c^2) a'
//   a^r: a c' = r c a'      (compare the coefficients of t^(k-1) on both sides)
// ---------------------------------------------------------------------------------------
namespace {
// sin and cos of one argument, from one argument reduction where the C library offers it
// (glibc's sincos returns exactly std::sin and std::cos; docs/benchmarks.md).
inline void sin_cos(double x, double* s, double* c) {
#if defined(__GLIBC__)
  ::sincos(x, s, c);
#else
  *s = std::sin(x);
  *c = std::cos(x);
#endif
}
}  // namespace

namespace taylor {

void mul(const double* a, const double* b, int n, double* c) {
  for (int k = 0; k <= n; ++k) {
    double s = 0.0;
    for (int j = 0; j <= k; ++j) s += a[j] * b[k - j];
    c[k] = s;
  }
}

bool div(const double* a, const double* b, int n, double* c) {
  if (b[0] == 0.0) return false;
  const double inv = 1.0 / b[0];
  for (int k = 0; k <= n; ++k) {
    double s = a[k];
    for (int j = 1; j <= k; ++j) s -= b[j] * c[k - j];
    c[k] = s * inv;
  }
  return true;
}

void exp(const double* a, int n, double* c) {
  c[0] = std::exp(a[0]);
  for (int k = 1; k <= n; ++k) {
    double s = 0.0;
    for (int j = 1; j <= k; ++j) s += j * a[j] * c[k - j];
    c[k] = s / k;
  }
}

bool log(const double* a, int n, double* c) {
  if (!(a[0] > 0.0)) return false;
  c[0] = std::log(a[0]);
  for (int k = 1; k <= n; ++k) {
    double s = 0.0;
    for (int j = 1; j < k; ++j) s += j * c[j] * a[k - j];
    c[k] = (a[k] - s / k) / a[0];
  }
  return true;
}

void sincos(const double* a, int n, double* s, double* c) {
  sin_cos(a[0], &s[0], &c[0]);
  for (int k = 1; k <= n; ++k) {
    double ss = 0.0, cc = 0.0;
    for (int j = 1; j <= k; ++j) {
      ss += j * a[j] * c[k - j];
      cc += j * a[j] * s[k - j];
    }
    s[k] = ss / k;
    c[k] = -cc / k;
  }
}

bool sqrt(const double* a, int n, double* c) {
  if (a[0] < 0.0 || (a[0] == 0.0 && n >= 1)) return false;
  c[0] = std::sqrt(a[0]);
  for (int k = 1; k <= n; ++k) {
    double s = a[k];
    for (int j = 1; j < k; ++j) s -= c[j] * c[k - j];
    c[k] = s / (2.0 * c[0]);
  }
  return true;
}

namespace {
// c' = (1 + sign c^2) a', d = 1 + sign c^2 kept alongside.
void tan_like(const double* a, int n, double sign, double base, double* c, double* d) {
  c[0] = base;
  d[0] = 1.0 + sign * c[0] * c[0];
  for (int k = 1; k <= n; ++k) {
    double s = 0.0;
    for (int j = 1; j <= k; ++j) s += j * a[j] * d[k - j];
    c[k] = s / k;
    double q = 0.0;
    for (int j = 0; j <= k; ++j) q += c[j] * c[k - j];
    d[k] = sign * q;
  }
}
}  // namespace

void tan(const double* a, int n, double* c, double* work) {
  tan_like(a, n, 1.0, std::tan(a[0]), c, work);
}

void tanh(const double* a, int n, double* c, double* work) {
  tan_like(a, n, -1.0, std::tanh(a[0]), c, work);
}

bool pow_int(const double* a, long k, int n, double* c, double* w1, double* w2) {
  const bool negative = k < 0;
  unsigned long m = negative ? static_cast<unsigned long>(-k) : static_cast<unsigned long>(k);
  std::copy(a, a + n + 1, w1);  // w1 = a^(2^bit)
  std::fill(c, c + n + 1, 0.0);
  c[0] = 1.0;
  while (m != 0) {
    if (m & 1UL) {
      mul(c, w1, n, w2);
      std::copy(w2, w2 + n + 1, c);
    }
    m >>= 1;
    if (m != 0) {
      mul(w1, w1, n, w2);
      std::copy(w2, w2 + n + 1, w1);
    }
  }
  if (!negative) return true;
  std::fill(w1, w1 + n + 1, 0.0);
  w1[0] = 1.0;
  if (!div(w1, c, n, w2)) return false;
  std::copy(w2, w2 + n + 1, c);
  return true;
}

bool pow_real(const double* a, double r, int n, double* c) {
  if (!(a[0] > 0.0)) return false;
  c[0] = std::pow(a[0], r);
  for (int k = 1; k <= n; ++k) {
    double s = 0.0;
    for (int j = 1; j <= k; ++j) s += (r * j - (k - j)) * a[j] * c[k - j];
    c[k] = s / (k * a[0]);
  }
  return true;
}

void to_derivatives(const double* c, int n, double* d) {
  double f = 1.0;
  for (int k = 0; k <= n; ++k) {
    if (k > 1) f *= k;
    d[k] = c[k] * f;
  }
}

void from_derivatives(const double* d, int n, double* c) {
  double f = 1.0;
  for (int k = 0; k <= n; ++k) {
    if (k > 1) f *= k;
    c[k] = d[k] / f;
  }
}

}  // namespace taylor

// ---------------------------------------------------------------------------------------
// Parser: recursive descent to a small tree, constant folding, then postfix code.
// ---------------------------------------------------------------------------------------
namespace {

enum class NodeKind {
  kConst, kT, kNeg, kAdd, kSub, kMul, kDiv, kPow,
  kSin, kCos, kTan, kExp, kLog, kSqrt, kTanh,
};

struct Node {
  NodeKind kind = NodeKind::kConst;
  double value = 0.0;
  int lhs = -1, rhs = -1;  // children (lhs only for unary nodes)
  int column = 0;
};

struct FunctionName {
  std::string_view name;
  NodeKind kind;
};
constexpr std::array<FunctionName, 7> kFunctions{{
    {"sin", NodeKind::kSin}, {"cos", NodeKind::kCos}, {"tan", NodeKind::kTan},
    {"exp", NodeKind::kExp}, {"log", NodeKind::kLog}, {"sqrt", NodeKind::kSqrt},
    {"tanh", NodeKind::kTanh},
}};
constexpr const char* kKnownFunctions = "sin cos tan exp log sqrt tanh";
constexpr int kMaxNesting = 200;  // recursion guard of the parser

bool is_ident_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool is_ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

std::string fmt_double(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 6);
  return std::string(buf, res.ptr);
}

class Parser {
 public:
  explicit Parser(std::string_view s) : s_(s) {}

  // Returns the root index, or -1 with error() set.
  int parse() {
    skip_ws();
    if (pos_ >= s_.size()) {
      fail("empty expression; expected a number, 't', 'pi', a function or '('");
      return -1;
    }
    const int root = parse_expr();
    if (root < 0) return -1;
    skip_ws();
    if (pos_ < s_.size()) {
      fail("unexpected " + found() + " at column " + col() +
           " after a complete expression; expected an operator (+ - * / ^) or the end");
      return -1;
    }
    return root;
  }
  const std::string& error() const { return error_; }
  std::vector<Node>& nodes() { return nodes_; }

 private:
  void skip_ws() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  std::string col() const { return std::to_string(pos_ + 1); }
  int column() const { return static_cast<int>(pos_) + 1; }
  void fail(std::string msg) {
    if (error_.empty()) error_ = std::move(msg);
  }
  // Description of the token at pos_ for messages.
  std::string found() const {
    if (pos_ >= s_.size()) return "end of expression";
    size_t end = pos_ + 1;
    if (is_ident_start(s_[pos_])) {
      while (end < s_.size() && is_ident_char(s_[end])) ++end;
    } else if (is_digit(s_[pos_]) || s_[pos_] == '.') {
      while (end < s_.size() && (is_digit(s_[end]) || s_[end] == '.')) ++end;
    }
    return "'" + std::string(s_.substr(pos_, end - pos_)) + "'";
  }
  int add(Node n) {
    nodes_.push_back(n);
    return static_cast<int>(nodes_.size()) - 1;
  }
  int binary(NodeKind k, int a, int b, int column) {
    Node n;
    n.kind = k;
    n.lhs = a;
    n.rhs = b;
    n.column = column;
    return add(n);
  }

  int parse_expr() {
    if (++depth_ > kMaxNesting) {
      fail("expression nested too deeply (more than " + std::to_string(kMaxNesting) +
           " levels)");
      return -1;
    }
    int lhs = parse_term();
    while (lhs >= 0) {
      skip_ws();
      if (pos_ >= s_.size() || (s_[pos_] != '+' && s_[pos_] != '-')) break;
      const NodeKind k = s_[pos_] == '+' ? NodeKind::kAdd : NodeKind::kSub;
      const int c = column();
      ++pos_;
      const int rhs = parse_term();
      if (rhs < 0) return -1;
      lhs = binary(k, lhs, rhs, c);
    }
    --depth_;
    return lhs;
  }

  int parse_term() {
    int lhs = parse_unary();
    while (lhs >= 0) {
      skip_ws();
      if (pos_ >= s_.size() || (s_[pos_] != '*' && s_[pos_] != '/')) break;
      const NodeKind k = s_[pos_] == '*' ? NodeKind::kMul : NodeKind::kDiv;
      const int c = column();
      ++pos_;
      const int rhs = parse_unary();
      if (rhs < 0) return -1;
      lhs = binary(k, lhs, rhs, c);
    }
    return lhs;
  }

  int parse_unary() {
    skip_ws();
    if (pos_ < s_.size() && (s_[pos_] == '-' || s_[pos_] == '+')) {
      if (++depth_ > kMaxNesting) {
        fail("expression nested too deeply (more than " + std::to_string(kMaxNesting) +
             " levels)");
        return -1;
      }
      const bool minus = s_[pos_] == '-';
      const int c = column();
      ++pos_;
      const int operand = parse_unary();
      --depth_;
      if (operand < 0) return -1;
      if (!minus) return operand;
      Node n;
      n.kind = NodeKind::kNeg;
      n.lhs = operand;
      n.column = c;
      return add(n);
    }
    return parse_power();
  }

  int parse_power() {
    const int base = parse_primary();
    if (base < 0) return -1;
    skip_ws();
    if (pos_ < s_.size() && s_[pos_] == '^') {
      const int c = column();
      ++pos_;
      const int exponent = parse_unary();  // right-associative: 2^3^2 = 2^(3^2)
      if (exponent < 0) return -1;
      return binary(NodeKind::kPow, base, exponent, c);
    }
    return base;
  }

  int parse_primary() {
    skip_ws();
    if (pos_ >= s_.size()) {
      fail("unexpected end of expression at column " + col() +
           "; expected a number, 't', 'pi', a function or '('");
      return -1;
    }
    const char ch = s_[pos_];
    if (is_digit(ch) || ch == '.') return parse_number();
    if (ch == '(') {
      const int open = column();
      ++pos_;
      const int inner = parse_expr();
      if (inner < 0) return -1;
      skip_ws();
      if (pos_ >= s_.size() || s_[pos_] != ')') {
        fail("expected ')' at column " + col() + " to close the '(' at column " +
             std::to_string(open) + ", found " + found());
        return -1;
      }
      ++pos_;
      return inner;
    }
    if (is_ident_start(ch)) {
      const size_t start = pos_;
      const int c = column();
      while (pos_ < s_.size() && is_ident_char(s_[pos_])) ++pos_;
      const std::string_view name = s_.substr(start, pos_ - start);
      if (name == "t") {
        Node n;
        n.kind = NodeKind::kT;
        n.column = c;
        return add(n);
      }
      if (name == "pi") {
        Node n;
        n.value = std::numbers::pi;
        n.column = c;
        return add(n);
      }
      const auto* fn = std::find_if(kFunctions.begin(), kFunctions.end(),
                                    [&](const FunctionName& f) { return f.name == name; });
      const size_t after_name = pos_;
      skip_ws();
      const bool call = pos_ < s_.size() && s_[pos_] == '(';
      if (fn == kFunctions.end()) {
        if (call) {
          fail("unknown function '" + std::string(name) + "' at column " + std::to_string(c) +
               "; known: " + kKnownFunctions);
        } else {
          fail("unknown name '" + std::string(name) + "' at column " + std::to_string(c) +
               "; known: t, pi and the functions " + kKnownFunctions);
        }
        return -1;
      }
      if (!call) {
        pos_ = after_name;
        skip_ws();
        fail("expected '(' after function '" + std::string(name) + "' at column " + col() +
             ", found " + found());
        return -1;
      }
      const int open = column();
      ++pos_;
      const int arg = parse_expr();
      if (arg < 0) return -1;
      skip_ws();
      if (pos_ >= s_.size() || s_[pos_] != ')') {
        fail("expected ')' at column " + col() + " to close the call of '" +
             std::string(name) + "' opened at column " + std::to_string(open) + ", found " +
             found());
        return -1;
      }
      ++pos_;
      Node n;
      n.kind = fn->kind;
      n.lhs = arg;
      n.column = c;
      return add(n);
    }
    fail("expected a number, 't', 'pi', a function or '(' at column " + col() + ", found " +
         found());
    return -1;
  }

  int parse_number() {
    const size_t start = pos_;
    const int c = column();
    while (pos_ < s_.size() && is_digit(s_[pos_])) ++pos_;
    if (pos_ < s_.size() && s_[pos_] == '.') {
      ++pos_;
      while (pos_ < s_.size() && is_digit(s_[pos_])) ++pos_;
    }
    bool bad = (pos_ - start == 1 && s_[start] == '.');
    if (!bad && pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
      ++pos_;
      if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) ++pos_;
      if (pos_ >= s_.size() || !is_digit(s_[pos_])) bad = true;
      while (pos_ < s_.size() && is_digit(s_[pos_])) ++pos_;
    }
    // A number glued to a letter or a second '.' ("1.2.3", "3x") is malformed.
    if (!bad && pos_ < s_.size() && (is_ident_char(s_[pos_]) || s_[pos_] == '.')) {
      while (pos_ < s_.size() && (is_ident_char(s_[pos_]) || s_[pos_] == '.')) ++pos_;
      bad = true;
    }
    const std::string_view lexeme = s_.substr(start, pos_ - start);
    double v = 0.0;
    if (!bad) {
      const auto res = std::from_chars(lexeme.data(), lexeme.data() + lexeme.size(), v);
      bad = res.ec != std::errc() || res.ptr != lexeme.data() + lexeme.size() ||
            !std::isfinite(v);
    }
    if (bad) {
      fail("malformed number '" + std::string(lexeme) + "' at column " + std::to_string(c) +
           "; expected digits [. digits] [e [+-] digits]");
      return -1;
    }
    Node n;
    n.value = v;
    n.column = c;
    return add(n);
  }

  std::string_view s_;
  size_t pos_ = 0;
  int depth_ = 0;
  std::vector<Node> nodes_;
  std::string error_;
};

bool is_integer_exponent(double r) {
  return std::isfinite(r) && r == std::floor(r) && std::fabs(r) <= 1e9;
}

}  // namespace

// Folding and code generation; a friend of Expression.
class ExpressionCompiler {
 public:
  static std::optional<Expression> compile(std::string_view text, std::string* error) {
    Parser parser(text);
    const int root = parser.parse();
    if (root < 0) {
      if (error) *error = parser.error();
      return std::nullopt;
    }
    std::vector<Node>& nodes = parser.nodes();
    std::string fold_error;
    if (!fold(nodes, &fold_error)) {
      if (error) *error = fold_error;
      return std::nullopt;
    }
    Expression e;
    e.text_ = std::string(text);
    int depth = 0, max_depth = 0;
    emit(nodes, root, e.code_, depth, max_depth);
    if (max_depth > Expression::kMaxStack) {
      if (error) {
        *error = "expression nested too deeply: it needs " + std::to_string(max_depth) +
                 " evaluation slots, at most " + std::to_string(Expression::kMaxStack) +
                 " are available";
      }
      return std::nullopt;
    }
    return e;
  }

 private:
  using Op = Expression::Op;

  // Folds every node whose children are constants (children precede parents in `nodes`).
  static bool fold(std::vector<Node>& nodes, std::string* error) {
    for (Node& n : nodes) {
      if (n.kind == NodeKind::kConst || n.kind == NodeKind::kT) continue;
      const bool unary = n.rhs < 0;
      if (n.kind == NodeKind::kDiv && nodes[static_cast<size_t>(n.rhs)].kind == NodeKind::kConst &&
          nodes[static_cast<size_t>(n.rhs)].value == 0.0) {
        *error = "division by zero at column " + std::to_string(n.column);
        return false;
      }
      const Node& a = nodes[static_cast<size_t>(n.lhs)];
      if (a.kind != NodeKind::kConst) continue;
      if (!unary && nodes[static_cast<size_t>(n.rhs)].kind != NodeKind::kConst) continue;
      const double x = a.value;
      const double y = unary ? 0.0 : nodes[static_cast<size_t>(n.rhs)].value;
      const std::string where = " at column " + std::to_string(n.column);
      double v = 0.0;
      switch (n.kind) {
        case NodeKind::kNeg: v = -x; break;
        case NodeKind::kAdd: v = x + y; break;
        case NodeKind::kSub: v = x - y; break;
        case NodeKind::kMul: v = x * y; break;
        case NodeKind::kDiv:
          if (y == 0.0) {
            *error = "division by zero" + where;
            return false;
          }
          v = x / y;
          break;
        case NodeKind::kPow:
          if (x < 0.0 && !is_integer_exponent(y)) {
            *error = "non-integer power (" + fmt_double(y) + ") of a negative base (" +
                     fmt_double(x) + ")" + where;
            return false;
          }
          if (x == 0.0 && y < 0.0) {
            *error = "division by zero: 0 to a negative power" + where;
            return false;
          }
          v = std::pow(x, y);
          break;
        case NodeKind::kSin: v = std::sin(x); break;
        case NodeKind::kCos: v = std::cos(x); break;
        case NodeKind::kTan: v = std::tan(x); break;
        case NodeKind::kExp: v = std::exp(x); break;
        case NodeKind::kTanh: v = std::tanh(x); break;
        case NodeKind::kLog:
          if (!(x > 0.0)) {
            *error = "log of a non-positive value (" + fmt_double(x) + ")" + where;
            return false;
          }
          v = std::log(x);
          break;
        case NodeKind::kSqrt:
          if (x < 0.0) {
            *error = "sqrt of a negative value (" + fmt_double(x) + ")" + where;
            return false;
          }
          v = std::sqrt(x);
          break;
        case NodeKind::kConst:
        case NodeKind::kT:
          break;
      }
      if (!std::isfinite(v)) {
        *error = "the constant subexpression" + where + " overflows (" + fmt_double(v) + ")";
        return false;
      }
      n.kind = NodeKind::kConst;
      n.value = v;
    }
    return true;
  }

  static void push(std::vector<Expression::Instr>& code, Op op, int column, double value,
                   int delta, int& depth, int& max_depth) {
    code.push_back({op, column, value});
    depth += delta;
    max_depth = std::max(max_depth, depth);
  }

  static void emit(const std::vector<Node>& nodes, int index,
                   std::vector<Expression::Instr>& code, int& depth, int& max_depth) {
    const Node& n = nodes[static_cast<size_t>(index)];
    switch (n.kind) {
      case NodeKind::kConst:
        push(code, Op::kConst, n.column, n.value, +1, depth, max_depth);
        return;
      case NodeKind::kT:
        push(code, Op::kT, n.column, 0.0, +1, depth, max_depth);
        return;
      default:
        break;
    }
    if (n.rhs < 0) {  // unary: operand is not constant (else it was folded)
      emit(nodes, n.lhs, code, depth, max_depth);
      Op op = Op::kNeg;
      switch (n.kind) {
        case NodeKind::kNeg: op = Op::kNeg; break;
        case NodeKind::kSin: op = Op::kSin; break;
        case NodeKind::kCos: op = Op::kCos; break;
        case NodeKind::kTan: op = Op::kTan; break;
        case NodeKind::kExp: op = Op::kExp; break;
        case NodeKind::kLog: op = Op::kLog; break;
        case NodeKind::kSqrt: op = Op::kSqrt; break;
        case NodeKind::kTanh: op = Op::kTanh; break;
        default: break;
      }
      push(code, op, n.column, 0.0, 0, depth, max_depth);
      return;
    }
    const Node& a = nodes[static_cast<size_t>(n.lhs)];
    const Node& b = nodes[static_cast<size_t>(n.rhs)];
    const bool a_const = a.kind == NodeKind::kConst;
    const bool b_const = b.kind == NodeKind::kConst;
    // One constant operand: a single instruction on the other operand's series.
    if (a_const || b_const) {
      const int other = a_const ? n.rhs : n.lhs;
      const double c = a_const ? a.value : b.value;
      Op op = Op::kAddConst;
      double value = c;
      bool general = false;  // needs both operands on the stack
      switch (n.kind) {
        case NodeKind::kAdd: op = Op::kAddConst; break;
        case NodeKind::kSub:
          if (a_const) {
            op = Op::kConstSub;
          } else {
            op = Op::kAddConst;
            value = -c;
          }
          break;
        case NodeKind::kMul: op = Op::kMulConst; break;
        case NodeKind::kDiv: op = a_const ? Op::kConstDiv : Op::kDivConst; break;
        case NodeKind::kPow:
          if (b_const) {
            op = is_integer_exponent(c) ? Op::kPowInt : Op::kPowReal;
          } else {
            general = true;  // c^y = exp(y log c), evaluated generally
          }
          break;
        default: break;
      }
      if (!general) {
        emit(nodes, other, code, depth, max_depth);
        push(code, op, n.column, value, 0, depth, max_depth);
        return;
      }
    }
    emit(nodes, n.lhs, code, depth, max_depth);
    emit(nodes, n.rhs, code, depth, max_depth);
    Op op = Op::kAdd;
    switch (n.kind) {
      case NodeKind::kAdd: op = Op::kAdd; break;
      case NodeKind::kSub: op = Op::kSub; break;
      case NodeKind::kMul: op = Op::kMul; break;
      case NodeKind::kDiv: op = Op::kDiv; break;
      case NodeKind::kPow: op = Op::kPow; break;
      default: break;
    }
    push(code, op, n.column, 0.0, -1, depth, max_depth);
  }
};

std::optional<Expression> Expression::parse(std::string_view text, std::string* error) {
  return ExpressionCompiler::compile(text, error);
}

bool Expression::is_constant() const {
  return code_.size() == 1 && code_[0].op == Op::kConst;
}

Expression::EvalStatus Expression::eval(double t, int order, double* out) const {
  const EvalStatus status = eval_taylor(t, order, out);
  if (status.ok()) taylor::to_derivatives(out, order, out);
  return status;
}

Expression::EvalStatus Expression::eval_taylor(double t, int order, double* out) const {
  if (order < 0 || order > kMaxOrder) {
    return {Fault::kOrderOutOfRange, 0, static_cast<double>(order)};
  }
  // Fast pass on sparse series without per-operation finiteness checks; an overflow shows in
  // the result, and a second, checking pass of the general interpreter then finds the
  // operation that produced it.
  const EvalStatus status = run_sparse(t, order, out);
  if (!status.ok()) return status;
  for (int k = 0; k <= order; ++k) {
    if (!std::isfinite(out[k])) {
      const double bad = out[k];
      const EvalStatus located = run(t, order, out, true);
      return located.ok() ? EvalStatus{Fault::kNonFinite, 0, bad} : located;
    }
  }
  return status;
}

Expression::EvalStatus Expression::eval_taylor_straightforward(double t, int order,
                                                               double* out) const {
  if (order < 0 || order > kMaxOrder) {
    return {Fault::kOrderOutOfRange, 0, static_cast<double>(order)};
  }
  // Fast pass without per-operation finiteness checks; an overflow shows in the result, and
  // a second, checking pass then finds the operation that produced it.
  const EvalStatus status = run(t, order, out, false);
  if (!status.ok()) return status;
  for (int k = 0; k <= order; ++k) {
    if (!std::isfinite(out[k])) {
      const double bad = out[k];
      const EvalStatus located = run(t, order, out, true);
      return located.ok() ? EvalStatus{Fault::kNonFinite, 0, bad} : located;
    }
  }
  return status;
}

Expression::EvalStatus Expression::run(double t, int order, double* out, bool locate) const {
  constexpr int W = kMaxOrder + 1;
  // Evaluation slots plus three temporaries for operations that need them; one contiguous
  // block on the stack (no heap).
  constexpr int kTemps = 3;
  std::array<std::array<double, W>, kMaxStack + kTemps> slot;
  double* const t0 = slot[kMaxStack].data();
  double* const t1 = slot[kMaxStack + 1].data();
  double* const t2 = slot[kMaxStack + 2].data();
  const int n = order;
  int sp = 0;  // number of occupied slots
  auto fault = [](Fault f, int column, double arg) { return EvalStatus{f, column, arg}; };
  for (const Instr& in : code_) {
    switch (in.op) {
      case Op::kConst: {
        double* r = slot[static_cast<size_t>(sp++)].data();
        r[0] = in.value;
        std::fill(r + 1, r + n + 1, 0.0);
        break;
      }
      case Op::kT: {
        double* r = slot[static_cast<size_t>(sp++)].data();
        r[0] = t;
        std::fill(r + 1, r + n + 1, 0.0);
        if (n >= 1) r[1] = 1.0;
        break;
      }
      case Op::kNeg: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        for (int k = 0; k <= n; ++k) a[k] = -a[k];
        break;
      }
      case Op::kAdd:
      case Op::kSub: {
        double* a = slot[static_cast<size_t>(sp - 2)].data();
        const double* b = slot[static_cast<size_t>(sp - 1)].data();
        const double s = in.op == Op::kAdd ? 1.0 : -1.0;
        for (int k = 0; k <= n; ++k) a[k] += s * b[k];
        --sp;
        break;
      }
      case Op::kMul:
      case Op::kDiv:
      case Op::kPow: {
        double* a = slot[static_cast<size_t>(sp - 2)].data();
        const double* b = slot[static_cast<size_t>(sp - 1)].data();
        if (in.op == Op::kMul) {
          taylor::mul(a, b, n, t0);
        } else if (in.op == Op::kDiv) {
          if (!taylor::div(a, b, n, t0)) return fault(Fault::kDivisionByZero, in.column, b[0]);
        } else {
          // Eq.: a^b = exp(b log a), defined for a > 0.
          if (!taylor::log(a, n, t1)) return fault(Fault::kPowNonPositiveBase, in.column, a[0]);
          taylor::mul(t1, b, n, t2);
          taylor::exp(t2, n, t0);
        }
        std::copy(t0, t0 + n + 1, a);
        --sp;
        break;
      }
      case Op::kAddConst: {
        slot[static_cast<size_t>(sp - 1)][0] += in.value;
        break;
      }
      case Op::kConstSub: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        for (int k = 0; k <= n; ++k) a[k] = -a[k];
        a[0] += in.value;
        break;
      }
      case Op::kMulConst: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        for (int k = 0; k <= n; ++k) a[k] *= in.value;
        break;
      }
      case Op::kDivConst: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        for (int k = 0; k <= n; ++k) a[k] /= in.value;
        break;
      }
      case Op::kConstDiv: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        std::fill(t1, t1 + n + 1, 0.0);
        t1[0] = in.value;
        if (!taylor::div(t1, a, n, t0)) return fault(Fault::kDivisionByZero, in.column, a[0]);
        std::copy(t0, t0 + n + 1, a);
        break;
      }
      case Op::kPowInt: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (!taylor::pow_int(a, static_cast<long>(in.value), n, t0, t1, t2)) {
          return fault(Fault::kDivisionByZero, in.column, a[0]);
        }
        std::copy(t0, t0 + n + 1, a);
        break;
      }
      case Op::kPowReal: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (a[0] < 0.0) return fault(Fault::kPowNegativeBase, in.column, a[0]);
        if (a[0] == 0.0) {
          // 0^r, r not an integer: the value is 0 (r > 0); its derivatives are not finite.
          if (n >= 1 || in.value < 0.0) return fault(Fault::kPowZeroBase, in.column, a[0]);
          a[0] = 0.0;
          break;
        }
        taylor::pow_real(a, in.value, n, t0);
        std::copy(t0, t0 + n + 1, a);
        break;
      }
      case Op::kSin:
      case Op::kCos: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (n == 0) {
          // The value alone (e.g. the formation filter's derivative): one libm call, the
          // same one taylor::sincos makes for this coefficient (docs/benchmarks.md).
          a[0] = in.op == Op::kSin ? std::sin(a[0]) : std::cos(a[0]);
          break;
        }
        taylor::sincos(a, n, t0, t1);
        const double* r = in.op == Op::kSin ? t0 : t1;
        std::copy(r, r + n + 1, a);
        break;
      }
      case Op::kTan:
      case Op::kTanh: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (in.op == Op::kTan) {
          taylor::tan(a, n, t0, t1);
        } else {
          taylor::tanh(a, n, t0, t1);
        }
        std::copy(t0, t0 + n + 1, a);
        break;
      }
      case Op::kExp: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        taylor::exp(a, n, t0);
        std::copy(t0, t0 + n + 1, a);
        break;
      }
      case Op::kLog: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (!taylor::log(a, n, t0)) return fault(Fault::kLogNonPositive, in.column, a[0]);
        std::copy(t0, t0 + n + 1, a);
        break;
      }
      case Op::kSqrt: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (!taylor::sqrt(a, n, t0)) {
          return fault(a[0] < 0.0 ? Fault::kSqrtNegative : Fault::kSqrtZero, in.column, a[0]);
        }
        std::copy(t0, t0 + n + 1, a);
        break;
      }
    }
    if (locate) {
      const double* top = slot[static_cast<size_t>(sp - 1)].data();
      for (int k = 0; k <= n; ++k) {
        if (!std::isfinite(top[k])) return fault(Fault::kNonFinite, in.column, top[k]);
      }
    }
  }
  std::copy(slot[0].data(), slot[0].data() + n + 1, out);
  return {};
}

// run() on sparse series (docs/benchmarks.md): slot s holds its coefficients 0..len[s] - 1, the
// rest being exactly zero and never read (a constant has length 1, t and every affine function of
// t length 2). Each operation applies run()'s recurrence with the zero terms left out, in
// the same order, so every coefficient is run()'s to the last bit (up to the sign of a zero);
// an operation without a sparse form pads its operands with zeros to the full order and
// calls the same cotrans::taylor function as run(). The domain checks are run()'s, on the
// same values.
Expression::EvalStatus Expression::run_sparse(double t, int order, double* out) const {
  constexpr int W = kMaxOrder + 1;
  constexpr int kTemps = 3;
  std::array<std::array<double, W>, kMaxStack + kTemps> slot;
  std::array<int, kMaxStack> len;
  double* const t0 = slot[kMaxStack].data();
  double* const t1 = slot[kMaxStack + 1].data();
  double* const t2 = slot[kMaxStack + 2].data();
  if (order == 0) return run_value(t, out);
  const int n = order;
  const int full = n + 1;
  int sp = 0;  // number of occupied slots
  auto fault = [](Fault f, int column, double arg) { return EvalStatus{f, column, arg}; };
  // Pads slot s with zeros to the full order (for the operations without a sparse form).
  auto pad = [&](int s) {
    double* a = slot[static_cast<size_t>(s)].data();
    int& l = len[static_cast<size_t>(s)];
    std::fill(a + l, a + full, 0.0);
    l = full;
  };
  for (const Instr& in : code_) {
    switch (in.op) {
      case Op::kConst: {
        slot[static_cast<size_t>(sp)][0] = in.value;
        len[static_cast<size_t>(sp++)] = 1;
        break;
      }
      case Op::kT: {
        double* r = slot[static_cast<size_t>(sp)].data();
        r[0] = t;
        if (n >= 1) r[1] = 1.0;
        len[static_cast<size_t>(sp++)] = std::min(n, 1) + 1;
        break;
      }
      case Op::kNeg: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        const int l = len[static_cast<size_t>(sp - 1)];
        for (int k = 0; k < l; ++k) a[k] = -a[k];
        break;
      }
      case Op::kAdd:
      case Op::kSub: {
        double* a = slot[static_cast<size_t>(sp - 2)].data();
        const double* b = slot[static_cast<size_t>(sp - 1)].data();
        int& la = len[static_cast<size_t>(sp - 2)];
        const int lb = len[static_cast<size_t>(sp - 1)];
        const double s = in.op == Op::kAdd ? 1.0 : -1.0;
        const int lm = std::min(la, lb);
        for (int k = 0; k < lm; ++k) a[k] += s * b[k];
        for (int k = la; k < lb; ++k) a[k] = 0.0 + s * b[k];
        la = std::max(la, lb);
        --sp;
        break;
      }
      case Op::kMul: {
        double* a = slot[static_cast<size_t>(sp - 2)].data();
        const double* b = slot[static_cast<size_t>(sp - 1)].data();
        int& la = len[static_cast<size_t>(sp - 2)];
        const int lb = len[static_cast<size_t>(sp - 1)];
        const int lc = std::min(la + lb - 1, full);
        // Cauchy product over the nonzero terms: j < la, k - j < lb (taylor::mul's order).
        for (int k = 0; k < lc; ++k) {
          double sum = 0.0;
          const int j1 = std::min(k, la - 1);
          for (int j = std::max(0, k - lb + 1); j <= j1; ++j) sum += a[j] * b[k - j];
          t0[k] = sum;
        }
        std::copy(t0, t0 + lc, a);
        la = lc;
        --sp;
        break;
      }
      case Op::kDiv:
      case Op::kPow: {
        pad(sp - 2);
        pad(sp - 1);
        double* a = slot[static_cast<size_t>(sp - 2)].data();
        const double* b = slot[static_cast<size_t>(sp - 1)].data();
        if (in.op == Op::kDiv) {
          if (!taylor::div(a, b, n, t0)) return fault(Fault::kDivisionByZero, in.column, b[0]);
        } else {
          // Eq.: a^b = exp(b log a), defined for a > 0.
          if (!taylor::log(a, n, t1)) return fault(Fault::kPowNonPositiveBase, in.column, a[0]);
          taylor::mul(t1, b, n, t2);
          taylor::exp(t2, n, t0);
        }
        std::copy(t0, t0 + full, a);
        --sp;
        break;
      }
      case Op::kAddConst: {
        slot[static_cast<size_t>(sp - 1)][0] += in.value;
        break;
      }
      case Op::kConstSub: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        const int l = len[static_cast<size_t>(sp - 1)];
        for (int k = 0; k < l; ++k) a[k] = -a[k];
        a[0] += in.value;
        break;
      }
      case Op::kMulConst: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        const int l = len[static_cast<size_t>(sp - 1)];
        for (int k = 0; k < l; ++k) a[k] *= in.value;
        break;
      }
      case Op::kDivConst: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        const int l = len[static_cast<size_t>(sp - 1)];
        for (int k = 0; k < l; ++k) a[k] /= in.value;
        break;
      }
      case Op::kConstDiv: {
        pad(sp - 1);
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        std::fill(t1, t1 + full, 0.0);
        t1[0] = in.value;
        if (!taylor::div(t1, a, n, t0)) return fault(Fault::kDivisionByZero, in.column, a[0]);
        std::copy(t0, t0 + full, a);
        break;
      }
      case Op::kPowInt: {
        pad(sp - 1);
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (!taylor::pow_int(a, static_cast<long>(in.value), n, t0, t1, t2)) {
          return fault(Fault::kDivisionByZero, in.column, a[0]);
        }
        std::copy(t0, t0 + full, a);
        break;
      }
      case Op::kPowReal: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (a[0] < 0.0) return fault(Fault::kPowNegativeBase, in.column, a[0]);
        if (a[0] == 0.0) {
          if (n >= 1 || in.value < 0.0) return fault(Fault::kPowZeroBase, in.column, a[0]);
          a[0] = 0.0;
          break;
        }
        pad(sp - 1);
        taylor::pow_real(a, in.value, n, t0);
        std::copy(t0, t0 + full, a);
        break;
      }
      case Op::kSin:
      case Op::kCos: {
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        int& l = len[static_cast<size_t>(sp - 1)];
        if (n == 0) {
          a[0] = in.op == Op::kSin ? std::sin(a[0]) : std::cos(a[0]);
          break;
        }
        if (l == 2) {
          // Affine argument a0 + a1 dt: taylor::sincos's sums keep their one term j = 1,
          // s_k = a1 c_(k-1) / k, c_k = -a1 s_(k-1) / k.
          const double a1 = a[1];
          sin_cos(a[0], &t0[0], &t1[0]);
          for (int k = 1; k <= n; ++k) {
            const double ss = a1 * t1[k - 1], cc = a1 * t0[k - 1];
            t0[k] = ss / k;
            t1[k] = -cc / k;
          }
        } else {
          pad(sp - 1);
          taylor::sincos(a, n, t0, t1);
        }
        const double* r = in.op == Op::kSin ? t0 : t1;
        std::copy(r, r + full, a);
        l = full;
        break;
      }
      case Op::kTan:
      case Op::kTanh: {
        pad(sp - 1);
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (in.op == Op::kTan) {
          taylor::tan(a, n, t0, t1);
        } else {
          taylor::tanh(a, n, t0, t1);
        }
        std::copy(t0, t0 + full, a);
        break;
      }
      case Op::kExp: {
        pad(sp - 1);
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        taylor::exp(a, n, t0);
        std::copy(t0, t0 + full, a);
        break;
      }
      case Op::kLog: {
        pad(sp - 1);
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (!taylor::log(a, n, t0)) return fault(Fault::kLogNonPositive, in.column, a[0]);
        std::copy(t0, t0 + full, a);
        break;
      }
      case Op::kSqrt: {
        pad(sp - 1);
        double* a = slot[static_cast<size_t>(sp - 1)].data();
        if (!taylor::sqrt(a, n, t0)) {
          return fault(a[0] < 0.0 ? Fault::kSqrtNegative : Fault::kSqrtZero, in.column, a[0]);
        }
        std::copy(t0, t0 + full, a);
        break;
      }
    }
  }
  const int l = len[0];
  std::copy(slot[0].data(), slot[0].data() + l, out);
  std::fill(out + l, out + full, 0.0);
  return {};
}

// run() at order 0, each operation the arithmetic its cotrans::taylor function does on the
// first coefficient (a quotient a * (1 / b), a^b = exp(log(a) b), an integer power by the
// same repeated squaring), with run()'s domain checks.
Expression::EvalStatus Expression::run_value(double t, double* out) const {
  std::array<double, kMaxStack> v;
  int sp = 0;
  auto fault = [](Fault f, int column, double arg) { return EvalStatus{f, column, arg}; };
  for (const Instr& in : code_) {
    double& a = v[static_cast<size_t>(sp > 0 ? sp - 1 : 0)];
    switch (in.op) {
      case Op::kConst: v[static_cast<size_t>(sp++)] = in.value; break;
      case Op::kT: v[static_cast<size_t>(sp++)] = t; break;
      case Op::kNeg: a = -a; break;
      case Op::kAdd:
      case Op::kSub:
      case Op::kMul:
      case Op::kDiv:
      case Op::kPow: {
        double& x = v[static_cast<size_t>(sp - 2)];
        const double y = a;
        --sp;
        if (in.op == Op::kAdd) {
          x += y;
        } else if (in.op == Op::kSub) {
          x += -1.0 * y;
        } else if (in.op == Op::kMul) {
          x = 0.0 + x * y;
        } else if (in.op == Op::kDiv) {
          if (y == 0.0) return fault(Fault::kDivisionByZero, in.column, y);
          x = x * (1.0 / y);
        } else {
          if (!(x > 0.0)) return fault(Fault::kPowNonPositiveBase, in.column, x);
          x = std::exp(0.0 + std::log(x) * y);
        }
        break;
      }
      case Op::kAddConst: a += in.value; break;
      case Op::kConstSub:
        a = -a;
        a += in.value;
        break;
      case Op::kMulConst: a *= in.value; break;
      case Op::kDivConst: a /= in.value; break;
      case Op::kConstDiv:
        if (a == 0.0) return fault(Fault::kDivisionByZero, in.column, a);
        a = in.value * (1.0 / a);
        break;
      case Op::kPowInt: {
        const long k = static_cast<long>(in.value);
        unsigned long m = k < 0 ? static_cast<unsigned long>(-k) : static_cast<unsigned long>(k);
        double w = a, c = 1.0;
        while (m != 0) {
          if (m & 1UL) c = 0.0 + c * w;
          m >>= 1;
          if (m != 0) w = 0.0 + w * w;
        }
        if (k < 0) {
          if (c == 0.0) return fault(Fault::kDivisionByZero, in.column, a);
          c = 1.0 * (1.0 / c);
        }
        a = c;
        break;
      }
      case Op::kPowReal:
        if (a < 0.0) return fault(Fault::kPowNegativeBase, in.column, a);
        if (a == 0.0) {
          if (in.value < 0.0) return fault(Fault::kPowZeroBase, in.column, a);
          a = 0.0;
          break;
        }
        a = std::pow(a, in.value);
        break;
      case Op::kSin: a = std::sin(a); break;
      case Op::kCos: a = std::cos(a); break;
      case Op::kTan: a = std::tan(a); break;
      case Op::kTanh: a = std::tanh(a); break;
      case Op::kExp: a = std::exp(a); break;
      case Op::kLog:
        if (!(a > 0.0)) return fault(Fault::kLogNonPositive, in.column, a);
        a = std::log(a);
        break;
      case Op::kSqrt:
        if (a < 0.0) return fault(Fault::kSqrtNegative, in.column, a);
        a = std::sqrt(a);
        break;
    }
  }
  out[0] = v[0];
  return {};
}

const char* fault_name(Expression::Fault fault) {
  using F = Expression::Fault;
  switch (fault) {
    case F::kNone: return "no fault";
    case F::kDivisionByZero: return "division by zero";
    case F::kLogNonPositive: return "log of a non-positive value";
    case F::kSqrtNegative: return "sqrt of a negative value";
    case F::kSqrtZero: return "sqrt at 0 (its derivatives are infinite)";
    case F::kPowNegativeBase: return "non-integer power of a negative base";
    case F::kPowZeroBase: return "non-integer power of 0 (its derivatives are infinite)";
    case F::kPowNonPositiveBase:
      return "power with a time-varying exponent of a non-positive base";
    case F::kNonFinite: return "non-finite result (overflow)";
    case F::kOrderOutOfRange: return "derivative order out of range";
  }
  return "unknown fault";
}

std::string Expression::describe(const EvalStatus& status) const {
  if (status.ok()) return "ok";
  std::string msg = fault_name(status.fault);
  msg += " (" + fmt_double(status.argument) + ")";
  if (status.fault == Fault::kOrderOutOfRange) {
    return msg + "; at most " + std::to_string(kMaxOrder) + " derivatives are available";
  }
  return msg + " at column " + std::to_string(status.column) + " of '" + text_ + "'";
}

}  // namespace cotrans
