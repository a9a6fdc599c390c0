#include "io/replay.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "cotrans/plant.h"
#include "cotrans/rotation.h"
#include "io/did_you_mean.h"

namespace cotrans::io {

std::vector<std::string> replay_columns(int num_uavs) {
  std::vector<std::string> c = {"t"};
  auto body = [&](const std::string& s) {
    for (const char* q : {"x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "wx", "wy", "wz"})
      c.push_back(q + s);
  };
  body("L");
  for (int i = 1; i <= num_uavs; ++i) {
    body(std::to_string(i));
    c.push_back(fmt::format("T{}", i));
  }
  return c;
}

void replay_row(const State& state, const Eigen::VectorXd& tension, double* out) {
  const int N = state.num_uavs();
  *out++ = state.t;
  for (int k = 0; k <= N; ++k) {
    const BodyView b = body(state.x, k);
    const Vec3 euler = euler_from_rotation(b.R());
    for (int a = 0; a < 3; ++a) *out++ = b.p[a];
    for (int a = 0; a < 3; ++a) *out++ = euler[a];
    for (int a = 0; a < 3; ++a) *out++ = b.v[a];
    for (int a = 0; a < 3; ++a) *out++ = b.w[a];
    if (k > 0) *out++ = tension[k - 1];
  }
}

std::vector<std::string> replay_input_columns(const Model& model) {
  std::vector<std::string> c;
  const bool rotor = model.rotor_level();
  for (int i = 1; i <= model.num_uavs(); ++i) {
    if (rotor) {
      for (int k = 1; k <= 4; ++k) c.push_back(fmt::format("w{}{}", i, k));
    } else {
      for (const char* q : {"F", "taux", "tauy", "tauz"}) c.push_back(fmt::format("{}{}", q, i));
    }
  }
  return c;
}

std::optional<CsvError> check_replay_inputs(const Model& model, const CsvTable& table,
                                            ReplayInputLayout& layout) {
  const int N = model.num_uavs();
  layout = ReplayInputLayout{};
  layout.rotor_level = model.rotor_level();
  const std::vector<std::string> expected = replay_input_columns(model);
  std::string header = "t";
  for (const auto& c : expected) header += "," + c;
  const std::string kind =
      layout.rotor_level ? fmt::format("rotor speeds of {} rotor-level vehicles", N)
                         : fmt::format("thrust and torques of {} vehicles", N);
  auto header_error = [&](const std::string& column, const std::string& message) {
    return CsvError{table.source, table.header_line, column,
                    fmt::format("{}; the scenario needs the columns {} ({})", message, header, kind),
                    "write the header line with exactly these columns (docs/scenario.md, "
                    "\"cotrans replay\")"};
  };
  layout.t = table.find("t");
  if (layout.t < 0) return header_error("t", "missing");
  std::vector<int> idx;
  for (const auto& c : expected) {
    const int j = table.find(c);
    if (j < 0) return header_error(c, "missing");
    idx.push_back(j);
  }
  std::vector<std::string> allowed = expected;
  allowed.push_back("t");
  for (const auto& c : table.columns)
    if (std::find(allowed.begin(), allowed.end(), c) == allowed.end())
      return header_error(c, "is not an input of this scenario" + did_you_mean(c, allowed));
  if (layout.rotor_level) {
    layout.w = idx;
  } else {
    for (int i = 0; i < N; ++i) {
      layout.F.push_back(idx[4 * i + 0]);
      layout.taux.push_back(idx[4 * i + 1]);
      layout.tauy.push_back(idx[4 * i + 2]);
      layout.tauz.push_back(idx[4 * i + 3]);
    }
  }
  if (table.num_rows() == 0)
    return CsvError{table.source, table.header_line, "",
                    "has no data rows", "give at least the row at t = 0"};
  for (int r = 0; r < table.num_rows(); ++r) {
    const double t = table.at(r, layout.t);
    if (r == 0 && t != 0.0)
      return CsvError{table.source, table.lines[r], "t",
                      fmt::format("the first time is {}; times must start at 0", t),
                      "make the first row the inputs at t = 0"};
    if (r > 0 && !(t > table.at(r - 1, layout.t)))
      return CsvError{table.source, table.lines[r], "t",
                      fmt::format("time {} does not increase (previous row, line {}, has {}); "
                                  "times must increase strictly",
                                  t, table.lines[r - 1], table.at(r - 1, layout.t)),
                      "sort the rows by time and remove repeated times"};
  }
  return std::nullopt;
}

namespace {

void fill_input(const CsvTable& table, int r, const ReplayInputLayout& layout, PlantInput& u) {
  const int N = static_cast<int>(u.thrust.size());
  if (layout.rotor_level) {
    for (int i = 0; i < N; ++i)
      for (int k = 0; k < 4; ++k) u.rotor_speed(k, i) = table.at(r, layout.w[4 * i + k]);
    return;
  }
  for (int i = 0; i < N; ++i) {
    u.thrust[i] = table.at(r, layout.F[i]);
    u.torque(0, i) = table.at(r, layout.taux[i]);
    u.torque(1, i) = table.at(r, layout.tauy[i]);
    u.torque(2, i) = table.at(r, layout.tauz[i]);
  }
}

}  // namespace

ReplayResult run_replay(const Scenario& scenario, const IntegratorSettings& settings,
                        const CsvTable& table, const ReplayInputLayout& layout,
                        const std::function<void(const double*)>& sink) {
  const Model& model = scenario.model;
  const int N = model.num_uavs();
  ReplayResult result;
  State state = make_initial_state(model, scenario.initial);
  {
    PlantWorkspace ws(model);
    if (resolve_cable_impulses(model, state, ws) < 0) {
      result.ok = false;
      result.error = "the initial cable impulse (velocity-level LCP) has no solution";
      return result;
    }
  }
  Integrator integrator(model, settings);
  PlantInput input(N);
  std::vector<double> row(replay_columns(N).size());
  const int rows = table.num_rows();
  for (int r = 0; r < rows; ++r) {
    const double t_k = table.at(r, layout.t);
    state.t = t_k;  // advance() lands on t_k exactly; this removes nothing but rounding
    fill_input(table, r, layout, input);
    const PlantOutput& out = integrator.evaluate(state, input);
    replay_row(state, out.tension, row.data());
    bool finite = true;
    for (double v : row) finite = finite && std::isfinite(v);
    if (!finite) {
      result.ok = false;
      result.error = fmt::format("non-finite state or tension at t = {} s (input line {})", t_k,
                                 table.lines[r]);
      break;
    }
    sink(row.data());
    ++result.rows;
    result.failure_time = t_k;  // the last time written, reported if a failure follows
    if (r + 1 == rows) break;
    if (!integrator.advance(state, input, table.at(r + 1, layout.t))) {
      result.ok = false;
      result.error = integrator.error();
      break;
    }
  }
  result.stats = integrator.stats();
  return result;
}

}  // namespace cotrans::io
