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

// ---------------------------------------------------------------------------------------
// The interpreters. Two, not one: the series interpreter (any order, sparse series) and the
// value interpreter (order 0, a stack of doubles). The value interpreter is what the
// formation filter's derivative runs four times per RK4 step; at order 0 the series
// interpreter's slot bookkeeping (lengths, padding, copies out of temporaries) costs more
// than the arithmetic, so merging the two would slow the most frequent evaluation
// (docs/benchmarks.md) for no gain in clarity: the value interpreter is the series one's
// arithmetic on the first coefficient. A third, dense interpreter once located faults; the
// series interpreter now does it itself (kLocate), with the same result: a structurally
// zero coefficient is finite, and up to the first non-finite operation every other
// coefficient is the dense one's to the last bit.
// ---------------------------------------------------------------------------------------

// The series interpreter's stack: slot s holds its coefficients 0..len[s] - 1, the rest being
// exactly zero and never read (docs/benchmarks.md: a constant has length 1, t and every
// affine function of t length 2), plus three temporaries. One block on the C++ stack.
namespace {
struct SeriesStack {
  static constexpr int kW = Expression::kMaxOrder + 1;
  static constexpr int kTemps = 3;
  std::array<std::array<double, kW>, Expression::kMaxStack + kTemps> slot;
  std::array<int, Expression::kMaxStack> len;
  int sp = 0;    // number of occupied slots
  int n = 0;     // order
  int full = 1;  // n + 1 coefficients
  double* at(int s) { return slot[static_cast<size_t>(s)].data(); }
  int& len_at(int s) { return len[static_cast<size_t>(s)]; }
  double* top() { return at(sp - 1); }
  double* tmp(int k) { return slot[static_cast<size_t>(Expression::kMaxStack + k)].data(); }
  // Pads slot s with zeros to the full order (for the operations without a sparse form).
  void pad(int s) {
    std::fill(at(s) + len_at(s), at(s) + full, 0.0);
    len_at(s) = full;
  }
  // The full series in temporary 0 replaces the top slot.
  void take_t0() {
    std::copy(tmp(0), tmp(0) + full, top());
    len_at(sp - 1) = full;
  }
};
}  // namespace

struct ExpressionRun {
  using Op = Expression::Op;
  using Instr = Expression::Instr;
  using Fault = Expression::Fault;
  using EvalStatus = Expression::EvalStatus;
  static EvalStatus fault(Fault f, int column, double arg) { return EvalStatus{f, column, arg}; }

  // --- series: leaves (kConst, kT) and the operations linear in one operand ---
  static void push_const(SeriesStack& s, double v) {
    s.at(s.sp)[0] = v;
    s.len_at(s.sp++) = 1;
  }
  static void push_t(SeriesStack& s, double t) {
    double* r = s.at(s.sp);
    r[0] = t;
    if (s.n >= 1) r[1] = 1.0;
    s.len_at(s.sp++) = std::min(s.n, 1) + 1;
  }
  // kNeg, kConstSub, kMulConst, kDivConst on the top slot's nonzero terms; kAddConst.
  static void linear(SeriesStack& s, const Instr& in) {
    double* a = s.top();
    const int l = s.len_at(s.sp - 1);
    switch (in.op) {
      case Op::kNeg: for (int k = 0; k < l; ++k) a[k] = -a[k]; break;
      case Op::kAddConst: a[0] += in.value; break;
      case Op::kConstSub:
        for (int k = 0; k < l; ++k) a[k] = -a[k];
        a[0] += in.value;
        break;
      case Op::kMulConst: for (int k = 0; k < l; ++k) a[k] *= in.value; break;
      case Op::kDivConst: for (int k = 0; k < l; ++k) a[k] /= in.value; break;
      default: break;
    }
  }

