// The stages of simulate() on their own: the trajectory log table (names and values from
// one table), the constraint monitor (worst ratios, the first crossing, a step collapse)
// and the flight's failures (when an event acts, the team law's view of a freed vehicle);
// the true-state errors the monitor evaluates and the statistics of a control instant.
#include "simulate_stages.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cotrans/control/controller.h"
#include "cotrans/control/simulator_bridge.h"
#include "cotrans/rotation.h"
#include "testing/closed_loop.h"

namespace cotrans::sim {
namespace {

using testing::load_shipped_scenario;

int column(const std::vector<std::string>& names, const std::string& name) {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return static_cast<int>(k);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

/// A state of N vehicles whose every entry differs (entry j = 0.001 j + 0.5, quaternions
/// as they come: only the log's reading of them is checked).
State distinct_state(int N) {
  State st(N);
  for (Eigen::Index j = 0; j < st.x.size(); ++j) st.x[j] = 0.5 + 0.001 * static_cast<double>(j);
  st.t = 1.25;
  st.taut[0] = 0;
  return st;
}

/// A reference whose every entry differs, bounds 1.5, 2.5, 3.5, 4.5.
ReferenceSample distinct_reference(int N) {
  ReferenceSample ref(N);
  Eigen::Map<Eigen::VectorXd>(ref.p_dL.data(), ref.p_dL.size()).setLinSpaced(10.0, 11.0);
  Eigen::Map<Eigen::VectorXd>(ref.Theta_dL.data(), ref.Theta_dL.size()).setLinSpaced(0.1, 0.2);
  for (int i = 0; i < N; ++i) ref.p_di[i].setConstant(20.0 + i);
  ref.Omega_dHL.setConstant(1.5);
  ref.Omega_dHi.setConstant(2.5);
  ref.Omega_Hij.setConstant(3.5);
  ref.Omega_Wij.setConstant(4.5);
  return ref;
}

TEST(TrajectoryLog, NamesAndValuesAgreeForEveryVariantAndSection) {
  for (const ControllerVariant variant : {ControllerVariant::kPrinted, ControllerVariant::kCorrected})
    for (const int N : {3, 5})
      for (const bool wind : {false, true})
        for (const bool measured : {false, true}) {
          SCOPED_TRACE(::testing::Message() << "variant " << static_cast<int>(variant) << " N "
                                            << N << " wind " << wind << " measured " << measured);
          // GIVEN a layout and a row of distinct numbers
          const ControllerParams params = default_params(variant, N);
          LogLayout layout;
          layout.num_uavs = N;
          layout.estimate_names = estimate_names(params, N);
          layout.wind = wind;
          layout.measured = measured;
          TrajectoryLog log(layout, nullptr);
          const State st = distinct_state(N);
          PlantOutput po(N);
          for (int i = 0; i < N; ++i) {
            po.tension[i] = 100.0 + i;
            po.thrust_applied[i] = 200.0 + i;
          }
          const ReferenceSample ref = distinct_reference(N);
          ControllerOutput control(N, estimate_count(params, N));
          for (int i = 0; i < N; ++i) control.F[i] = 300.0 + i;
          control.deadlock_count = 2;
          Eigen::VectorXd estimates =
              Eigen::VectorXd::LinSpaced(estimate_count(params, N), 1000.0, 2000.0);
          Eigen::Matrix3Xd w = Eigen::Matrix3Xd::Constant(3, N + 1, 7.0);
          w.col(0) << 7.1, 7.2, 7.3;
          Measurement m(N);
          m.p_L << 8.1, 8.2, 8.3;
          m.w_i.col(N - 1) << 9.1, 9.2, 9.3;
          std::vector<double> values(log.columns().size() + 8, -1.0);
          // WHEN the row is filled
          const int count = log.fill(LogRow{st, po, ref, control, estimates, w, &m}, values.data());
          // THEN it has one value per name, the sections in order (trajectory_columns, wind,
          // measured_columns), and each named column holds its signal
          const auto& names = log.columns();
          ASSERT_EQ(count, static_cast<int>(names.size()));
          std::vector<std::string> expected = trajectory_columns(N, params);
          if (wind)
            for (const char* c : {"wind_x", "wind_y", "wind_z"}) expected.emplace_back(c);
          if (measured)
            for (const auto& c : measured_columns(N)) expected.push_back(c);
          EXPECT_EQ(names, expected);
          EXPECT_EQ(values[column(names, "t")], 1.25);
          EXPECT_EQ(values[column(names, "y2")], body(st.x, 2).p.y());
          EXPECT_EQ(values[column(names, "psiL")], euler_from_rotation(body(st.x, 0).R()).z());
          EXPECT_EQ(values[column(names, "wz" + std::to_string(N))], body(st.x, N).w.z());
          EXPECT_EQ(values[column(names, "T" + std::to_string(N))], 100.0 + N - 1);
          EXPECT_EQ(values[column(names, "Fsat2")], 201.0);
          EXPECT_EQ(values[column(names, "F3")], 302.0);
          EXPECT_EQ(values[column(names, "zdL")], ref.p_dL(2, 0));
          EXPECT_EQ(values[column(names, "OmegaL")], 1.5);
          EXPECT_EQ(values[column(names, "Omega1")], 2.5);
          EXPECT_EQ(values[column(names, "OmegaH1_2")], 3.5);
          EXPECT_EQ(values[column(names, "OmegaW2_3")], 4.5);
          EXPECT_EQ(values[column(names, "deL")], (body(st.x, 0).p - ref.p_dL.col(0)).norm());
          EXPECT_EQ(values[column(names, layout.estimate_names.back())], estimates[estimates.size() - 1]);
          EXPECT_EQ(values[column(names, "slack_count")], 1.0);
          EXPECT_EQ(values[column(names, "deadlock_count")], 2.0);
          if (wind) {
            EXPECT_EQ(values[column(names, "wind_y")], 7.2);
          }
          if (measured) {
            EXPECT_EQ(values[column(names, "zL_meas")], 8.3);
            EXPECT_EQ(values[column(names, "wy" + std::to_string(N) + "_meas")], 9.2);
          }
          EXPECT_EQ(values[count], -1.0);  // nothing written beyond the count
        }
}

TEST(TrajectoryLog, TheSinkGetsTheColumnsAndOneRowPerWrite) {
  // GIVEN a log with a memory sink
  const int N = 3;
  const ControllerParams params = default_params(ControllerVariant::kPrinted, N);
  LogLayout layout;
  layout.num_uavs = N;
  layout.estimate_names = estimate_names(params, N);
  testing::MemorySink sink;
  TrajectoryLog log(layout, &sink);
  EXPECT_EQ(log.last_time(), -std::numeric_limits<double>::infinity());
  // WHEN one row is written
  const State st = distinct_state(N);
  PlantOutput po(N);
  const ReferenceSample ref = distinct_reference(N);
  ControllerOutput control(N, estimate_count(params, N));
  const Eigen::VectorXd estimates = Eigen::VectorXd::Zero(estimate_count(params, N));
  const Eigen::Matrix3Xd w = Eigen::Matrix3Xd::Zero(3, N + 1);
  log.write(LogRow{st, po, ref, control, estimates, w, nullptr});
  // THEN the sink has it under trajectory_columns, and the log its time
  ASSERT_EQ(sink.rows().size(), 1u);  // (MemorySink checks the row's length)
  EXPECT_EQ(sink.rows()[0][sink.col("x1")], body(st.x, 1).p.x());
  EXPECT_EQ(log.last_time(), 1.25);
}

/// A team at rest at its initial state, a reference on it (every error zero), unit bounds.
struct MonitorFixture {
  Scenario s = load_shipped_scenario("test-short.yaml");
  int N = s.model.num_uavs();
  State st = make_initial_state(s.model, s.initial);
  PlantOutput po{N};
  ReferenceSample ref{N};
  std::vector<char> dropped;
  MonitorFixture() {
    ref.p_dL.setZero();
    ref.p_dL.col(0) = body(st.x, 0).p;
    for (int i = 0; i < N; ++i) {
      ref.p_di[i].setZero();
      ref.p_di[i].col(0) = body(st.x, i + 1).p;
    }
    for (RefJet1* b : {&ref.Omega_dHL, &ref.Omega_dHi, &ref.Omega_Hij, &ref.Omega_Wij})
      b->setConstant(1.0);
    for (int i = 0; i < N; ++i) po.tension[i] = 5.0 + i;
  }
  /// The payload moved by dx along x at time t.
  void payload_at(double dx, double t) {
    st.x[0] = ref.p_dL(0, 0) + dx;
    st.t = t;
  }
};

TEST(ConstraintMonitor, FirstCrossingIsInterpolatedAndKept) {
  // GIVEN a payload error growing from 0.5 to 1.5 bounds over [1, 2] s, then to 3 bounds
  MonitorFixture f;
  ConstraintMonitor monitor(f.s.model, f.dropped);
  f.payload_at(0.5, 1.0);
  monitor.observe(f.st, f.po, f.ref);
  EXPECT_FALSE(monitor.crossed());
  f.payload_at(1.5, 2.0);
  // WHEN the monitor sees the crossing and a worse state after it
  monitor.observe(f.st, f.po, f.ref);
  f.payload_at(3.0, 3.0);
  monitor.observe(f.st, f.po, f.ref);
  // THEN the first crossing is the payload's at the interpolated time 1.5 s, kept, while the
  // worst ratio follows the worse state
  ASSERT_TRUE(monitor.crossed());
  ASSERT_TRUE(monitor.first_violation());
  EXPECT_EQ(monitor.first_violation()->family, ConstraintFamily::kPayload);
  EXPECT_NEAR(monitor.first_violation()->time, 1.5, 1e-12);
  EXPECT_NEAR(monitor.first_violation()->ratio, 1.5, 1e-12);
  EXPECT_TRUE(monitor.first_violation()->indices.empty());
  EXPECT_FALSE(monitor.first_violation()->step_collapse);
  EXPECT_NEAR(monitor.stats(ConstraintFamily::kPayload).worst_ratio, 3.0, 1e-12);
  EXPECT_EQ(monitor.stats(ConstraintFamily::kPayload).worst_time, 3.0);
  EXPECT_FALSE(monitor.stats(ConstraintFamily::kPayload).held);
  EXPECT_TRUE(monitor.stats(ConstraintFamily::kUav).held);
  Summary sum;
  monitor.report(sum);
  EXPECT_FALSE(sum.constraints_held);
  EXPECT_EQ(sum.min_tension, 5.0);
}

TEST(ConstraintMonitor, ADroppedVehicleIsNotJudged) {
  // GIVEN vehicle 2 two bounds off its reference
  MonitorFixture f;
  f.st.x[kBodyStateSize * 2 + 2] += 2.0;
  f.dropped.assign(f.N, 0);
  ConstraintMonitor monitor(f.s.model, f.dropped);
  // WHEN its cable has broken (and, separately, when it has not)
  f.dropped[1] = 1;
  monitor.observe(f.st, f.po, f.ref);
  const bool crossed_dropped = monitor.crossed();
  f.dropped[1] = 0;
  monitor.observe(f.st, f.po, f.ref);
  // THEN only the judged vehicle crosses (12), and it is named
  EXPECT_FALSE(crossed_dropped);
  ASSERT_TRUE(monitor.first_violation());
  EXPECT_EQ(monitor.first_violation()->family, ConstraintFamily::kUav);
  EXPECT_EQ(monitor.first_violation()->indices, std::vector<int>{2});
}

TEST(ConstraintMonitor, AStepCollapseAtTheBoundIsItsCrossing) {
  // GIVEN the payload just inside its bound, within kBoundaryBand
  MonitorFixture f;
  ConstraintMonitor monitor(f.s.model, f.dropped);
  EXPECT_FALSE(monitor.near_bound());  // nothing observed yet
  EXPECT_TRUE(monitor.boundary_note().empty());
  f.payload_at(1.0 - 0.5 * kBoundaryBand, 0.75);
  monitor.observe(f.st, f.po, f.ref, /*with_tension=*/false);
  ASSERT_FALSE(monitor.crossed());
  ASSERT_TRUE(monitor.near_bound());
  EXPECT_NE(monitor.boundary_note().find("payload (11)"), std::string::npos);
  // WHEN the integrator's step collapsed there
  monitor.record_collapse();
  // THEN that is the payload's crossing at the last state, flagged as a collapse
  ASSERT_TRUE(monitor.crossed());
  ASSERT_TRUE(monitor.first_violation());
  EXPECT_TRUE(monitor.first_violation()->step_collapse);
  EXPECT_EQ(monitor.first_violation()->family, ConstraintFamily::kPayload);
  EXPECT_EQ(monitor.first_violation()->time, 0.75);
  EXPECT_GE(monitor.first_violation()->ratio, 1.0 - kBoundaryBand);
  EXPECT_LT(monitor.first_violation()->ratio, 1.0);
  EXPECT_FALSE(monitor.stats(ConstraintFamily::kPayload).held);
  Summary sum;
  monitor.report(sum);
  EXPECT_EQ(sum.min_tension, 0.0);  // no tension was recorded
}

TEST(ConstraintMonitor, EvaluateGivesTheErrorsItsRatiosAreMadeOfAndRecordsNothing) {
  // GIVEN bounds of 2 (payload), 3 (UAV), 4 (pair upper) and 5 (pair lower), the payload
  // 0.5 m off along x, vehicle 2 0.9 m off along z and vehicle 3 0.3 m off along y
  MonitorFixture f;
  f.ref.Omega_dHL.setConstant(2.0);
  f.ref.Omega_dHi.setConstant(3.0);
  f.ref.Omega_Hij.setConstant(4.0);
  f.ref.Omega_Wij.setConstant(5.0);
  f.payload_at(0.5, 0.25);
  f.st.x[kBodyStateSize * 2 + 2] += 0.9;
  f.st.x[kBodyStateSize * 3 + 1] += 0.3;
  ConstraintMonitor monitor(f.s.model, f.dropped);
  // WHEN evaluated
  const Ratios r = monitor.evaluate(f.st, f.ref);
  // THEN the errors are the true distances, each ratio is its error over its bound...
  EXPECT_NEAR(r.d_eL, 0.5, 1e-12);
  EXPECT_NEAR(r.d_ei_max, 0.9, 1e-12);
  EXPECT_EQ(r.uav_index, 1);
  EXPECT_NEAR(r.payload, r.d_eL / 2.0, 1e-15);
  EXPECT_NEAR(r.uav, r.d_ei_max / 3.0, 1e-15);
  double pair = 0.0;  // the largest |d_ij - vartheta_ij| over the pairs, computed here
  for (int i = 0; i < f.N; ++i)
    for (int j = i + 1; j < f.N; ++j)
      pair = std::max(pair, std::abs((body(f.st.x, i + 1).p - body(f.st.x, j + 1).p).norm() -
                                     (f.ref.p_di[i].col(0) - f.ref.p_di[j].col(0)).norm()));
  EXPECT_GT(pair, 0.1);
  EXPECT_NEAR(r.d_eij_abs_max, pair, 1e-12);
  // ... and nothing was recorded; observing the same state gives the same ratios
  EXPECT_EQ(monitor.stats(ConstraintFamily::kPayload).worst_ratio, 0.0);
  EXPECT_EQ(monitor.stats(ConstraintFamily::kUav).worst_ratio, 0.0);
  EXPECT_FALSE(monitor.near_bound());
  monitor.observe(f.st, f.po, f.ref);
  EXPECT_EQ(monitor.stats(ConstraintFamily::kPayload).worst_ratio, r.payload);
  EXPECT_EQ(monitor.stats(ConstraintFamily::kUav).worst_ratio, r.uav);
  EXPECT_EQ(monitor.stats(ConstraintFamily::kSeparation).worst_ratio, r.separation);
  // AND a dropped vehicle is left out of the errors as out of the ratios
  f.dropped.assign(f.N, 0);
  f.dropped[1] = 1;
  const Ratios without = ConstraintMonitor(f.s.model, f.dropped).evaluate(f.st, f.ref);
  EXPECT_NEAR(without.d_ei_max, 0.3, 1e-12);
  EXPECT_EQ(without.uav_index, 2);
}

TEST(SampleStatistics, TrueStateErrorsAndFunnelProjectionsAreCounted) {
  // GIVEN a controller output that measured d_eL 0.1 and projected twice, and a true state
  // whose errors are 0.2, 0.3 and 0.4
  MonitorFixture f;
  ControllerOutput control(f.N, estimate_count(default_params(ControllerVariant::kCorrected, f.N), f.N));
  Measurement meas(f.N);
  measure(f.s.model, f.st, meas);
  control.d_eL = 0.1;
  control.barrier_clipped = 2;
  Ratios truth;
  truth.d_eL = 0.2;
  truth.d_ei_max = 0.3;
  truth.d_eij_abs_max = 0.4;
  Summary sum;
  // WHEN sampled at t = 1 (before the tail) and t = 3 (in it, with no projection there)
  sample_statistics(sum, f.s.model, control, meas, truth, f.po, 1.0, 2.0);
  control.barrier_clipped = 0;
  truth.d_eL = 0.15;
  sample_statistics(sum, f.s.model, control, meas, truth, f.po, 3.0, 2.0);
  // THEN the true-state errors are kept beside the measured ones
  EXPECT_EQ(sum.d_eL.max, 0.1);
  EXPECT_EQ(sum.true_d_eL.max, 0.2);
  EXPECT_EQ(sum.true_d_eL.final_value, 0.15);
  EXPECT_EQ(sum.true_d_eL.last_10s_max.value_or(-1.0), 0.15);
  EXPECT_EQ(sum.true_d_ei.max, 0.3);
  EXPECT_EQ(sum.true_d_eij_abs.last_10s_max.value_or(-1.0), 0.4);
  // AND the projections: one sample, two projections, first at t = 1
  EXPECT_EQ(sum.barrier_clipped_samples, 1);
  EXPECT_EQ(sum.barrier_clipped_projections, 2);
  EXPECT_EQ(sum.barrier_clipped_first_time.value_or(-1.0), 1.0);
}

TEST(FlightEvents, ABreakActsAtTheFirstControlInstantAndFreesItsVehicle) {
  // GIVEN a cable break of vehicle 2 at 0.0105 s, control period 1 ms
  Scenario s = load_shipped_scenario("test-short.yaml");
  const int N = s.model.num_uavs();
  Model plant = s.model;
  State st = make_initial_state(plant, s.initial);
  Integrator integrator(plant, s.integrator);
  std::vector<Event> list{Event{Event::Kind::kCableBreak, 0.0105, 1, 0.0}};
  FlightEvents events(list, N, 1e-3);
  std::vector<EventRecord> applied;
  applied.reserve(1);
  // WHEN the control instants 10 ms and 11 ms come
  events.apply_due(0.010, plant, st, integrator, applied);
  const bool before = events.dropped()[1];
  events.apply_due(0.011, plant, st, integrator, applied);
  // THEN it acts at 11 ms, once, and the team law's view feeds vehicle 2 its reference
  EXPECT_FALSE(before);
  ASSERT_EQ(applied.size(), 1u);
  EXPECT_EQ(applied[0].applied_time, 0.011);
  EXPECT_TRUE(events.dropped()[1]);
  EXPECT_FALSE(std::isfinite(plant.quadrotors[1].cable_length));
  Measurement m(N);
  m.p_i.setConstant(1.0);
  m.v_i.setConstant(2.0);
  ReferenceSample ref(N);
  for (int i = 0; i < N; ++i) ref.p_di[i].setConstant(5.0 + i);
  const Measurement& view = events.team_measurement(m, ref);
  EXPECT_EQ(view.p_i.col(1), ref.p_di[1].col(0));
  EXPECT_EQ(view.v_i.col(1), ref.p_di[1].col(1));
  EXPECT_EQ(view.p_i.col(0), m.p_i.col(0));  // the others as measured
  events.apply_due(0.012, plant, st, integrator, applied);
  EXPECT_EQ(applied.size(), 1u);
}

}  // namespace
}  // namespace cotrans::sim
