#include "io/atomic_file.h"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <unistd.h>

namespace cotrans::io {

namespace {
std::atomic<int> g_counter{0};
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  const std::filesystem::path p(path_);
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : ".";
  temp_ = (dir / fmt::format(".{}.tmp-{}-{}", p.filename().string(), static_cast<long>(::getpid()),
                             g_counter.fetch_add(1)))
              .string();
  on_signal_.emplace(temp_);
  file_ = std::fopen(temp_.c_str(), "wb");
  if (!file_) error_ = fmt::format("cannot create {}: {}", temp_, std::strerror(errno));
}

AtomicFile::~AtomicFile() {
  if (!committed_) discard();
}

bool AtomicFile::write(std::string_view data) {
  if (!file_) return false;
  if (data.empty()) return true;
  if (std::fwrite(data.data(), 1, data.size(), file_) != data.size()) {
    error_ = fmt::format("cannot write {}: {}", temp_, std::strerror(errno));
    return false;
  }
  return true;
}

bool AtomicFile::commit() {
  if (!file_ || !ok()) {
    discard();
    return false;
  }
  // No fsync: the rename makes the file appear whole to readers; durability across a power
  // loss is not worth the cost on large trajectories.
  bool good = std::fflush(file_) == 0;
  const int saved = errno;
  good = (std::fclose(file_) == 0) && good;
  file_ = nullptr;
  if (!good) {
    error_ = fmt::format("cannot write {}: {}", temp_, std::strerror(saved));
    discard();
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  if (ec) {
    error_ = fmt::format("cannot rename {} to {}: {}", temp_, path_, ec.message());
    discard();
    return false;
  }
  committed_ = true;
  on_signal_.reset();
  return true;
}

void AtomicFile::discard() {
  if (file_) {
    std::fclose(file_);
    file_ = nullptr;
  }
  if (!committed_ && !temp_.empty()) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
  on_signal_.reset();
}

bool write_file_atomic(const std::string& path, std::string_view contents, std::string* error) {
  AtomicFile f(path);
  if (f.ok() && f.write(contents) && f.commit()) return true;
  if (error) *error = f.error();
  return false;
}

std::optional<std::string> read_whole_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace cotrans::io
