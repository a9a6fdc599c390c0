#pragma once
// A synthetic sweep folder (members.csv + summary.json, cotrans.sweep/1) for the tests of the
// sweep page: members drawn from a simple known rule, so that every figure has content and the
// expected statistics are computed here independently of the sweep engine. Header-only; used by
// src/io/sweep_report_test.cc and report/test/sweep_fixture.cc (the browser test's folder).
//
// The rule, member k (its own std::mt19937_64 stream seeded seed + k):
//   payload.mass ~ uniform [1.6, 2.4]; quadrotors[*].inertia ~ scale, loguniform [0.1, 10];
//   team.N ~ choice [3, 4, 5, 6].
//   worst ratios: payload 0.35 + 0.5 (m - 1.6) / 0.8 + 0.1 u; uav 0.45 + 0.55 |log10 s| + 0.1 u;
//   separation 0.25 + 0.1 (6 - N) + 0.05 u.
//   s > 8: numerical failure (uav ratio +inf); N = 3 and m > 2.32: refused start (no ratios);
//   N = 4 and m > 2.36: infeasible (no ratios); otherwise held when every ratio is < 1.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace cotrans::testing {

struct FixtureMember {
  int member = 0;
  std::string verdict;
  double mass = 0, scale = 0;
  int N = 0;
  std::optional<double> payload, uav, separation;  ///< worst ratios (none: refused/infeasible)
  std::optional<double> violation_time;
  std::string family, reason;

  double worst() const {
    double w = -std::numeric_limits<double>::infinity();
    for (const auto& r : {payload, uav, separation})
      if (r) w = std::max(w, *r);
    return w;
  }
};

inline double fixture_uniform(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }

inline FixtureMember fixture_member(int k, std::uint64_t seed) {
  std::mt19937_64 g(seed + static_cast<std::uint64_t>(k));
  FixtureMember m;
  m.member = k;
  m.mass = 1.6 + 0.8 * fixture_uniform(g);
  m.scale = std::pow(10.0, -1.0 + 2.0 * fixture_uniform(g));
  m.N = 3 + static_cast<int>(g() % 4);
  const double u1 = fixture_uniform(g), u2 = fixture_uniform(g), u3 = fixture_uniform(g);
  if (m.N == 3 && m.mass > 2.32) {
    m.verdict = "refused";
    m.reason = "refused: rank(P) < 6 (Assumption 4), \"attachment points\" collinear";
    return m;
  }
  if (m.N == 4 && m.mass > 2.36) {
    m.verdict = "infeasible";
    m.reason = "infeasible: hover thrust 0.93 of F_M, above the 0.9 limit";
    return m;
  }
  m.payload = 0.35 + 0.5 * (m.mass - 1.6) / 0.8 + 0.1 * u1;
  m.uav = 0.45 + 0.55 * std::fabs(std::log10(m.scale)) + 0.1 * u2;
  m.separation = 0.25 + 0.1 * (6 - m.N) + 0.05 * u3;
  if (m.scale > 8) {
    m.verdict = "failed";
    m.uav = std::numeric_limits<double>::infinity();
    m.reason = "numerical failure at t = 3.25 s: state x1, vz1 not finite";
    return m;
  }
  if (m.worst() < 1) {
    m.verdict = "held";
    return m;
  }
  m.verdict = "crossed";
  m.violation_time = 2.0 + 30.0 * u1;
  m.family = *m.uav >= 1 ? "uav" : *m.payload >= 1 ? "payload" : "separation";
  return m;
}

inline std::string fixture_csv_number(const std::optional<double>& v) {
  if (!v) return "";
  return fmt::format("{:.17g}", *v);
}

