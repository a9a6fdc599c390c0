#pragma once
// One error type for the core's API: what failed (a code a program can branch on), which
// field or input is at fault (a key a person can find: "K_2i", "estimates", "meas.p_i",
// "quadrotors[2].mass"), a message saying what is wrong and, where one is known, the fix.
// Success carries no strings (no allocation). A scenario's check (ScenarioError) and the
// wind's (SpecError) are this type under the names of their contexts.
#include <string>
#include <utility>

namespace cotrans {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     ///< a parameter or input is out of its domain (names it in key)
  kSizeMismatch,        ///< a vector or matrix has the wrong size for the team
  kFailedPrecondition,  ///< the call is not allowed in this state (e.g. a step back in time)
  kOutsideConstraint,   ///< the state is outside a barrier's domain (11)-(13)
  kNumericalFailure,    ///< a non-finite result
};

/// The name of a code ("ok", "invalid argument", ...).
const char* to_string(StatusCode code);

struct Status {
  StatusCode code = StatusCode::kOk;
  std::string key;      ///< the field at fault (empty when none applies)
  std::string message;  ///< what is wrong (empty on success)
  std::string fix;      ///< what to do about it (may be empty)

  Status() = default;
  Status(StatusCode c, std::string k, std::string m, std::string f = {})
      : code(c), key(std::move(k)), message(std::move(m)), fix(std::move(f)) {}
  /// An invalid argument: the key, what is wrong, the fix.
  Status(std::string k, std::string m, std::string f)
      : Status(StatusCode::kInvalidArgument, std::move(k), std::move(m), std::move(f)) {}
  static Status Ok() { return {}; }

  bool ok() const { return code == StatusCode::kOk; }
  /// "key: message" (or the message alone; "ok" on success).
  std::string to_string() const {
    if (ok()) return "ok";
    return key.empty() ? message : key + ": " + message;
  }
};

inline const char* to_string(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid argument";
    case StatusCode::kSizeMismatch: return "size mismatch";
    case StatusCode::kFailedPrecondition: return "failed precondition";
    case StatusCode::kOutsideConstraint: return "outside a constraint";
    case StatusCode::kNumericalFailure: return "numerical failure";
  }
  return "unknown";
}

}  // namespace cotrans
