#pragma once
// The controller as a const model and mutable data, for a loop the caller owns (a robot, an
// other simulator, examples/embed): like MuJoCo's mjModel/mjData or Drake's System/Context.
//
//   Controller      const, validated once: the parameters (resolved, one value per vehicle),
//                   what the team knows (Assumption 3) and the control period Tc.
//   ControllerData  mutable, sized once from a Controller: the adaptive estimates and the
//                   corrected variant's attitude command filters, the workspace, the output.
//   controller_step(controller, data, t, measurement, reference)
//                   one control period exactly as simulate()'s zero-order-hold loop does it:
//                   the law at t, then the estimates advanced to t + Tc.
//
//   auto c = Controller::with_defaults(ControllerVariant::kCorrected, known, 1000.0);
//   ControllerData d(*c);
//   d.reset(*c, measurement_at_0);
//   for (...) {
//     if (Status s = controller_step(*c, d, t, meas, ref); !s.ok()) { ... s.key, s.message }
//     apply(d.output.F, d.output.tau);  // hold them for Tc
//   }
//
// No heap allocation in controller_step on success (a test proves it); sizes are checked on
// every call (cheap) and a failure is a Status naming the input at fault.
#include <optional>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/reference.h"
#include "cotrans/status.h"

namespace cotrans {

class Controller {
 public:
  /// Validates and resolves `params` (NaN rho_hat_mi0 -> m_i, one value -> one per vehicle)
  /// for the team `known` at `control_rate` [Hz]. Nothing on failure, with the cause in
  /// *status (its key names the field: "K_2i", "known.m_i", "control_rate", ...).
  static std::optional<Controller> create(ControllerParams params, const ControllerModel& known,
                                          double control_rate, Status* status = nullptr);
  /// The same from the variant's defaults (default_params: the one place they are written).
  static std::optional<Controller> with_defaults(ControllerVariant variant,
                                                 const ControllerModel& known,
                                                 double control_rate, Status* status = nullptr);

  /// Ceres-style check of a controller (create() runs it): true, or false with
  /// "field: what is wrong" in *why.
  bool IsValid(std::string* why) const;

  const ControllerParams& params() const { return params_; }
  const ControllerModel& known() const { return known_; }
  ControllerVariant variant() const { return params_.variant; }
  int num_uavs() const { return known_.num_uavs; }
  double control_period() const { return Tc_; }  ///< Tc [s]
  /// Length of the estimate vector: est::size(N) printed, est::size_corrected(N) corrected.
  int estimate_count() const { return cotrans::estimate_count(params_, known_.num_uavs); }

 private:
  Controller(ControllerParams p, ControllerModel k, double Tc)
      : params_(std::move(p)), known_(std::move(k)), Tc_(Tc) {}
  ControllerParams params_;
  ControllerModel known_;
  double Tc_ = 0.0;
};

/// Validates what the team knows: N >= 3, sizes N (3 x N for r_i), masses, lengths and
/// thrust limits finite and > 0, gravity finite and >= 0. Key "known.<field>".
Status check_known(const ControllerModel& known);

struct ControllerData {
  /// Sized for `controller`; the estimates are its initial estimates at a level attitude
  /// until reset() is called with the first measurement.
  explicit ControllerData(const Controller& controller);

  /// Initial estimates (ControllerParams' *0 values; the corrected variant's command filters
  /// at meas0's roll and pitch, zero rates) and the clock at meas0.t.
  Status reset(const Controller& controller, const Measurement& meas0);

  /// est:: layout (then, corrected, est::filter's command-filter states). The values the
  /// next step uses; after a step, the estimates at t + Tc.
  Eigen::VectorXd estimates;
  ControllerWorkspace workspace;
  ControllerOutput output;  ///< of the last step (commands, estimate_dot, diagnostics)
  double t = 0.0;           ///< time of the last step (or of reset())
  long steps = 0;           ///< steps taken since reset()
};

/// One control period (see the top). On success data.output holds the commands for
/// [t, t + Tc) and data.estimates the estimates at t + Tc (forward Euler:
/// estimates += Tc * estimate_dot, as simulate()'s ZOH loop). Refused, with data unchanged:
/// a measurement or reference not sized for the team (kSizeMismatch, key "measurement.p_i",
/// "reference.p_di", ...), data made for another controller, t before the last step
/// (kFailedPrecondition). When the law fails (outside a barrier, a non-finite result) the
/// status says so (kOutsideConstraint / kNumericalFailure, output.ok false) and the
/// estimates are not advanced.
Status controller_step(const Controller& controller, ControllerData& data, double t,
                       const Measurement& measurement, const ReferenceSample& reference);

/// C14: the steady load the balanced formation leans into at t, from data's estimates
/// (formation_load() of control/controller.h); pass it to ReferenceGenerator::sample for the
/// reference of the next step, as simulate() does.
FormationLoad formation_load(const Controller& controller, const ControllerData& data, double t);

}  // namespace cotrans
