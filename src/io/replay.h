#pragma once
// Open-loop replay: recorded inputs (zero-order hold) -> states, for checking the physics.
//
//   (scenario, input table, integrator settings) => one state row per input time
//
// Input table: a column `t` (s), starting at 0 and strictly increasing, and per vehicle i
// (1-based) either F{i},taux{i},tauy{i},tauz{i} (commanded thrust before saturation [N] and
// body-frame torques [N m]) or, for rotor-level scenarios, w{i}1..w{i}4 (rotor speeds front,
// right, rear, left [rad/s]). Columns are matched by name; any other column is an error.
// Row k is held on [t_k, t_k+1); the run ends at the last time; the scenario's duration is
// ignored. Output row k is the state at t_k with row k's input applied (tensions evaluated
// there), columns replay_columns(N).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cotrans/integrate.h"
#include "cotrans/scenario.h"
#include "io/csv.h"

namespace cotrans::io {

/// t,xL,yL,zL,phiL,thetaL,psiL,vxL,vyL,vzL,wxL,wyL,wzL, then per vehicle i (1-based)
/// xi,yi,zi,phii,thetai,psii,vxi,vyi,vzi,wxi,wyi,wzi,Ti. Positions/velocities world frame,
/// ZYX Euler angles, body-frame angular velocities, T = cable tension (0 when slack).
std::vector<std::string> replay_columns(int num_uavs);

/// Fills out[0 .. 13 + 13 N) with the row of replay_columns for `state` and tensions.
void replay_row(const State& state, const Eigen::VectorXd& tension, double* out);

/// Expected input columns for a model (after `t`), in order.
std::vector<std::string> replay_input_columns(const Model& model);

/// Where each input lives in the table: column index per signal.
struct ReplayInputLayout {
  int t = -1;
  bool rotor_level = false;
  std::vector<int> F, taux, tauy, tauz;  ///< per vehicle (thrust/torque inputs)
  std::vector<int> w;                    ///< rotor inputs: 4 per vehicle, w[4 i + k]
};

/// Checks columns (missing, unknown, duplicates are caught by the reader) and times (first 0,
/// strictly increasing). The error names the file, line and column.
std::optional<CsvError> check_replay_inputs(const Model& model, const CsvTable& table,
                                            ReplayInputLayout& layout);

struct ReplayResult {
  bool ok = true;             ///< false: numerical failure, rows up to it were written
  double failure_time = 0.0;  ///< time of the last state written before the failure [s]
  std::string error;          ///< the integrator's message (time and signal)
  long rows = 0;
  IntegrationStats stats;
};

/// Runs the replay, calling `sink` with each output row (13 + 13 N values) in time order.
/// The initial state is Section V's construction (make_initial_state); velocities that would
/// stretch a cable are made consistent by resolve_cable_impulses before the first row.
/// On a numerical failure the rows before it have been delivered and ok is false.
ReplayResult run_replay(const Scenario& scenario, const IntegratorSettings& settings,
                        const CsvTable& table, const ReplayInputLayout& layout,
                        const std::function<void(const double*)>& sink);

}  // namespace cotrans::io