  // --- series: binary operations ---
  // a +- b over the nonzero terms of both.
  static void add(SeriesStack& s, double sign) {
    double* a = s.at(s.sp - 2);
    const double* b = s.at(s.sp - 1);
    int& la = s.len_at(s.sp - 2);
    const int lb = s.len_at(s.sp - 1);
    const int lm = std::min(la, lb);
    for (int k = 0; k < lm; ++k) a[k] += sign * b[k];
    for (int k = la; k < lb; ++k) a[k] = 0.0 + sign * b[k];
    la = std::max(la, lb);
    --s.sp;
  }
  // Cauchy product over the nonzero terms: j < la, k - j < lb (taylor::mul's order).
  static void mul(SeriesStack& s) {
    double* a = s.at(s.sp - 2);
    const double* b = s.at(s.sp - 1);
    double* c = s.tmp(0);
    int& la = s.len_at(s.sp - 2);
    const int lb = s.len_at(s.sp - 1);
    const int lc = std::min(la + lb - 1, s.full);
    for (int k = 0; k < lc; ++k) {
      double sum = 0.0;
      const int j1 = std::min(k, la - 1);
      for (int j = std::max(0, k - lb + 1); j <= j1; ++j) sum += a[j] * b[k - j];
      c[k] = sum;
    }
    std::copy(c, c + lc, a);
    la = lc;
    --s.sp;
  }
  // a / b and a^b = exp(b log a) (defined for a > 0), on full series.
  static EvalStatus div_pow(SeriesStack& s, const Instr& in) {
    s.pad(s.sp - 2);
    s.pad(s.sp - 1);
    double* a = s.at(s.sp - 2);
    const double* b = s.at(s.sp - 1);
    const int n = s.n;
    if (in.op == Op::kDiv) {
      if (!taylor::div(a, b, n, s.tmp(0))) return fault(Fault::kDivisionByZero, in.column, b[0]);
    } else {
      if (!taylor::log(a, n, s.tmp(1))) return fault(Fault::kPowNonPositiveBase, in.column, a[0]);
      taylor::mul(s.tmp(1), b, n, s.tmp(2));
      taylor::exp(s.tmp(2), n, s.tmp(0));
    }
    --s.sp;
    s.take_t0();
    return {};
  }

  // --- series: c / a and the powers a^k, a^r of the top slot ---
  static EvalStatus const_div(SeriesStack& s, const Instr& in) {
    s.pad(s.sp - 1);
    double* a = s.top();
    std::fill(s.tmp(1), s.tmp(1) + s.full, 0.0);
    s.tmp(1)[0] = in.value;
    if (!taylor::div(s.tmp(1), a, s.n, s.tmp(0))) return fault(Fault::kDivisionByZero, in.column, a[0]);
    s.take_t0();
    return {};
  }
  static EvalStatus pow_int(SeriesStack& s, const Instr& in) {
    s.pad(s.sp - 1);
    double* a = s.top();
    if (!taylor::pow_int(a, static_cast<long>(in.value), s.n, s.tmp(0), s.tmp(1), s.tmp(2))) {
      return fault(Fault::kDivisionByZero, in.column, a[0]);
    }
    s.take_t0();
    return {};
  }
  static EvalStatus pow_real(SeriesStack& s, const Instr& in) {
    double* a = s.top();
    if (a[0] < 0.0) return fault(Fault::kPowNegativeBase, in.column, a[0]);
    if (a[0] == 0.0) {
      // 0^r, r not an integer: the value is 0 (r > 0); its derivatives are not finite.
      if (s.n >= 1 || in.value < 0.0) return fault(Fault::kPowZeroBase, in.column, a[0]);
      a[0] = 0.0;
      return {};
    }
    s.pad(s.sp - 1);
    taylor::pow_real(a, in.value, s.n, s.tmp(0));
    s.take_t0();
    return {};
  }

