// The references (reference.h): one ReferenceGenerator::sample (p_dL, Theta_dL, psi_di, the
// formation e_di, p_di, T_di and the bounds Omega, all with exact derivatives) for the three
// formation kinds and for the built-in paper scenario (what `cotrans run` flies), one
// derivative of that scenario's formation filter (four per control period: the simulation's
// RK4 step of the filter), one expression evaluation of the payload path alone, and the
// feasibility check a sweep runs before each flight.
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <benchmark/benchmark.h>

#include "bench_util.h"
#include "cotrans/feasibility.h"
#include "io/scenario_yaml.h"

namespace cotrans::bench {
namespace {

// The timed loop of both sample() benchmarks: sample() at times walking along the 40 s
// flight (1 ms apart, wrapping), so every branch a flight takes is taken.
void sample_loop(benchmark::State& st, const ReferenceGenerator& gen, const double* xf) {
  ReferenceSample ref = gen.make_sample();
  long k = 0;
  AllocationCounter allocs(st);
  for (auto _ : st) {
    const double t = 1e-3 * static_cast<double>(k++ % 40000);
    if (!gen.sample(t, ref, nullptr, xf)) {
      st.SkipWithError("sample failed");
      break;
    }
    benchmark::DoNotOptimize(ref.p_di[0].data());
    benchmark::ClobberMemory();
  }
  allocs.finish();
  st.SetItemsProcessed(st.iterations());
}

void reference_sample_bench(benchmark::State& st, FormationKind kind) {
  const Team& team = cached_team(static_cast<int>(st.range(0)), kind);
  sample_loop(st, *team.gen, filter_state_or_null(team));
}

// The built-in scenario of `cotrans run` (scenarios/paper.yaml, compiled into the binary from
// this same file), loaded as the app loads it, with its reference generator and the filter's
// state at t = 0. Built once per process.
struct PaperReference {
  Scenario scenario;
  std::optional<ReferenceGenerator> gen;
  std::vector<double> filter_state;
};
const PaperReference& paper_reference() {
  static const PaperReference p = [] {
    PaperReference r;
    std::ifstream in(COTRANS_SOURCE_DIR "/scenarios/paper.yaml");
    std::stringstream text;
    text << in.rdbuf();
    if (auto err = io::load_scenario_string(text.str(), "paper.yaml", r.scenario))
      throw std::runtime_error("scenarios/paper.yaml: " + err->to_string());
    std::string msg;
    r.gen = ReferenceGenerator::create(r.scenario.reference, formation_geometry(r.scenario.model),
                                       r.scenario.constraints, &msg);
    if (!r.gen) throw std::runtime_error("ReferenceGenerator::create: " + msg);
    if (const ReferenceFilter* f = r.gen->filter()) {
      r.filter_state.assign(static_cast<size_t>(f->state_size()), 0.0);
      if (f->initial_state(0.0, r.filter_state.data()) == ReferenceFilter::Start::kFailed)
        throw std::runtime_error("filter start failed");
    }
    return r;
  }();
  return p;
}

// sample() of the paper scenario (N = 4, balanced, 4th-order filter at 2 rad/s), at times
// walking along its 40 s flight as above.
void paper_sample_bench(benchmark::State& st) {
  const PaperReference& p = paper_reference();
  sample_loop(st, *p.gen, p.filter_state.empty() ? nullptr : p.filter_state.data());
}

// One derivative of the paper scenario's formation filter (ReferenceFilter::derivative).
void paper_filter_derivative_bench(benchmark::State& st) {
  const PaperReference& p = paper_reference();
  const ReferenceFilter* f = p.gen->filter();
  if (!f) {
    st.SkipWithError("the paper scenario has no filter");
    return;
  }
  std::vector<double> xdot(p.filter_state.size());
  long k = 0;
  AllocationCounter allocs(st);
  for (auto _ : st) {
    f->derivative(1e-3 * static_cast<double>(k++ % 40000), p.filter_state.data(), xdot.data());
    benchmark::DoNotOptimize(xdot.data());
    benchmark::ClobberMemory();
  }
  allocs.finish();
  st.SetItemsProcessed(st.iterations());
}

// One axis of the generator's payload path to kFormationOrder (what sample() does 6 times).
void expression_bench(benchmark::State& st) {
  const Team& team = cached_team(4);
  std::string err;
  const auto e = Expression::parse(team.scenario.reference.payload_position[1], &err);
  double out[Expression::kMaxOrder + 1];
  const int order = static_cast<int>(st.range(0));
  long k = 0;
  for (auto _ : st) {
    e->eval_taylor(1e-3 * static_cast<double>(k++ % 40000), order, out);
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations());
  st.SetLabel(e->text());
}

// One axis of the paper scenario's payload path (axis = range(1)) to order range(0).
void paper_expression_bench(benchmark::State& st) {
  const PaperReference& p = paper_reference();
  std::string err;
  const auto e = Expression::parse(
      p.scenario.reference.payload_position[static_cast<size_t>(st.range(1))], &err);
  double out[Expression::kMaxOrder + 1];
  const int order = static_cast<int>(st.range(0));
  long k = 0;
  for (auto _ : st) {
    e->eval_taylor(1e-3 * static_cast<double>(k++ % 40000), order, out);
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations());
  st.SetLabel(e->text());
}

// The feasibility check a sweep runs before each member's flight (check_feasibility: the
// thrust, the formation surveyed along the whole reference every 0.05 s, the funnels against
// the initial errors, the attitude loop against the sensing delay); on the paper scenario
// (its 4th-order filter integrated by RK4 over the 40 s) and on the generator's team of N.
void feasibility_bench(benchmark::State& st, const Scenario& s) {
  for (auto _ : st) {
    const Feasibility f = check_feasibility(s);
    benchmark::DoNotOptimize(f.feasible);
  }
  st.SetItemsProcessed(st.iterations());
}

const bool registered = [] {
  benchmark::RegisterBenchmark("Feasibility/paper", [](benchmark::State& s) {
    feasibility_bench(s, paper_reference().scenario);
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("Feasibility/team", [](benchmark::State& s) {
    feasibility_bench(s, cached_team(static_cast<int>(s.range(0))).scenario);
  })->Arg(4)->Arg(16)->Unit(benchmark::kMillisecond);
  register_sweep("ReferenceSample/balanced", [](benchmark::State& s) {
    reference_sample_bench(s, FormationKind::kBalanced);
  });
  register_sweep("ReferenceSample/balanced+filter", [](benchmark::State& s) {
    reference_sample_bench(s, FormationKind::kBalancedFiltered);
  });
  register_sweep("ReferenceSample/lookahead", [](benchmark::State& s) {
    reference_sample_bench(s, FormationKind::kLookahead);
  });
  benchmark::RegisterBenchmark("ReferenceSample/paper", paper_sample_bench);
  benchmark::RegisterBenchmark("ReferenceFilter/paper/derivative", paper_filter_derivative_bench);
  benchmark::RegisterBenchmark("ExpressionEval/path_y", expression_bench)
      ->Arg(0)->Arg(kRefOrder)->Arg(kFormationOrder);
  benchmark::RegisterBenchmark("ExpressionEval/paper", paper_expression_bench)
      ->ArgsProduct({{0, kRefOrder, kFormationOrder}, {0, 1, 2}});
  return true;
}();

}  // namespace
}  // namespace cotrans::bench
