#pragma once
// One sweep member's flight and its row of members.csv; members.csv read back; summary.json
// of a sweep (format: docs/sweep.md, "Outputs").
//
// This is the whole API a batch driver needs (the `cotrans sweep` command, or a cluster
// scheduler running chunks of members elsewhere and merging their rows):
//   load_sweep_file()              -> SweepPlan           (src/io/sweep_file.h)
//   run_member(plan, k)            -> MemberRow           (any thread; member k alone)
//   format_member_row(plan, row)   -> one CSV line        (members_csv_header() first)
//   parse_members_csv(text)        -> MembersTable        (rows from any number of files)
//   sweep_summary(plan, table, run)-> summary.json tree
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "cotrans/sweep.h"
#include "io/sweep_file.h"

namespace cotrans::io {

struct MemberRow {
  long member = 0;
  sweep::Verdict verdict = sweep::Verdict::kHeld;
  std::vector<std::string> factor_cells;  ///< draw_cells(): one per factor column
  std::optional<Summary> summary;         ///< the flight's (held, crossed, failed)
  std::string reason;
  std::uint64_t disturbance_seed = 0;
  double wall_time = 0.0;  ///< seconds: building the scenario, preflight, flight
};

/// Member k: its draw, its scenario (member_scenario), preflight() (refused), feasibility()
/// (infeasible: told apart before the flight, include/cotrans/feasibility.h), then simulate() without
/// a trajectory sink -- what `cotrans run --summary-only` does. Never throws for a bad draw:
/// an infeasible draw, a refused start and a numerical failure are verdicts with a reason.
MemberRow run_member(const SweepPlan& plan, long k);

/// Runs `members` on `jobs` threads (each takes the next member when it is free) and calls
/// on_row for each finished member, one call at a time, in finishing order. When *stop
/// becomes true no new member starts; the members in flight finish and are reported.
/// Returns the number of members run.
long run_members(const SweepPlan& plan, const std::vector<long>& members, int jobs,
                 const std::function<void(const MemberRow&)>& on_row,
                 const std::atomic<bool>* stop = nullptr);

/// Column names of members.csv, in order (docs/sweep.md).
std::vector<std::string> members_csv_columns(const SweepPlan& plan);
/// The header line, '\n' included.
std::string members_csv_header(const SweepPlan& plan);
/// One row as a CSV line ('\n' included): numbers in round-trip form ({:.17g}), empty cells
/// where not applicable, text quoted when it holds a comma, quote or line break.
std::string format_member_row(const SweepPlan& plan, const MemberRow& row);

/// members.csv as cells. A last line without its '\n' (a sweep killed while writing) is
/// dropped and counted in torn_bytes; complete_bytes is where the complete rows end.
struct MembersTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  std::size_t complete_bytes = 0;
  std::size_t torn_bytes = 0;
  int find(std::string_view column) const;
};
/// Errors (naming source and line) for a row whose cell count is not the header's or whose
/// member is not a whole number. Duplicate members: the first row is kept.
std::optional<std::string> parse_members_csv(std::string_view text, const std::string& source,
                                             MembersTable& out);

/// How the sweep was run, for summary.json.
struct SweepRunInfo {
  std::string command;   ///< the command line that made it
  std::string out_dir;   ///< the output folder (for the worst members' replay commands)
  double wall_time = 0;  ///< seconds of this session (a resumed sweep: since the resume)
  long members_run = 0;  ///< members flown in this session
  int jobs = 1;
  bool complete = false;  ///< every member has a row
};

/// summary.json (schema cotrans.sweep/1): counts, success rate with its 95 % Wilson interval
/// (infeasible members excluded, counted), success per factor bin, worst-ratio quantiles,
/// the 10 worst members with the command that replays each, factor influence.
nlohmann::ordered_json sweep_summary(const SweepPlan& plan, const MembersTable& table,
                                     const SweepRunInfo& run);

}  // namespace cotrans::io