  // --- series: the elementary functions of the top slot ---
  static void sin_cos_top(SeriesStack& s, bool sine) {
    double* a = s.top();
    const int n = s.n;
    double* sn = s.tmp(0);
    double* cs = s.tmp(1);
    if (n == 0) {
      // The value alone: one libm call, the one taylor::sincos makes for this coefficient.
      a[0] = sine ? std::sin(a[0]) : std::cos(a[0]);
      return;
    }
    if (s.len_at(s.sp - 1) == 2) {
      // Affine argument a0 + a1 dt: taylor::sincos's sums keep their one term j = 1,
      // s_k = a1 c_(k-1) / k, c_k = -a1 s_(k-1) / k.
      const double a1 = a[1];
      sin_cos(a[0], &sn[0], &cs[0]);
      for (int k = 1; k <= n; ++k) {
        const double ss = a1 * cs[k - 1], cc = a1 * sn[k - 1];
        sn[k] = ss / k;
        cs[k] = -cc / k;
      }
    } else {
      s.pad(s.sp - 1);
      taylor::sincos(a, n, sn, cs);
    }
    const double* r = sine ? sn : cs;
    std::copy(r, r + s.full, a);
    s.len_at(s.sp - 1) = s.full;
  }
  // tan, tanh, exp, log, sqrt on the full series (sin and cos: sin_cos_top).
  static EvalStatus elementary(SeriesStack& s, const Instr& in) {
    if (in.op == Op::kSin || in.op == Op::kCos) {
      sin_cos_top(s, in.op == Op::kSin);
      return {};
    }
    s.pad(s.sp - 1);
    double* a = s.top();
    const int n = s.n;
    switch (in.op) {
      case Op::kTan: taylor::tan(a, n, s.tmp(0), s.tmp(1)); break;
      case Op::kTanh: taylor::tanh(a, n, s.tmp(0), s.tmp(1)); break;
      case Op::kExp: taylor::exp(a, n, s.tmp(0)); break;
      case Op::kLog:
        if (!taylor::log(a, n, s.tmp(0))) return fault(Fault::kLogNonPositive, in.column, a[0]);
        break;
      default:  // kSqrt
        if (!taylor::sqrt(a, n, s.tmp(0))) {
          return fault(a[0] < 0.0 ? Fault::kSqrtNegative : Fault::kSqrtZero, in.column, a[0]);
        }
        break;
    }
    s.take_t0();
    return {};
  }

  // One instruction on the series stack.
  static EvalStatus step(SeriesStack& s, const Instr& in, double t) {
    switch (in.op) {
      case Op::kConst: push_const(s, in.value); return {};
      case Op::kT: push_t(s, t); return {};
      case Op::kNeg: case Op::kAddConst: case Op::kConstSub: case Op::kMulConst:
      case Op::kDivConst: linear(s, in); return {};
      case Op::kAdd: add(s, 1.0); return {};
      case Op::kSub: add(s, -1.0); return {};
      case Op::kMul: mul(s); return {};
      case Op::kDiv: case Op::kPow: return div_pow(s, in);
      case Op::kConstDiv: return const_div(s, in);
      case Op::kPowInt: return pow_int(s, in);
      case Op::kPowReal: return pow_real(s, in);
      default: return elementary(s, in);  // kSin .. kTanh
    }
  }

  // The series interpreter: every value of the program as a truncated Taylor series to
  // `order`. kLocate: stop at the first operation with a non-finite result (eval_taylor()'s
  // second pass after a non-finite output); without, no finiteness checks.
  template <bool kLocate>
  static EvalStatus series(const Expression& e, double t, int order, double* out) {
    SeriesStack s;
    s.n = order;
    s.full = order + 1;
    for (const Instr& in : e.code_) {
      const EvalStatus st = step(s, in, t);
      if (!st.ok()) return st;
      if constexpr (kLocate) {
        const double* top = s.top();
        for (int k = 0; k < s.len_at(s.sp - 1); ++k) {
          if (!std::isfinite(top[k])) return fault(Fault::kNonFinite, in.column, top[k]);
        }
      }
    }
    const int l = s.len_at(0);
    std::copy(s.at(0), s.at(0) + l, out);
    std::fill(out + l, out + s.full, 0.0);
    return {};
  }

