#include "io/signal_cleanup.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <mutex>

namespace cotrans::io {

namespace {

constexpr int kSlots = 32;
constexpr std::size_t kPathMax = 4096;

constexpr int kMaxDepth = 2;

// state: 0 free, 1 being filled, 2 armed (the handler reads armed slots only).
struct Slot {
  std::atomic<int> state{0};
  char path[kPathMax] = {};
};
Slot g_slots[kSlots];

// linux_dirent64 as the kernel fills it (getdents64 is a raw system call: no allocation).
struct Dirent64 {
  unsigned long long d_ino;
  long long d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[1];
};

bool is_dot(const char* n) { return n[0] == '.' && (n[1] == 0 || (n[1] == '.' && n[2] == 0)); }

// Empties the folder open as `fd`, descending `depth` more levels; async-signal-safe. One
// static buffer per level (the handler runs once: it resets itself before re-raising).
void empty_folder(int fd, int depth) {
  alignas(8) static char bufs[kMaxDepth + 1][4096];
  char* buf = bufs[depth];
  for (;;) {
    const long n = ::syscall(SYS_getdents64, fd, buf, sizeof bufs[0]);
    if (n <= 0) return;
    bool removed_any = false;
    for (long off = 0; off < n;) {
      const auto* d = reinterpret_cast<const Dirent64*>(buf + off);
      off += d->d_reclen;
      if (is_dot(d->d_name)) continue;
      if (::unlinkat(fd, d->d_name, 0) == 0) {
        removed_any = true;
        continue;
      }
      if (depth > 0) {
        const int sub = ::openat(fd, d->d_name, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (sub >= 0) {
          empty_folder(sub, depth - 1);
          ::close(sub);
        }
      }
      if (::unlinkat(fd, d->d_name, AT_REMOVEDIR) == 0) removed_any = true;
    }
    // Entries removed while reading: read again from the start until nothing is left.
    if (removed_any) ::lseek(fd, 0, SEEK_SET);
  }
}

void on_signal(int sig) {
  for (Slot& s : g_slots) {
    if (s.state.load(std::memory_order_acquire) != 2) continue;
    if (::unlink(s.path) == 0) continue;
    const int fd = ::open(s.path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
      empty_folder(fd, kMaxDepth);
      ::close(fd);
      ::rmdir(s.path);
    }
  }
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

void install_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&sa.sa_mask, sig);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      // Only a default disposition is replaced: a signal the parent set to be ignored (nohup)
      // stays ignored, and a host's own handler (Python's SIGINT -> KeyboardInterrupt, a
      // robot's shutdown hook) is left alone.
      if (::sigaction(sig, nullptr, &old) != 0 || (old.sa_flags & SA_SIGINFO) ||
          old.sa_handler != SIG_DFL)
        continue;
      ::sigaction(sig, &sa, nullptr);
    }
  });
}

}  // namespace

RemoveOnSignal::RemoveOnSignal(const std::string& path) {
  std::error_code ec;
  const std::string abs = std::filesystem::absolute(path, ec).string();
  if (ec || abs.size() + 1 > kPathMax) return;
  install_handlers();
  for (int k = 0; k < kSlots; ++k) {
    int expected = 0;
    if (!g_slots[k].state.compare_exchange_strong(expected, 1, std::memory_order_acquire)) continue;
    std::memcpy(g_slots[k].path, abs.c_str(), abs.size() + 1);
    g_slots[k].state.store(2, std::memory_order_release);
    slot_ = k;
    return;
  }
}

RemoveOnSignal::~RemoveOnSignal() { release(); }

void RemoveOnSignal::release() {
  if (slot_ >= 0) g_slots[slot_].state.store(0, std::memory_order_release);
  slot_ = -1;
}

}  // namespace cotrans::io
