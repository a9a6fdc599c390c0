// Sweep members: the flight of one member, members.csv rows, summary.json (docs/sweep.md).
#include "io/sweep_members.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <thread>
#include <set>

#include <fmt/format.h>

#include "cotrans/feasibility.h"
#include "cotrans/version.h"

namespace cotrans::io {

namespace {
using json = nlohmann::ordered_json;

// The columns after the factors, before wall_time (docs/sweep.md lists their meaning).
const std::vector<std::string> kOutcomeColumns = {
    "first_violation_time", "first_violation_family", "worst_ratio_payload", "worst_ratio_uav",
    "worst_ratio_separation", "last10_d_eL", "last10_d_ei", "last10_d_eij", "last10_true_d_eL",
    "last10_true_d_ei", "last10_true_d_eij", "min_tension", "slack_events", "max_thrust",
    "time_saturated", "simulated_time"};

std::string num(double v) { return fmt::format("{:.17g}", v); }
std::string opt(const std::optional<double>& v) { return v ? num(*v) : std::string(); }

std::string quote(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (const char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}
}  // namespace

MemberRow run_member(const SweepPlan& plan, long k) {
  const auto t0 = std::chrono::steady_clock::now();
  MemberRow row;
  row.member = k;
  const MemberDraw draw = draw_member(plan, k);
  row.factor_cells = draw_cells(plan, draw);
  row.disturbance_seed = draw.disturbance_seed;
  Scenario sc;
  if (auto why = member_scenario(plan, draw, sc)) {
    row.verdict = sweep::Verdict::kInfeasible;
    row.reason = *why;
  } else if (auto refusal = preflight(sc)) {
    row.verdict = sweep::Verdict::kRefused;
    row.reason = *refusal;
  } else if (auto unflyable = feasibility(sc)) {  // told apart before the flight
    row.verdict = sweep::Verdict::kInfeasible;
    row.reason = "feasibility: " + *unflyable;
  } else {
    const sweep::MemberOutcome o = sweep::outcome_of(simulate(sc, nullptr));
    row.verdict = o.verdict;
    row.reason = o.reason;
    row.summary = o.summary;
  }
  row.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return row;
}

long run_members(const SweepPlan& plan, const std::vector<long>& members, int jobs,
                 const std::function<void(const MemberRow&)>& on_row, const std::atomic<bool>* stop) {
  std::atomic<std::size_t> next{0};
  std::atomic<long> done{0};
  std::mutex mu;
  auto worker = [&] {
    for (;;) {
      if (stop && stop->load()) return;
      const std::size_t i = next.fetch_add(1);
      if (i >= members.size()) return;
      const MemberRow row = run_member(plan, members[i]);
      std::lock_guard<std::mutex> lock(mu);
      on_row(row);
      ++done;
    }
  };
  const int threads = std::max(1, std::min<int>(jobs, static_cast<int>(members.size())));
  std::vector<std::thread> pool;
  for (int j = 1; j < threads; ++j) pool.emplace_back(worker);
  worker();  // the calling thread is one of the workers
  for (auto& t : pool) t.join();
  return done.load();
}

std::vector<std::string> members_csv_columns(const SweepPlan& plan) {
  std::vector<std::string> c = {"member", "held", "verdict"};
  for (const std::string& f : plan.factor_columns()) c.push_back(f);
  c.insert(c.end(), kOutcomeColumns.begin(), kOutcomeColumns.end());
  if (plan.disturbance_seed) c.push_back("disturbance_seed");
  c.push_back("reason");
  c.push_back("wall_time");
  return c;
}

std::string members_csv_header(const SweepPlan& plan) {
  std::string h;
  for (const std::string& c : members_csv_columns(plan)) h += (h.empty() ? "" : ",") + quote(c);
  return h + "\n";
}

std::string format_member_row(const SweepPlan& plan, const MemberRow& row) {
  std::vector<std::string> cells = {std::to_string(row.member),
                                    row.verdict == sweep::Verdict::kHeld ? "true" : "false",
                                    sweep::verdict_name(row.verdict)};
  cells.insert(cells.end(), row.factor_cells.begin(), row.factor_cells.end());
  if (const Summary* s = row.summary ? &*row.summary : nullptr) {
    const auto& v = s->first_violation;
    cells.push_back(v ? num(v->time) : "");
    cells.push_back(v ? family_name(v->family) : "");
    for (const FamilyStats* f : {&s->payload, &s->uav, &s->separation}) cells.push_back(num(f->worst_ratio));
    for (const TailStats* t : {&s->d_eL, &s->d_ei, &s->d_eij_abs}) cells.push_back(opt(t->last_10s_max));
    for (const TailStats* t : {&s->true_d_eL, &s->true_d_ei, &s->true_d_eij_abs})
      cells.push_back(opt(t->last_10s_max));
    cells.push_back(num(s->min_tension));
    cells.push_back(std::to_string(s->slack_events));
    cells.push_back(num(s->max_commanded_thrust));
    cells.push_back(num(s->time_saturated));
    cells.push_back(num(s->simulated_time));
  } else {
    cells.insert(cells.end(), kOutcomeColumns.size(), std::string());
  }
  if (plan.disturbance_seed) cells.push_back(std::to_string(row.disturbance_seed));
  cells.push_back(row.reason);
  cells.push_back(fmt::format("{:.6f}", row.wall_time));
  std::string line;
  for (std::size_t i = 0; i < cells.size(); ++i) line += (i ? "," : "") + quote(cells[i]);
  return line + "\n";
}

int MembersTable::find(std::string_view column) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == column) return static_cast<int>(i);
  return -1;
}

