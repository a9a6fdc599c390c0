// The controller (Section IV) and the closed loop: one controller_step for each variant (via
// ControllerParams::variant, the scenario's gains), one zero-order-hold control period
// (src/perf/fixture.h, ClosedLoop), and whole flights through simulate() with no trajectory sink
// (what `cotrans run --summary-only` does), on the generated teams N = 3..64.
#include <benchmark/benchmark.h>

#include "bench_util.h"

namespace cotrans::bench {
namespace {

void controller_step_bench(benchmark::State& st, ControllerVariant variant) {
  const Team& team = cached_team(static_cast<int>(st.range(0)));
  ControlFixture c(team, variant, perturbed(team.state0, 1));
  AllocationCounter allocs(st);
  for (auto _ : st) {
    c.step();
    benchmark::DoNotOptimize(c.out.F.data());
    benchmark::ClobberMemory();
  }
  allocs.finish();
  st.SetItemsProcessed(st.iterations());
  if (!c.out.ok) st.SetLabel(std::string("controller failure: ") + c.out.failure);
}

void control_period_bench(benchmark::State& st) {
  const Team& team = cached_team(static_cast<int>(st.range(0)));
  ClosedLoop loop(team);
  for (int k = 0; k < 10; ++k) loop.period();  // warm up the integrator's first-stage reuse
  const long restarts0 = loop.restarts();
  AllocationCounter allocs(st);
  for (auto _ : st) loop.period();
  allocs.finish();
  st.SetItemsProcessed(st.iterations());
  st.counters["restarts"] = static_cast<double>(loop.restarts() - restarts0);
  // Simulated seconds per wall second at this cost per period.
  st.counters["sim_s/s"] = benchmark::Counter(
      static_cast<double>(st.iterations()) * loop.control_period(), benchmark::Counter::kIsRate);
}

// simulate() over `duration` seconds of the generated team's flight (set-up included).
void flight_bench(benchmark::State& st, double duration) {
  const Team& team = cached_team(static_cast<int>(st.range(0)));
  Scenario s = team.scenario;
  s.duration = duration;
  double simulated = 0.0;
  bool held = true;
  for (auto _ : st) {
    const FlightTiming f = time_flight(s);
    simulated += f.simulated;
    held = held && f.constraints_held;
  }
  st.counters["sim_s/s"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
  st.counters["sim_s/flight"] = simulated / static_cast<double>(st.iterations());
  st.SetLabel(held ? "constraints held" : "a constraint was crossed (flight ended early)");
}

const bool registered = [] {
  register_sweep("ControllerStep/printed", [](benchmark::State& s) {
    controller_step_bench(s, ControllerVariant::kPrinted);
  });
  register_sweep("ControllerStep/corrected", [](benchmark::State& s) {
    controller_step_bench(s, ControllerVariant::kCorrected);
  });
  register_sweep("ControlPeriod", control_period_bench);
  for (int N : team_sizes()) {
    benchmark::RegisterBenchmark("Flight/2s", [](benchmark::State& s) { flight_bench(s, 2.0); })
        ->Arg(N)
        ->Unit(benchmark::kMillisecond);
  }
  return true;
}();

}  // namespace
}  // namespace cotrans::bench
