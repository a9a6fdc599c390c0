// The output folder of a sweep; see sweep_folder.h.
#include "io/sweep_folder.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "io/atomic_file.h"

namespace cotrans::io {
namespace fs = std::filesystem;

namespace {

// The rows of this sweep already in dir/members.csv, when summary.json says it is this sweep.
std::optional<std::string> resume_rows(const SweepPlan& plan, const fs::path& dir,
                                       SweepFolder* out, const FolderFlags& flags) {
  const fs::path csv = dir / "members.csv";
  const auto prior = read_whole_file((dir / "summary.json").string());
  const nlohmann::json s = prior ? nlohmann::json::parse(*prior, nullptr, false) : nlohmann::json();
  const std::string want = fmt::format("{:016x}", plan.fingerprint);
  if (!s.is_object() || !s.contains("sweep") || !s["sweep"].is_object() ||
      s["sweep"].value("fingerprint", "") != want)
    return fmt::format("{}: was written by a different sweep file or base scenario (its summary.json's "
                       "fingerprint is not {}); choose another folder ({}) or start again ({})",
                       dir.string(), want, flags.out, flags.replace);
  MembersTable t;
  if (auto err = parse_members_csv(read_whole_file(csv.string()).value_or(""), csv.string(), t)) return err;
  if (t.columns != members_csv_columns(plan))
    return fmt::format("{}: its columns are not this sweep's; choose another folder ({}) or start "
                       "again ({})", csv.string(), flags.out, flags.replace);
  for (const auto& r : t.rows) out->done.insert(std::stol(r[0]));
  out->keep_bytes = t.complete_bytes;
  return std::nullopt;
}

}  // namespace

std::optional<std::string> prepare_sweep_folder(const SweepPlan& plan, const fs::path& dir,
                                                FolderMode mode, SweepFolder* out,
                                                const FolderFlags& flags) {
  *out = SweepFolder{dir, 0, {}};
  std::error_code ec;
  if (mode == FolderMode::kResume && fs::exists(dir / "members.csv", ec))
    return resume_rows(plan, dir, out, flags);
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    if (mode != FolderMode::kReplace)
      return fmt::format("output folder {} exists; continue it ({}), replace it ({}) or choose "
                         "another ({})", dir.string(), flags.resume, flags.replace, flags.out);
    fs::remove_all(dir, ec);
    if (ec) return fmt::format("cannot remove {}: {}", dir.string(), ec.message());
  }
  fs::create_directories(dir, ec);
  if (ec) return fmt::format("cannot create {}: {}", dir.string(), ec.message());
  return std::nullopt;
}

MembersFile::~MembersFile() { close(); }

bool MembersFile::open(const fs::path& path, std::size_t keep_bytes, const std::string& header,
                       std::string* error) {
  close();
  auto fail = [&] {
    *error = fmt::format("{}: {}", path.string(), std::strerror(errno));
    close();
    return false;
  };
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) return fail();
  if (::ftruncate(fd_, static_cast<off_t>(keep_bytes)) != 0 || ::lseek(fd_, 0, SEEK_END) < 0)
    return fail();
  if (keep_bytes == 0 && !write(header)) return fail();
  sync();
  return true;
}

bool MembersFile::write(const std::string& line) {
  if (fd_ < 0) return false;
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    done += static_cast<std::size_t>(n);
  }
  ++unsynced_;
  const std::chrono::duration<double> since = std::chrono::steady_clock::now() - last_sync_;
  if (unsynced_ >= kSyncRows || since.count() >= kSyncSeconds) sync();
  return true;
}

void MembersFile::sync() {
  if (fd_ >= 0) ::fsync(fd_);
  unsynced_ = 0;
  last_sync_ = std::chrono::steady_clock::now();
}

void MembersFile::close() {
  if (fd_ < 0) return;
  sync();
  ::close(fd_);
  fd_ = -1;
}

std::optional<std::string> write_sweep_summary(const SweepPlan& plan, const fs::path& dir,
                                               const SweepRunInfo& run,
                                               nlohmann::ordered_json* summary) {
  MembersTable t;
  const fs::path csv = dir / "members.csv";
  const auto text = read_whole_file(csv.string());
  if (!text) return fmt::format("cannot read {}", csv.string());
  if (auto err = parse_members_csv(*text, csv.string(), t)) return err;
  const nlohmann::ordered_json s = sweep_summary(plan, t, run);
  std::string err;
  if (!write_file_atomic((dir / "summary.json").string(), s.dump(2) + "\n", &err))
    return fmt::format("writing {}: {}", (dir / "summary.json").string(), err);
  if (summary) *summary = s;
  return std::nullopt;
}

}  // namespace cotrans::io