std::optional<std::string> parse_members_csv(std::string_view text, const std::string& source,
                                             MembersTable& out) {
  out = MembersTable{};
  std::vector<std::vector<std::string>> records;
  std::vector<int> lines;
  std::size_t i = 0;
  int line = 1;
  while (i < text.size()) {  // one record per iteration (RFC 4180 quoting)
    std::vector<std::string> cells(1);
    const int start_line = line;
    bool quoted = false, ended = false;
    for (; i < text.size(); ++i) {
      const char c = text[i];
      if (quoted) {
        if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') { cells.back() += '"'; ++i; }
        else if (c == '"') quoted = false;
        else { if (c == '\n') ++line; cells.back() += c; }
      } else if (c == '"') quoted = true;
      else if (c == ',') cells.emplace_back();
      else if (c == '\n') { ++line; ++i; ended = true; break; }
      else if (c != '\r') cells.back() += c;
    }
    if (!ended) {  // a torn last line
      out.torn_bytes = text.size() - out.complete_bytes;
      break;
    }
    out.complete_bytes = i;
    records.push_back(std::move(cells));
    lines.push_back(start_line);
  }
  if (records.empty()) return fmt::format("{}: no header line", source);
  out.columns = records.front();
  if (out.find("member") != 0) return fmt::format("{}:1: the first column must be 'member'", source);
  std::set<long> seen;
  for (std::size_t r = 1; r < records.size(); ++r) {
    if (records[r].size() != out.columns.size())
      return fmt::format("{}:{}: {} cells, the header has {}", source, lines[r], records[r].size(),
                         out.columns.size());
    const std::string& m = records[r][0];
    if (m.empty() || m.find_first_not_of("0123456789") != std::string::npos)
      return fmt::format("{}:{}: member '{}' is not a whole number", source, lines[r], m);
    if (seen.insert(std::stol(m)).second) out.rows.push_back(std::move(records[r]));
  }
  return std::nullopt;
}

// ------------------------------------------------------------------------- summary.json

