#pragma once
// Expressions of time t, parsed once and evaluated with exact time derivatives.
//
// Grammar (whitespace ignored):
//   expr    := term (('+' | '-') term)*
//   term    := unary (('*' | '/') unary)*
//   unary   := ('-' | '+') unary | power
//   power   := primary ('^' unary)?          right-associative, binds tighter than unary
//                                            minus: -t^2 = -(t^2), 2^-t = 2^(-t), 2^3^2 = 2^9
//   primary := number | 't' | 'pi' | function '(' expr ')' | '(' expr ')'
//   number  := digits ['.' digits] [('e' | 'E') ['+' | '-'] digits]   (also '.5')
//   function: sin cos tan exp log sqrt tanh
//
// Evaluation is forward-mode Taylor arithmetic: every value on the evaluation stack is the
// truncated Taylor series of a subexpression about t, a[k] = f^(k)(t) / k!, k = 0..order, and
// every operation applies the standard recurrence for its series (products by the Cauchy
// product, exp/log/sin/cos/tan/tanh/sqrt/powers by the recurrences their derivatives imply).
// The derivatives are exact up to rounding, to any order up to kMaxOrder chosen at run time.
// A hand-written series type was chosen over Boost's autodiff fvar<double, K>: the order is
// a run-time argument (the laws' needs differ between variants), integer powers of negative
// bases and domain faults need explicit handling that fvar does not report, and the flat
// instruction list runs on a fixed-size stack buffer with no allocation at all.
//
// Domain faults (division by zero, log of a non-positive value, sqrt of a negative value,
// non-integer powers of negative bases, overflow) are never silent: eval() returns a status
// that names the fault, the column of the operation in the text and the offending value.
// Constant subexpressions are folded at parse time, so a constant fault ("log(-1)") is a
// parse error.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cotrans {

/// Truncated Taylor series arithmetic on raw coefficient arrays, shared by the expression
/// evaluator and by code that composes reference jets (formation, rotation of r_i).
/// Convention: a[k] = f^(k)(t) / k!, k = 0..n (n = highest order). Outputs must not alias
/// inputs unless stated. Functions returning bool return false on a domain fault and then
/// leave the output unspecified.
namespace taylor {

/// c = a * b (Cauchy product).
void mul(const double* a, const double* b, int n, double* c);
/// c = a / b; false when b[0] == 0.
bool div(const double* a, const double* b, int n, double* c);
/// c = exp(a).
void exp(const double* a, int n, double* c);
/// c = log(a); false when a[0] <= 0.
bool log(const double* a, int n, double* c);
/// s = sin(a), c = cos(a), computed together.
void sincos(const double* a, int n, double* s, double* c);
/// c = sqrt(a); false when a[0] < 0, or a[0] == 0 and n >= 1 (no finite derivative).
bool sqrt(const double* a, int n, double* c);
/// c = tan(a); work holds n + 1 doubles (the series of 1 + c^2).
void tan(const double* a, int n, double* c, double* work);
/// c = tanh(a); work holds n + 1 doubles (the series of 1 - c^2).
void tanh(const double* a, int n, double* c, double* work);
/// c = a^k for an integer k by repeated squaring (exact for any sign of a[0]); w1, w2 hold
/// n + 1 doubles each. false when k < 0 and a[0] == 0.
bool pow_int(const double* a, long k, int n, double* c, double* w1, double* w2);
/// c = a^r for a real r (a[0] > 0), by the recurrence of c' a = r c a'. false when a[0] <= 0.
bool pow_real(const double* a, double r, int n, double* c);
/// d[k] = k! c[k]: Taylor coefficients to derivatives (in place allowed).
void to_derivatives(const double* c, int n, double* d);
/// c[k] = d[k] / k!: derivatives to Taylor coefficients (in place allowed).
void from_derivatives(const double* d, int n, double* c);

}  // namespace taylor

/// A parsed expression of t. Immutable after parse(); eval() is const, allocation-free and
/// thread-safe.
class Expression {
 public:
  static constexpr int kMaxOrder = 16;  ///< highest derivative eval() can produce
  static constexpr int kMaxStack = 32;  ///< evaluation slots; deeper nesting is a parse error

  enum class Fault {
    kNone,
    kDivisionByZero,       ///< x / y with y == 0
    kLogNonPositive,       ///< log(x), x <= 0
    kSqrtNegative,         ///< sqrt(x), x < 0
    kSqrtZero,             ///< sqrt(x), x == 0, with a derivative requested (it is infinite)
    kPowNegativeBase,      ///< x^r, x < 0, r constant and not an integer
    kPowZeroBase,          ///< x^r, x == 0, r constant, not an integer, derivatives requested
    kPowNonPositiveBase,   ///< x^y with y depending on t needs x > 0 (evaluated as exp(y log x))
    kNonFinite,            ///< an operation overflowed (exp(800), tan at its pole, ...)
    kOrderOutOfRange,      ///< order < 0 or > kMaxOrder
  };

  /// Outcome of one evaluation; ok() or a fault with where it happened.
  struct EvalStatus {
    Fault fault = Fault::kNone;
    int column = 0;         ///< 1-based column of the failing operation in text()
    double argument = 0.0;  ///< the offending operand value (e.g. the argument of log)
    bool ok() const { return fault == Fault::kNone; }
  };

  /// Parses and compiles `text`. On failure returns nothing and, if error != nullptr, sets a
  /// message naming the column and what was expected, e.g.
  /// "unknown function 'sine' at column 5; known: sin cos tan exp log sqrt tanh".
  static std::optional<Expression> parse(std::string_view text, std::string* error);

  /// out[k] = d^k f / dt^k at t, k = 0..order (out holds order + 1 doubles).
  /// On a fault out is unspecified and the status says why.
  EvalStatus eval(double t, int order, double* out) const;
  /// Same, as Taylor coefficients out[k] = f^(k)(t) / k!.
  EvalStatus eval_taylor(double t, int order, double* out) const;
  /// The source text as given to parse().
  const std::string& text() const { return text_; }
  /// True when the expression does not depend on t (it was folded to one constant).
  bool is_constant() const;
  /// Human-readable message for a failed status, e.g.
  /// "log of a non-positive value (-0.5) at column 1 of 'log(t - 1)'".
  std::string describe(const EvalStatus& status) const;

 private:
  enum class Op : unsigned char {
    kConst, kT, kNeg, kAdd, kSub, kMul, kDiv,
    kAddConst, kConstSub, kMulConst, kDivConst, kConstDiv,
    kPowInt, kPowReal, kPow,
    kSin, kCos, kTan, kExp, kLog, kSqrt, kTanh,
  };
  struct Instr {
    Op op;
    int column;    ///< 1-based column of the operator or function in text_
    double value;  ///< constant operand (kConst, k*Const, kPowInt, kPowReal)
  };
  Expression() = default;
  // The interpreters (expression.cc): the series one, and the value one for order 0.
  friend struct ExpressionRun;

  std::string text_;
  std::vector<Instr> code_;  ///< postfix program
  friend class ExpressionCompiler;
};

/// Message for a fault without the column/text context ("division by zero").
const char* fault_name(Expression::Fault fault);

}  // namespace cotrans
