"""Dask overhead of cotrans.sweep (docs/benchmarks.md, "Python and Dask").

Flies the same sweep file with the C++ engine on 2 threads (cotrans.sweep(jobs=2)) and on an
embedded Dask LocalCluster of 2 single-threaded worker processes, alternating, and prints the
wall times, their ratio, the rows' identity, the per-task cost of an empty Dask task and the
workers' RSS. Run from the repository with the build's package on the path:

    PYTHONPATH=build/python /usr/bin/python3 bench/dask_sweep.py [--members 1000] [--duration 0.5] [--pairs 2]
"""
import argparse
import os
import pathlib
import sys
import tempfile
import time

import cotrans

ROOT = pathlib.Path(__file__).resolve().parents[1]


def sweep_file(folder, members, duration):
    path = folder / "dask-bench.yaml"
    path.write_text(
        f"base: {ROOT / 'scenarios' / 'test-short.yaml'}\ncount: {members}\nseed: 3\nfactors:\n"
        f"  duration: {{choice: [{duration}]}}\n"
        "  payload.mass: {uniform: [1.8, 2.2]}\n"
        "  quadrotors[*].inertia: {scale: {loguniform: [0.5, 2]}}\n")
    return path


def rows(folder):
    lines = (folder / "members.csv").read_text().splitlines()[1:]
    return sorted(",".join(line.split(",")[:-1]) for line in lines)  # wall time (last) aside


def rss_mib(client):
    import psutil
    return sorted(round(v / 2**20, 1) for v in client.run(lambda: psutil.Process().memory_info().rss).values())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=0.5, help="flight length of each member [s]")
    ap.add_argument("--pairs", type=int, default=2, help="alternating (threads, Dask) runs")
    args = ap.parse_args()
    from distributed import Client, LocalCluster
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        spec = sweep_file(tmp, args.members, args.duration)
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
        print(f"LocalCluster of 2 workers up in {time.perf_counter() - t0:.1f} s; "
              f"load average {os.getloadavg()[0]:.2f}")
        print(f"worker RSS before: {rss_mib(client)} MiB")
        ratios = []
        for p in range(args.pairs):
            t = time.perf_counter()
            cotrans.sweep(spec, jobs=2, out=tmp / f"threads{p}")
            threads = time.perf_counter() - t
            t = time.perf_counter()
            cotrans.sweep(spec, client=client, out=tmp / f"dask{p}")
            dask = time.perf_counter() - t
            same = rows(tmp / f"threads{p}") == rows(tmp / f"dask{p}")
            ratios.append(dask / threads)
            print(f"pair {p}: {args.members} members of {args.duration} s: 2 threads {threads:.2f} s, "
                  f"2 Dask workers {dask:.2f} s ({dask / threads:.3f}x); rows identical: {same}; "
                  f"load {os.getloadavg()[0]:.2f}")
        n = 2000
        t = time.perf_counter()
        client.gather(client.map(lambda x: x, range(n), pure=False))
        print(f"empty Dask task: {1e3 * (time.perf_counter() - t) / n:.2f} ms of wall each ({n} tasks)")
        print(f"worker RSS after: {rss_mib(client)} MiB")
        print(f"Dask / threads: best {min(ratios):.3f}x, worst {max(ratios):.3f}x")
        client.close()
        cluster.close()


if __name__ == "__main__":
    sys.exit(main())