namespace {

struct Row {
  long member = 0;
  sweep::Verdict verdict = sweep::Verdict::kHeld;
  std::array<std::optional<double>, 3> ratio;  // payload, uav, separation
  std::string family, reason;
};

std::optional<double> number_cell(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0') return std::nullopt;
  return v;
}

json interval_json(long held, long n) {
  const sweep::Interval ci = sweep::wilson_interval(held, n);
  return json{{"held", held}, {"n", n}, {"rate", n > 0 ? json(static_cast<double>(held) / static_cast<double>(n)) : json(nullptr)},
              {"ci95", json::array({ci.lo, ci.hi})}};
}

std::string label(double lo, double hi) { return fmt::format("{:.3g}\u2013{:.3g}", lo, hi); }

// Success against one factor column: one bin per value (discrete factors, text), else 10
// equal bins over the drawn range (log-spaced for loguniform / lognormal draws).
json factor_bins(const SweepFactor& f, const std::vector<std::string>& cells, const std::vector<Row>& rows,
                 double* spread) {
  json bins = json::array();
  std::vector<std::optional<double>> x(cells.size());
  bool numeric = true;
  for (std::size_t r = 0; r < cells.size(); ++r) {
    x[r] = number_cell(cells[r]);
    numeric = numeric && (x[r] || cells[r].empty());
  }
  std::set<std::string> distinct(cells.begin(), cells.end());
  const bool discrete = f.dist.discrete() || !numeric || distinct.size() <= 10;
  std::vector<std::pair<long, long>> counts;  // (held, n)
  std::vector<json> heads;
  if (discrete) {
    std::vector<std::string> order(distinct.begin(), distinct.end());
    if (numeric) std::sort(order.begin(), order.end(), [](const std::string& a, const std::string& b) {
      return std::strtod(a.c_str(), nullptr) < std::strtod(b.c_str(), nullptr); });
    for (const std::string& v : order) {
      long held = 0, n = 0;
      for (std::size_t r = 0; r < cells.size(); ++r)
        if (cells[r] == v) { ++n; held += rows[r].verdict == sweep::Verdict::kHeld; }
      json h = json{{"value", numeric ? json(std::strtod(v.c_str(), nullptr)) : json(v)}, {"label", v}};
      if (numeric) { h["lo"] = h["value"]; h["hi"] = h["value"]; }
      heads.push_back(h);
      counts.emplace_back(held, n);
    }
  } else {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& v : x) if (v) { lo = std::min(lo, *v); hi = std::max(hi, *v); }
    const std::vector<double> edges = sweep::bin_edges(lo, hi, 10, f.dist.log_scale());
    counts.assign(edges.size() - 1, {0, 0});
    for (std::size_t r = 0; r < cells.size(); ++r) {
      if (!x[r]) continue;
      auto& c = counts[static_cast<std::size_t>(sweep::bin_index(edges, *x[r]))];
      ++c.second;
      c.first += rows[r].verdict == sweep::Verdict::kHeld;
    }
    for (std::size_t b = 0; b + 1 < edges.size(); ++b)
      heads.push_back(json{{"lo", edges[b]}, {"hi", edges[b + 1]}, {"label", label(edges[b], edges[b + 1])}});
  }
  double rmin = 2, rmax = -1;
  for (std::size_t b = 0; b < heads.size(); ++b) {
    json bin = heads[b];
    const json stats = interval_json(counts[b].first, counts[b].second);
    for (const auto& [k, v] : stats.items()) bin[k] = v;
    bins.push_back(bin);
    if (counts[b].second >= 5) {
      const double rate = static_cast<double>(counts[b].first) / counts[b].second;
      rmin = std::min(rmin, rate);
      rmax = std::max(rmax, rate);
    }
  }
  *spread = rmax >= rmin ? rmax - rmin : 0.0;
  return bins;
}

double worst_of(const Row& r) {
  if (r.verdict == sweep::Verdict::kFailed || r.verdict == sweep::Verdict::kRefused)
    return std::numeric_limits<double>::infinity();
  double w = -std::numeric_limits<double>::infinity();
  for (const auto& v : r.ratio) if (v) w = std::max(w, *v);
  return w;
}