inline std::string fixture_csv_text(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

/// 95 % Wilson score interval of `held` successes in `n` trials.
inline std::pair<double, double> fixture_wilson(int held, int n) {
  if (n == 0) return {0.0, 1.0};
  const double z = 1.959963984540054, p = static_cast<double>(held) / n, z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z / (1 + z2 / n) * std::sqrt(p * (1 - p) / n + z2 / (4.0 * n * n));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

inline nlohmann::ordered_json fixture_rate(int held, int n) {
  const auto [lo, hi] = fixture_wilson(held, n);
  nlohmann::ordered_json j;
  j["held"] = held;
  j["n"] = n;
  j["rate"] = n ? nlohmann::ordered_json(static_cast<double>(held) / n) : nlohmann::ordered_json();
  j["ci95"] = {lo, hi};
  return j;
}

/// A sweep folder of `count` members. With `complete` false only the first `done` members
/// (of `count`) are written, as after Ctrl-C. Returns the summary written.
inline nlohmann::ordered_json write_sweep_fixture(const std::filesystem::path& dir, int count,
                                                  std::uint64_t seed = 7, int done = -1) {
  using ojson = nlohmann::ordered_json;
  if (done < 0) done = count;
  std::vector<FixtureMember> ms;
  for (int k = 0; k < done; ++k) ms.push_back(fixture_member(k, seed));

  // members.csv, in a "finishing order" that is not the member order.
  std::ofstream csv(dir / "members.csv");
  csv << "member,held,verdict,payload.mass,quadrotors[*].inertia,team.N,first_violation_time,"
         "first_violation_family,worst_ratio_payload,worst_ratio_uav,worst_ratio_separation,"
         "last10_d_eL,last10_d_ei,last10_d_eij,min_tension,slack_events,max_thrust,"
         "time_saturated,reason,wall_time\n";
  for (int r = 0; r < done; ++r) {
    const FixtureMember& m = ms[r % 2 ? r - 1 : std::min(r + 1, done - 1)];  // pairs swapped
    const bool flown = m.payload.has_value();
    csv << fmt::format("{},{},{},{:.17g},{:.17g},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.17g}\n",
                       m.member, m.verdict == "held" ? "true" : "false", m.verdict, m.mass, m.scale,
                       m.N, fixture_csv_number(m.violation_time), m.family,
                       fixture_csv_number(m.payload), fixture_csv_number(m.uav),
                       fixture_csv_number(m.separation), flown ? "0.012" : "",
                       flown ? "0.021" : "", flown ? "0.004" : "", flown ? "3.5" : "",
                       flown ? "0" : "", flown ? "11.25" : "", flown ? "0" : "",
                       fixture_csv_text(m.reason), 0.05 + 0.001 * m.member);
  }
  csv.close();

  ojson s;
  s["schema"] = "cotrans.sweep/1";
  s["tool"] = {{"version", "0.1.0"}, {"git_commit", "fixture"}};
  s["sweep"] = {{"file", "sweeps/fixture.yaml"}, {"name", "fixture"}, {"seed", seed},
                {"count", count}, {"mode", "monte_carlo"}, {"base", "builtin: paper"}};
  s["command"] = "cotrans sweep sweeps/fixture.yaml --out out/sweeps/fixture";
  s["factors"] = ojson::array(
      {{{"key", "payload.mass"}, {"distribution", "uniform"}, {"params", {1.6, 2.4}}, {"column", "payload.mass"}},
       {{"key", "quadrotors[*].inertia"}, {"distribution", "scale"}, {"params", {"loguniform", 0.1, 10}},
        {"column", "quadrotors[*].inertia"}},
       {{"key", "team.N"}, {"distribution", "choice"}, {"params", {3, 4, 5, 6}}, {"column", "team.N"}}});
  int held = 0, crossed = 0, failed = 0, refused = 0, infeasible = 0;
  for (const auto& m : ms) {
    held += m.verdict == "held";
    crossed += m.verdict == "crossed";
    failed += m.verdict == "failed";
    refused += m.verdict == "refused";
    infeasible += m.verdict == "infeasible";
  }
  s["counts"] = {{"members", count}, {"done", done},   {"held", held},          {"crossed", crossed},
                 {"failed", failed}, {"refused", refused}, {"infeasible", infeasible}};
  ojson success = fixture_rate(held, done - infeasible);
  success["method"] = "wilson";
  success["excludes"] = {"infeasible"};
  s["success"] = success;

  // By factor: 10 equal bins of mass, 10 log bins of the scale, one bin per N.
  auto bins = [&](auto value, const std::vector<std::pair<double, double>>& edges, auto label) {
    ojson out = ojson::array();
    for (const auto& [lo, hi] : edges) {
      int n = 0, h = 0;
      for (const auto& m : ms) {
        const double v = value(m);
        // [lo, hi) (the last bin closed); a grid value's bin is lo == hi.
        const bool in = lo == hi ? v == lo : v >= lo && (v < hi || (v == hi && hi == edges.back().second));
        if (m.verdict == "infeasible" || !in) continue;
        ++n;
        h += m.verdict == "held";
      }
      ojson b = fixture_rate(h, n);
      b["lo"] = lo;
      b["hi"] = hi;
      b["label"] = label(lo, hi);
      out.push_back(b);
    }
    return out;
  };
  std::vector<std::pair<double, double>> mass_edges, scale_edges, n_edges;
  for (int b = 0; b < 10; ++b) {
    mass_edges.emplace_back(1.6 + 0.08 * b, 1.6 + 0.08 * (b + 1));
    scale_edges.emplace_back(std::pow(10.0, -1 + 0.2 * b), std::pow(10.0, -1 + 0.2 * (b + 1)));
  }
  for (int N = 3; N <= 6; ++N) n_edges.emplace_back(N, N);
  auto range_label = [](double lo, double hi) { return fmt::format("{:.3g}-{:.3g}", lo, hi); };
  ojson by_factor = ojson::array();
  by_factor.push_back({{"key", "payload.mass"}, {"column", "payload.mass"},
                       {"bins", bins([](const FixtureMember& m) { return m.mass; }, mass_edges, range_label)}});
  by_factor.push_back({{"key", "quadrotors[*].inertia"}, {"column", "quadrotors[*].inertia"},
                       {"bins", bins([](const FixtureMember& m) { return m.scale; }, scale_edges, range_label)}});
  by_factor.push_back({{"key", "team.N"}, {"column", "team.N"},
                       {"bins", bins([](const FixtureMember& m) { return static_cast<double>(m.N); }, n_edges,
                                     [](double lo, double) { return fmt::format("{}", lo); })}});
  s["by_factor"] = by_factor;

  // Quantiles (nearest rank) of each family's worst ratio over the members that have one.
  ojson q;
  for (const char* fam : {"payload", "uav", "separation"}) {
    std::vector<double> v;
    for (const auto& m : ms) {
      const auto& r = std::string(fam) == "payload" ? m.payload : std::string(fam) == "uav" ? m.uav : m.separation;
      if (r && std::isfinite(*r)) v.push_back(*r);
    }
    std::sort(v.begin(), v.end());
    auto at = [&](double p) { return v.empty() ? 0.0 : v[static_cast<std::size_t>(p * (v.size() - 1) + 0.5)]; };
    q[fam] = {{"p05", at(0.05)}, {"p25", at(0.25)}, {"p50", at(0.5)}, {"p75", at(0.75)}, {"p95", at(0.95)}, {"max", at(1)}};
  }
  s["worst_ratio_quantiles"] = q;

  // The 10 worst: highest worst ratio (a numerical failure counts as infinite).
  std::vector<const FixtureMember*> flown;
  for (const auto& m : ms)
    if (m.payload) flown.push_back(&m);
  std::stable_sort(flown.begin(), flown.end(), [](auto* a, auto* b) { return a->worst() > b->worst(); });
  ojson worst = ojson::array();
  for (std::size_t k = 0; k < std::min<std::size_t>(10, flown.size()); ++k) {
    const FixtureMember& m = *flown[k];
    worst.push_back({{"member", m.member}, {"verdict", m.verdict},
                     {"worst_ratio", std::isfinite(m.worst()) ? ojson(m.worst()) : ojson()},
                     {"family", m.family.empty() ? "uav" : m.family}, {"reason", m.reason},
                     {"command", fmt::format("cotrans sweep sweeps/fixture.yaml --member {} --out "
                                             "out/sweeps/fixture/member-{}", m.member, m.member)}});
  }
  s["worst_members"] = worst;
  // Influence: the spread of the per-bin success rate.
  ojson infl = ojson::array();
  for (const auto& f : by_factor) {
    double lo = 1, hi = 0;
    for (const auto& b : f["bins"])
      if (b["n"].get<int>() > 0) {
        lo = std::min(lo, b["rate"].get<double>());
        hi = std::max(hi, b["rate"].get<double>());
      }
    infl.push_back({{"key", f["key"]}, {"column", f["column"]}, {"score", std::max(0.0, hi - lo)}});
  }
  std::stable_sort(infl.begin(), infl.end(), [](const ojson& a, const ojson& b) {
    return a["score"].get<double>() > b["score"].get<double>();
  });
  s["influence"] = infl;
  s["wall_time"] = 12.5;
  s["members_per_second"] = done / 12.5;
  s["jobs"] = 2;
  s["complete"] = done == count;
  std::ofstream(dir / "summary.json") << s.dump(2) << "\n";
  return s;
}

}  // namespace cotrans::testing
