// Tests of the open-loop replay: input columns and times, zero-order hold on off-grid times,
// and physics checks (free fall, hover, momentum of the initial cable impulse).
#include "io/replay.h"

#include <cmath>
#include <numbers>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace cotrans::io {
namespace {

using ::testing::HasSubstr;

// Three 1 kg vehicles on vertical 2 m cables above a 2 kg payload at the origin.
Scenario team() {
  Scenario s;
  s.model.payload.mass = 2.0;
  s.model.payload.inertia = Vec3(0.1, 0.1, 0.15).asDiagonal();
  s.model.quadrotors.resize(3);
  for (int i = 0; i < 3; ++i) {
    const double a = 2.0 * std::numbers::pi * i / 3.0;
    auto& q = s.model.quadrotors[i];
    q.mass = 1.0;
    q.inertia = Vec3(0.01, 0.01, 0.02).asDiagonal();
    q.max_thrust = 40.0;
    q.cable_length = 2.0;
    q.attachment = Vec3(0.5 * std::cos(a), 0.5 * std::sin(a), 0.0);
  }
  s.initial.cable_direction.assign(3, Vec3(0, 0, 1));
  const auto e = finalize_scenario(s);
  EXPECT_FALSE(e) << (e ? e->message : "");
  return s;
}

// A table with columns t, F1, taux1, ... and the same input on every row.
CsvTable inputs(const std::vector<double>& times, double thrust, double torque = 0.0) {
  CsvTable t;
  t.source = "in.csv";
  t.header_line = 1;
  t.columns = {"t"};
  for (int i = 1; i <= 3; ++i)
    for (const char* q : {"F", "taux", "tauy", "tauz"}) t.columns.push_back(q + std::to_string(i));
  for (std::size_t r = 0; r < times.size(); ++r) {
    t.values.push_back(times[r]);
    for (int i = 0; i < 3; ++i) {
      t.values.push_back(thrust);
      t.values.push_back(torque);
      t.values.push_back(0.0);
      t.values.push_back(0.0);
    }
    t.lines.push_back(static_cast<int>(r) + 2);
  }
  return t;
}

std::vector<std::vector<double>> replay_all(const Scenario& s, const CsvTable& t,
                                            ReplayResult* result = nullptr,
                                            IntegratorSettings settings = {}) {
  ReplayInputLayout layout;
  const auto e = check_replay_inputs(s.model, t, layout);
  EXPECT_FALSE(e) << (e ? e->to_string() : "");
  std::vector<std::vector<double>> rows;
  const std::size_t width = replay_columns(s.model.num_uavs()).size();
  const ReplayResult r = run_replay(s, settings, t, layout, [&](const double* row) {
    rows.emplace_back(row, row + width);
  });
  if (result) *result = r;
  return rows;
}

TEST(ReplayColumns, NamesAndLayout) {
  // GIVEN a team of 2 WHEN the output columns are listed THEN 13 + 13 N names in docs/outputs.md's
  // order.
  const auto c = replay_columns(2);
  ASSERT_EQ(c.size(), 39u);
  EXPECT_EQ(c[0], "t");
  EXPECT_EQ(c[1], "xL");
  EXPECT_EQ(c[12], "wzL");
  EXPECT_EQ(c[13], "x1");
  EXPECT_EQ(c[17], "theta1");
  EXPECT_EQ(c[25], "T1");
  EXPECT_EQ(c[38], "T2");
}

TEST(ReplayInputs, ColumnAndTimeErrorsNameLineAndColumn) {
  const Scenario s = team();
  ReplayInputLayout layout;
  // GIVEN inputs without F2 THEN the error names the column and the header line.
  CsvTable t = inputs({0.0, 0.1}, 0.0);
  t.columns[5] = "F5";
  auto e = check_replay_inputs(s.model, t, layout);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->column, "F2");
  EXPECT_EQ(e->line, 1);
  EXPECT_THAT(e->message, HasSubstr("missing"));
  // GIVEN an extra, misspelt column THEN it is rejected with a suggestion.
  t = inputs({0.0, 0.1}, 0.0);
  t.columns.push_back("tau_z3");
  for (int r = 1; r >= 0; --r) t.values.insert(t.values.begin() + (r + 1) * 13, 0.0);
  e = check_replay_inputs(s.model, t, layout);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->column, "tau_z3");
  EXPECT_THAT(e->message, HasSubstr("did you mean 'tauz3'"));
  // GIVEN times that do not increase THEN the error names the row's line and column t.
  t = inputs({0.0, 0.2, 0.2}, 0.0);
  e = check_replay_inputs(s.model, t, layout);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line, 4);
  EXPECT_EQ(e->column, "t");
  EXPECT_THAT(e->message, HasSubstr("increase"));
  // GIVEN a first time that is not 0 THEN it is rejected.
  t = inputs({0.5, 0.6}, 0.0);
  e = check_replay_inputs(s.model, t, layout);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line, 2);
  EXPECT_THAT(e->message, HasSubstr("start at 0"));
  // GIVEN the right columns THEN it passes.
  EXPECT_FALSE(check_replay_inputs(s.model, inputs({0.0, 0.1}, 0.0), layout));
}