json factors_json(const SweepPlan& plan) {
  json a = json::array();
  for (const SweepFactor& f : plan.factors) {
    json j{{"key", f.key}, {"distribution", f.scale ? "scale" : f.dist.name()}};
    if (f.scale) j["of"] = f.dist.name();
    if (!f.values.empty()) j["params"] = f.values;
    else j["params"] = f.dist.params;
    if (f.dist.truncate) j["truncate"] = json::array({(*f.dist.truncate)[0], (*f.dist.truncate)[1]});
    j["column"] = f.columns.front();
    if (f.columns.size() > 1) j["columns"] = f.columns;
    a.push_back(j);
  }
  return a;
}

std::vector<Row> summary_rows(const MembersTable& t) {
  const int cv = t.find("verdict"), cf = t.find("first_violation_family"), cr = t.find("reason");
  const std::array<int, 3> cw = {t.find("worst_ratio_payload"), t.find("worst_ratio_uav"),
                                 t.find("worst_ratio_separation")};
  std::vector<Row> rows;
  for (const auto& cells : t.rows) {
    Row r;
    r.member = std::stol(cells[0]);
    r.verdict = cv >= 0 ? sweep::parse_verdict(cells[static_cast<std::size_t>(cv)]).value_or(sweep::Verdict::kFailed)
                        : sweep::Verdict::kFailed;
    for (int k = 0; k < 3; ++k)
      if (cw[static_cast<std::size_t>(k)] >= 0) r.ratio[static_cast<std::size_t>(k)] = number_cell(cells[static_cast<std::size_t>(cw[static_cast<std::size_t>(k)])]);
    if (cf >= 0) r.family = cells[static_cast<std::size_t>(cf)];
    if (cr >= 0) r.reason = cells[static_cast<std::size_t>(cr)];
    rows.push_back(std::move(r));
  }
  return rows;
}

json quantiles_json(const std::vector<Row>& rows) {
  json q;
  const char* names[] = {"payload", "uav", "separation"};
  for (std::size_t k = 0; k < 3; ++k) {
    std::vector<double> v;
    for (const Row& r : rows) if (r.ratio[k]) v.push_back(*r.ratio[k]);
    std::sort(v.begin(), v.end());
    json e{{"n", v.size()}};
    for (const auto& [n, p] : std::vector<std::pair<const char*, double>>{{"p05", 0.05}, {"p25", 0.25}, {"p50", 0.5}, {"p75", 0.75}, {"p95", 0.95}})
      e[n] = v.empty() ? json(nullptr) : json(sweep::quantile_sorted(v, p));
    e["max"] = v.empty() ? json(nullptr) : json(v.back());
    q[names[k]] = e;
  }
  return q;
}

json worst_members_json(const SweepPlan& plan, const std::vector<Row>& rows, const std::string& out_dir) {
  std::vector<const Row*> order;
  for (const Row& r : rows) if (r.verdict != sweep::Verdict::kInfeasible) order.push_back(&r);
  std::stable_sort(order.begin(), order.end(), [](const Row* a, const Row* b) {
    const double wa = worst_of(*a), wb = worst_of(*b);
    return wa != wb ? wa > wb : a->member < b->member;
  });
  json a = json::array();
  const char* names[] = {"payload", "uav", "separation"};
  for (std::size_t i = 0; i < order.size() && i < 10; ++i) {
    const Row& r = *order[i];
    const double w = worst_of(r);
    std::string family = r.family;
    if (family.empty() && std::isfinite(w))
      for (std::size_t k = 0; k < 3; ++k) if (r.ratio[k] && *r.ratio[k] == w) { family = names[k]; break; }
    a.push_back(json{{"member", r.member}, {"verdict", sweep::verdict_name(r.verdict)},
                     {"worst_ratio", std::isfinite(w) ? json(w) : json(nullptr)}, {"family", family},
                     {"reason", r.reason},
                     {"command", fmt::format("cotrans sweep {} --member {} --out {}/member-{}", plan.file, r.member, out_dir, r.member)}});
  }
  return a;
}

}  // namespace

