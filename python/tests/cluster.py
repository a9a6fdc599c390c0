"""A real Dask cluster on 127.0.0.1 for the tests: a `dask-scheduler` and `dask-worker`
processes on free ports, each in its own process group (killed whole), all torn down."""
import contextlib
import os
import shutil
import signal
import socket
import subprocess
import time


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tool(name):
    path = shutil.which(name) or f"/usr/bin/{name}"
    if not os.path.exists(path):
        raise RuntimeError(f"{name} not found: install python3-distributed")
    return path


class Cluster:
    def __init__(self, log_dir):
        self.log_dir = log_dir
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.procs = []
        self.workers = []

    def _start(self, cmd, name, env=None, cwd=None):
        log = open(self.log_dir / f"{name}.log", "wb")
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                             env=env, cwd=cwd)
        self.procs.append(p)
        return p

    def start_scheduler(self):
        self._start([_tool("dask-scheduler"), "--host", "127.0.0.1", "--port", str(self.port),
                     "--no-dashboard", "--no-show"], "scheduler")
        deadline = time.time() + 60
        while time.time() < deadline:
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", self.port), 0.5):
                return
            time.sleep(0.1)
        raise RuntimeError("dask-scheduler did not start in 60 s")

    def start_worker(self, name, env=None, cwd=None):
        p = self._start([_tool("dask-worker"), self.address, "--nthreads", "1", "--no-nanny",
                         "--no-dashboard", "--host", "127.0.0.1", "--name", name,
                         "--death-timeout", "60"], name, env=env, cwd=cwd)
        self.workers.append(p)
        return p

    def kill(self, p):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)

    def close(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.kill(p)

    def logs(self):
        return "\n".join(f"--- {f.name}\n{f.read_text(errors='replace')[-2000:]}"
                         for f in sorted(self.log_dir.glob("*.log")))


@contextlib.contextmanager
def cluster(log_dir, workers=2, worker_env=None, worker_cwd=None):
    c = Cluster(log_dir)
    try:
        c.start_scheduler()
        for k in range(workers):
            c.start_worker(f"w{k}", env=worker_env, cwd=worker_cwd)
        yield c
    finally:
        c.close()