TEST(ReplayInputs, RotorLevelScenariosTakeRotorSpeeds) {
  // GIVEN a rotor-level team WHEN its input columns are listed THEN w{i}{k} per rotor.
  Scenario s = team();
  for (auto& q : s.model.quadrotors) q.rotor = RotorModel{};
  const auto c = replay_input_columns(s.model);
  ASSERT_EQ(c.size(), 12u);
  EXPECT_EQ(c[0], "w11");
  EXPECT_EQ(c[7], "w24");
  EXPECT_EQ(c[11], "w34");
  // AND thrust columns are then wrong.
  ReplayInputLayout layout;
  const auto e = check_replay_inputs(s.model, inputs({0.0}, 0.0), layout);
  ASSERT_TRUE(e);
  EXPECT_THAT(e->message, HasSubstr("rotor"));
}

TEST(Replay, FreeFallLandsOnOffGridTimes) {
  // GIVEN zero thrust from rest and input times off the 1 ms grid
  const Scenario s = team();
  const std::vector<double> times = {0.0, 0.0013, 0.00251, 0.1, 0.2337, 0.5};
  ReplayResult r;
  const auto rows = replay_all(s, inputs(times, 0.0), &r);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(rows.size(), times.size());
  const double g = s.model.gravity;
  for (std::size_t k = 0; k < times.size(); ++k) {
    // THEN each row is at its input time exactly
    EXPECT_EQ(rows[k][0], times[k]);
    // AND every body has fallen g t^2 / 2 (RK4 is exact on a quadratic) at speed g t
    const double t = times[k];
    EXPECT_NEAR(rows[k][3], 0.5 * g * t * t, 1e-9);        // zL
    EXPECT_NEAR(rows[k][9], g * t, 1e-9);                  // vzL
    for (int i = 0; i < 3; ++i) {
      const int o = 13 + 13 * i;
      EXPECT_NEAR(rows[k][o + 2], -2.0 + 0.5 * g * t * t, 1e-9);  // zi
      EXPECT_NEAR(rows[k][o + 12], 0.0, 1e-9);                    // Ti: nothing to carry
    }
  }
}

TEST(Replay, HoverThrustsKeepTheTeamAtRest) {
  // GIVEN the analytic hover thrusts F_i = (m_i + m_L / N) g, no torque
  const Scenario s = team();
  const double g = s.model.gravity;
  ReplayResult r;
  const auto rows = replay_all(s, inputs({0.0, 0.5, 1.0, 1.5, 2.0}, (1.0 + 2.0 / 3.0) * g), &r);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(rows.size(), 5u);
  for (const auto& row : rows) {
    // THEN nothing moves
    for (int c = 1; c < 13; ++c) EXPECT_NEAR(row[c], rows[0][c], 1e-9) << c;
    for (int i = 0; i < 3; ++i) {
      const int o = 13 + 13 * i;
      for (int c = 0; c < 12; ++c) EXPECT_NEAR(row[o + c], rows[0][o + c], 1e-9);
      // AND every cable carries a third of the payload's weight.
      EXPECT_NEAR(row[o + 12], 2.0 * g / 3.0, 1e-9);
    }
  }
}

TEST(Replay, InitialStretchingVelocityIsResolvedByAnImpulse) {
  // GIVEN a payload starting downwards at 1 m/s under vertical cables (it would stretch them)
  Scenario s = team();
  s.initial.payload_velocity = Vec3(0, 0, 1);
  const auto rows = replay_all(s, inputs({0.0}, 0.0));
  ASSERT_EQ(rows.size(), 1u);
  // THEN before the first row an inelastic impulse gives every body the common velocity that
  // conserves momentum: m_L v0 / (m_L + sum m_i) = 2 / 5 m/s.
  EXPECT_NEAR(rows[0][9], 0.4, 1e-9);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(rows[0][13 + 13 * i + 8], 0.4, 1e-9);
}

TEST(Replay, NumericalFailureKeepsTheRowsBeforeIt) {
  // GIVEN a torque so large that the state overflows within the first interval
  const Scenario s = team();
  ReplayResult r;
  const auto rows = replay_all(s, inputs({0.0, 0.1, 0.2, 0.3}, 0.0, 1e306), &r);
  // THEN the replay reports the failure and the rows before it were delivered intact.
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.error.empty());
  EXPECT_LT(r.rows, 4);
  EXPECT_EQ(static_cast<long>(rows.size()), r.rows);
  for (const auto& row : rows)
    for (double v : row) EXPECT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace cotrans::io
