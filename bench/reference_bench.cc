// The references (reference.h): one ReferenceGenerator::sample (p_dL, Theta_dL, psi_di, the
// formation e_di, p_di, T_di and the bounds Omega, all with exact derivatives) for the three
// formation kinds, and one expression evaluation of the payload path alone.
#include <benchmark/benchmark.h>

#include "bench_util.h"

namespace cotrans::bench {
namespace {

// sample() at times walking along the 40 s flight (1 ms apart, wrapping), so every branch a
// flight takes is taken.
void reference_sample_bench(benchmark::State& st, FormationKind kind) {
  const Team& team = cached_team(static_cast<int>(st.range(0)), kind);
  ReferenceSample ref = team.gen->make_sample();
  const double* xf = filter_state_or_null(team);
  long k = 0;
  AllocationCounter allocs(st);
  for (auto _ : st) {
    const double t = 1e-3 * static_cast<double>(k++ % 40000);
    if (!team.gen->sample(t, ref, nullptr, xf)) {
      st.SkipWithError("sample failed");
      break;
    }
    benchmark::DoNotOptimize(ref.p_di[0].data());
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

const bool registered = [] {
  register_sweep("ReferenceSample/balanced", [](benchmark::State& s) {
    reference_sample_bench(s, FormationKind::kBalanced);
  });
  register_sweep("ReferenceSample/balanced+filter", [](benchmark::State& s) {
    reference_sample_bench(s, FormationKind::kBalancedFiltered);
  });
  register_sweep("ReferenceSample/lookahead", [](benchmark::State& s) {
    reference_sample_bench(s, FormationKind::kLookahead);
  });
  benchmark::RegisterBenchmark("ExpressionEval/path_y", expression_bench)
      ->Arg(0)->Arg(kRefOrder)->Arg(kFormationOrder);
  return true;
}();

}  // namespace
}  // namespace cotrans::bench