json sweep_summary(const SweepPlan& plan, const MembersTable& table, const SweepRunInfo& run) {
  const std::vector<Row> rows = summary_rows(table);
  std::map<sweep::Verdict, long> n;
  for (const Row& r : rows) ++n[r.verdict];
  json j;
  j["schema"] = "cotrans.sweep/1";
  j["tool"] = json{{"version", kVersion}, {"git_commit", kGitCommit}};
  j["sweep"] = json{{"file", plan.file}, {"name", plan.name}, {"seed", plan.seed}, {"count", plan.count},
                    {"mode", plan.grid ? "grid" : "monte_carlo"}, {"base", plan.base_label},
                    {"told", told_name(plan.told)},
                    {"fingerprint", fmt::format("{:016x}", plan.fingerprint)}};
  if (plan.grid) j["sweep"]["repeat"] = plan.repeat;
  j["command"] = run.command;
  j["factors"] = factors_json(plan);
  const long infeasible = n[sweep::Verdict::kInfeasible];
  j["counts"] = json{{"members", plan.count}, {"done", rows.size()}, {"held", n[sweep::Verdict::kHeld]},
                     {"crossed", n[sweep::Verdict::kCrossed]}, {"failed", n[sweep::Verdict::kFailed]},
                     {"refused", n[sweep::Verdict::kRefused]}, {"infeasible", infeasible}};
  json success = interval_json(n[sweep::Verdict::kHeld], static_cast<long>(rows.size()) - infeasible);
  success["method"] = "wilson";
  success["excludes"] = json::array({"infeasible"});
  j["success"] = success;
  // Per factor: bins over the members that could be built (infeasible ones excluded).
  std::vector<Row> feasible;
  std::vector<std::size_t> feasible_index;
  for (std::size_t r = 0; r < rows.size(); ++r)
    if (rows[r].verdict != sweep::Verdict::kInfeasible) { feasible.push_back(rows[r]); feasible_index.push_back(r); }
  std::vector<double> worst;
  for (const Row& r : feasible) worst.push_back(worst_of(r) == std::numeric_limits<double>::infinity() ? 1e300 : worst_of(r));
  json by = json::array(), influence = json::array();
  for (const SweepFactor& f : plan.factors) {
    for (const std::string& column : f.columns) {
      const int c = table.find(column);
      if (c < 0) continue;
      std::vector<std::string> cells;
      std::vector<double> xs, ys;
      for (std::size_t i = 0; i < feasible.size(); ++i) {
        cells.push_back(table.rows[feasible_index[i]][static_cast<std::size_t>(c)]);
        if (auto v = number_cell(cells.back()); v && std::isfinite(worst[i])) { xs.push_back(*v); ys.push_back(worst[i]); }
      }
      double spread = 0.0;
      by.push_back(json{{"key", f.key}, {"column", column}, {"bins", factor_bins(f, cells, feasible, &spread)}});
      const double rho = sweep::spearman(xs, ys);
      influence.push_back(json{{"key", f.key}, {"column", column}, {"score", spread},
                               {"rank_correlation", std::isfinite(rho) ? json(rho) : json(nullptr)}});
    }
  }
  std::stable_sort(influence.begin(), influence.end(), [](const json& a, const json& b) {
    const double ra = a["rank_correlation"].is_null() ? 0.0 : std::abs(a["rank_correlation"].get<double>());
    const double rb = b["rank_correlation"].is_null() ? 0.0 : std::abs(b["rank_correlation"].get<double>());
    return a["score"].get<double>() != b["score"].get<double>() ? a["score"].get<double>() > b["score"].get<double>() : ra > rb;
  });
  j["by_factor"] = by;
  j["worst_ratio_quantiles"] = quantiles_json(rows);
  j["worst_members"] = worst_members_json(plan, rows, run.out_dir);
  j["influence"] = influence;
  j["wall_time"] = run.wall_time;
  j["members_run"] = run.members_run;
  j["members_per_second"] = run.wall_time > 0 ? static_cast<double>(run.members_run) / run.wall_time : 0.0;
  j["jobs"] = run.jobs;
  j["complete"] = run.complete;
  return j;
}

}  // namespace cotrans::io
