// The plant (docs/paper-notes.md, "Plant"): one derivative evaluation (eqs. (1)-(2) with the cable
// tensions), the rigid cables' tension LCP alone, and one RK4 step of the hybrid integrator, for
// rigid and elastic cables, on the generated teams N = 3..64 held by their hover thrusts.
#include <Eigen/LU>
#include <benchmark/benchmark.h>

#include "bench_util.h"
#include "lcp.h"  // private to cotrans_core: linked as cotrans_internal (bench/CMakeLists.txt)

namespace cotrans::bench {
namespace {

Model with_cables(const Model& m, CableKind kind) {
  Model out = m;
  out.cables.kind = kind;
  return out;
}

// plant_derivative at the initial state (every cable taut) with the hover thrusts.
void plant_derivative_bench(benchmark::State& st, CableKind kind) {
  const Team& team = cached_team(static_cast<int>(st.range(0)));
  const Model model = with_cables(team.scenario.model, kind);
  PlantWorkspace ws(model);
  PlantOutput out(model.num_uavs());
  AllocationCounter allocs(st);
  for (auto _ : st) {
    plant_derivative(model, team.state0, team.hover, ws, out);
    benchmark::DoNotOptimize(out.x_dot.data());
    benchmark::ClobberMemory();
  }
  allocs.finish();
  st.SetItemsProcessed(st.iterations());
}

// One RK4 step (dt of the scenario, 1 ms) with the hover thrusts held. The state is put back
// to the initial one every 1000 steps (1 s), so the team stays near its reference; the copy
// costs 1/1000 of a step.
void rk4_step_bench(benchmark::State& st, CableKind kind) {
  const Team& team = cached_team(static_cast<int>(st.range(0)));
  const Model model = with_cables(team.scenario.model, kind);
  IntegratorSettings settings = team.scenario.integrator;
  settings.kind = IntegratorKind::kRk4;
  Integrator integrator(model, settings);
  State state = team.state0;
  long k = 0;
  AllocationCounter allocs(st);
  for (auto _ : st) {
    if (++k % 1000 == 0) state = team.state0;
    if (!integrator.advance(state, team.hover, state.t + settings.dt)) {
      st.SkipWithError(integrator.error().c_str());
      break;
    }
    benchmark::DoNotOptimize(state.x.data());
  }
  allocs.finish();
  st.SetItemsProcessed(st.iterations());
  st.counters["derivs/step"] = benchmark::Counter(
      static_cast<double>(integrator.stats().derivative_calls) /
      static_cast<double>(std::max<long>(1, integrator.stats().steps)));
}

// The tension LCP of the plant (src/lcp.h) alone: the N x N Delassus problem of the hover
// state ("taut": every tension positive, one pivot), and the same with every second cable
// pushed to go slack ("mixed": the pivoting exchanges those indices).
// "low_rank": the same problems solved in the low-rank form A = diag(1/m_i) + B' W B that the
// plant uses for more than kDenseLcpMaxCables cables (src/lcp.h), "dense" by the N x N
// Cholesky pivots.
void lcp_bench(benchmark::State& st, bool mixed, bool low_rank) {
  const Team& team = cached_team(static_cast<int>(st.range(0)));
  const Model& model = team.scenario.model;
  const int N = model.num_uavs();
  PlantWorkspace ws(model);
  PlantOutput out(N);
  plant_derivative(model, team.state0, team.hover, ws, out);  // fills ws.n, ws.c_L, ws.b
  // Low-rank data of the all-taut set (index a = cable a) and the dense matrix it stands for.
  Eigen::Matrix<double, 6, Eigen::Dynamic> B(6, N);
  Eigen::VectorXd d(N), m_diag(N);
  for (int i = 0; i < N; ++i) {
    B.col(i) << ws.n.col(i), ws.c_L.col(i);
    d[i] = 1.0 / model.quadrotors[i].mass;
  }
  const Eigen::Matrix<double, 6, 6> S0 = ws.lcp_S0;
  Eigen::MatrixXd A = B.transpose() * S0.inverse() * B;
  A.diagonal() += d;
  m_diag = A.diagonal();
  Eigen::VectorXd b = ws.b;
  if (mixed)
    for (int i = 1; i < N; i += 2) b[i] = std::abs(b[i]) + 1.0;
  Eigen::VectorXd z(N), w(N), y(N);
  Eigen::MatrixXd chol(N, N);
  Eigen::VectorXi in_free(N), members(N);
  int pivots = 0;
  const int bound = cotrans::detail::default_lcp_pivot_bound(N);
  AllocationCounter allocs(st);
  for (auto _ : st) {
    const cotrans::detail::LcpResult r =
        low_rank ? cotrans::detail::solve_lcp_spd_low_rank(N, d.data(), B.data(), S0.data(),
                                                           m_diag.data(), b, z, w, y, in_free,
                                                           members, bound)
                 : cotrans::detail::solve_lcp_spd(N, A, b, z, w, chol, y, in_free, members,
                                                  bound);
    pivots = r.pivots;
    benchmark::DoNotOptimize(z.data());
    benchmark::ClobberMemory();
  }
  allocs.finish();
  st.SetItemsProcessed(st.iterations());
  st.counters["pivots"] = pivots;
}

const bool registered = [] {
  register_sweep("PlantDerivative/rigid",
                 [](benchmark::State& s) { plant_derivative_bench(s, CableKind::kRigid); });
  register_sweep("PlantDerivative/elastic",
                 [](benchmark::State& s) { plant_derivative_bench(s, CableKind::kElastic); });
  register_sweep("Rk4Step/rigid", [](benchmark::State& s) { rk4_step_bench(s, CableKind::kRigid); });
  register_sweep("Rk4Step/elastic",
                 [](benchmark::State& s) { rk4_step_bench(s, CableKind::kElastic); });
  register_sweep("LcpSolve/taut", [](benchmark::State& s) { lcp_bench(s, false, false); });
  register_sweep("LcpSolve/mixed", [](benchmark::State& s) { lcp_bench(s, true, false); });
  register_sweep("LcpSolve/taut_low_rank",
                 [](benchmark::State& s) { lcp_bench(s, false, true); });
  register_sweep("LcpSolve/mixed_low_rank",
                 [](benchmark::State& s) { lcp_bench(s, true, true); });
  return true;
}();

}  // namespace
}  // namespace cotrans::bench
