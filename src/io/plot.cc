#include "io/plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>

extern char** environ;

namespace cotrans::io {

namespace {
namespace fs = std::filesystem;

constexpr int kExitBadInput = 2;
constexpr int kExitNoMatplotlib = 3;

fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

bool is_executable(const fs::path& p) {
  return ::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p);
}

// Runs argv (no shell), returns the exit status (or -1) and the combined stdout + stderr.
int run_capture(const std::vector<std::string>& argv, std::string* output, std::string* error) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    *error = std::strerror(errno);
    return -1;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&fa, fds[1], STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, argv[0].c_str(), &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    *error = fmt::format("cannot start {}: {}", argv[0], std::strerror(rc));
    return -1;
  }
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n > 0)
      output->append(buf, static_cast<std::size_t>(n));
    else if (n == 0 || errno != EINTR)
      break;
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  *error = WIFSIGNALED(status)
               ? fmt::format("{} was killed by signal {}", argv[0], WTERMSIG(status))
               : std::string("abnormal exit");
  return -1;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

std::vector<std::string> plot_script_candidates() {
  std::vector<std::string> c;
  if (const char* env = std::getenv("COTRANS_PLOT_SCRIPT"); env && *env) c.emplace_back(env);
  if (const fs::path exe = executable_dir(); !exe.empty()) {
    c.push_back((exe.parent_path() / "share" / "cotrans" / "scripts" / "plot.py").string());
    c.push_back((exe / "share" / "cotrans" / "scripts" / "plot.py").string());  // build tree
  }
#ifdef COTRANS_INSTALL_DATADIR
  c.push_back((fs::path(COTRANS_INSTALL_DATADIR) / "scripts" / "plot.py").string());
#endif
  return c;
}

std::string find_plot_script() {
  std::error_code ec;
  for (const auto& p : plot_script_candidates())
    if (fs::is_regular_file(p, ec)) return p;
  return {};
}

std::string find_python() {
  if (const char* env = std::getenv("COTRANS_PYTHON"); env && *env) return env;
  if (is_executable("/usr/bin/python3")) return "/usr/bin/python3";
  if (const char* path = std::getenv("PATH")) {
    std::stringstream ss(path);
    std::string dir;
    while (std::getline(ss, dir, ':'))
      if (!dir.empty() && is_executable(fs::path(dir) / "python3"))
        return (fs::path(dir) / "python3").string();
  }
  return {};
}

bool run_plot_script(const std::string& dir, std::string* message) {
  return run_plot_script(dir, PlotOptions{}, message);
}

bool run_plot_script(const std::string& dir, const PlotOptions& options, std::string* message) {
  auto done = [&](bool ok, const std::string& m) {
    if (message) *message = m;
    return ok;
  };
  const std::string script = options.script.empty() ? find_plot_script() : options.script;
  if (script.empty() || !fs::is_regular_file(script)) {
    std::string where;
    for (const auto& c :
         options.script.empty() ? plot_script_candidates() : std::vector<std::string>{script})
      where += fmt::format("\n  {}", c);
    return done(false, fmt::format("figures not drawn: the plotting script plot.py was not found. "
                                   "Looked in:{}",
                                   where));
  }
  const std::string python = options.python.empty() ? find_python() : options.python;
  if (python.empty())
    return done(false,
                "figures not drawn: python3 was not found (apt-get install python3 "
                "python3-matplotlib)");

  std::vector<std::string> argv = {python, script, dir};
  for (const auto& f : options.formats) argv.insert(argv.end(), {"--format", f});
  std::string output, error;
  const int rc = run_capture(argv, &output, &error);
  output = trim(output);
  if (rc < 0) return done(false, fmt::format("figures not drawn: {}", error));
  if (rc == kExitNoMatplotlib)
    return done(false, fmt::format("figures not drawn: {}",
                                   output.empty() ? "matplotlib is missing" : output));
  if (rc == kExitBadInput) return done(false, fmt::format("figures not drawn: {}", output));
  if (rc != 0)
    return done(false, fmt::format("figures not drawn: {} exited with status {}{}{}", script, rc,
                                   output.empty() ? "" : ":\n", output));
  return done(true, output);
}

}  // namespace cotrans::io