  // --- the value interpreter: each operation the arithmetic its cotrans::taylor function
  // does on the first coefficient (a quotient a * (1 / b), a^b = exp(log(a) b), an integer
  // power by the same repeated squaring), with the series interpreter's domain checks ---
  static EvalStatus value_binary(Op op, int column, double& x, double y) {
    switch (op) {
      case Op::kAdd: x += y; break;
      case Op::kSub: x += -1.0 * y; break;
      case Op::kMul: x = 0.0 + x * y; break;
      case Op::kDiv:
        if (y == 0.0) return fault(Fault::kDivisionByZero, column, y);
        x = x * (1.0 / y);
        break;
      default:  // kPow
        if (!(x > 0.0)) return fault(Fault::kPowNonPositiveBase, column, x);
        x = std::exp(0.0 + std::log(x) * y);
        break;
    }
    return {};
  }
  static EvalStatus value_pow(const Instr& in, double& a) {
    if (in.op == Op::kPowReal) {
      if (a < 0.0) return fault(Fault::kPowNegativeBase, in.column, a);
      if (a == 0.0) {
        if (in.value < 0.0) return fault(Fault::kPowZeroBase, in.column, a);
        a = 0.0;
        return {};
      }
      a = std::pow(a, in.value);
      return {};
    }
    // kPowInt, taylor::pow_int's repeated squaring.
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
    return {};
  }
  // The one-operand operations on the value a.
  static EvalStatus value_unary(const Instr& in, double& a) {
    switch (in.op) {
      case Op::kNeg: a = -a; break;
      case Op::kAddConst: a += in.value; break;
      case Op::kConstSub: a = -a; a += in.value; break;
      case Op::kMulConst: a *= in.value; break;
      case Op::kDivConst: a /= in.value; break;
      case Op::kConstDiv:
        if (a == 0.0) return fault(Fault::kDivisionByZero, in.column, a);
        a = in.value * (1.0 / a);
        break;
      case Op::kPowInt: case Op::kPowReal: return value_pow(in, a);
      case Op::kSin: a = std::sin(a); break;
      case Op::kCos: a = std::cos(a); break;
      case Op::kTan: a = std::tan(a); break;
      case Op::kTanh: a = std::tanh(a); break;
      case Op::kExp: a = std::exp(a); break;
      case Op::kLog:
        if (!(a > 0.0)) return fault(Fault::kLogNonPositive, in.column, a);
        a = std::log(a);
        break;
      default:  // kSqrt
        if (a < 0.0) return fault(Fault::kSqrtNegative, in.column, a);
        a = std::sqrt(a);
        break;
    }
    return {};
  }
  static EvalStatus value(const Expression& e, double t, double* out) {
    std::array<double, Expression::kMaxStack> v;
    int sp = 0;
    for (const Instr& in : e.code_) {
      EvalStatus st;
      switch (in.op) {
        case Op::kConst: v[static_cast<size_t>(sp++)] = in.value; break;
        case Op::kT: v[static_cast<size_t>(sp++)] = t; break;
        case Op::kAdd: case Op::kSub: case Op::kMul: case Op::kDiv: case Op::kPow:
          --sp;
          st = value_binary(in.op, in.column, v[static_cast<size_t>(sp - 1)],
                            v[static_cast<size_t>(sp)]);
          break;
        default: st = value_unary(in, v[static_cast<size_t>(sp - 1)]); break;
      }
      if (!st.ok()) return st;
    }
    out[0] = v[0];
    return {};
  }
};

Expression::EvalStatus Expression::eval_taylor(double t, int order, double* out) const {
  if (order < 0 || order > kMaxOrder) {
    return {Fault::kOrderOutOfRange, 0, static_cast<double>(order)};
  }
  // Fast pass without per-operation finiteness checks; an overflow shows in the result, and
  // a second, checking pass then finds the operation that produced it.
  const EvalStatus status =
      order == 0 ? ExpressionRun::value(*this, t, out) : ExpressionRun::series<false>(*this, t, order, out);
  if (!status.ok()) return status;
  for (int k = 0; k <= order; ++k) {
    if (!std::isfinite(out[k])) {
      const double bad = out[k];
      const EvalStatus located = ExpressionRun::series<true>(*this, t, order, out);
      return located.ok() ? EvalStatus{Fault::kNonFinite, 0, bad} : located;
    }
  }
  return status;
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
