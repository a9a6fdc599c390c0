"""python3 -m cotrans sweep SWEEP.yaml [--out DIR] [--jobs J] [--resume] [--force]
                                       [--scheduler tcp://HOST:8786 | --local-cluster N]

The outputs of `cotrans sweep` (members.csv, summary.json, sweep.html), with the members
flown on this machine's cores (default), on an embedded Dask LocalCluster of N worker
processes, or on the workers of a running Dask scheduler (docs/distributed.md).
Exit status: 0 every member flown; 1 interrupted or a cluster failure; 2 bad input.
"""
import argparse
import shlex
import sys

from ._scenario import ScenarioError


def _parser():
    p = argparse.ArgumentParser(prog="python3 -m cotrans", description=__doc__.split("\n\n")[1])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("sweep", help="fly every member of a sweep file (docs/sweep.md)")
    s.add_argument("file", help="sweep file (YAML)")
    s.add_argument("--out", help="output folder (default out/sweeps/<name>)")
    s.add_argument("--jobs", type=int, help="threads of this process (no cluster; default: all cores)")
    s.add_argument("--resume", action="store_true", help="fly only the members missing from members.csv")
    s.add_argument("--force", action="store_true", help="replace an existing output folder")
    s.add_argument("--chunk-size", type=int, help="members per task (default: automatic)")
    s.add_argument("--quiet", action="store_true", help="print nothing but errors")
    where = s.add_mutually_exclusive_group()
    where.add_argument("--scheduler", help="address of a Dask scheduler, tcp://HOST:8786")
    where.add_argument("--local-cluster", type=int, metavar="N",
                       help="an embedded Dask LocalCluster of N single-threaded worker processes")
    return p


def _progress(quiet):
    if quiet or not sys.stderr.isatty():
        return None

    def show(done, todo):
        sys.stderr.write(f"\r  {done}/{todo} members")
        sys.stderr.flush()
    return show


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(argv)
    if args.jobs is not None and args.jobs < 1 or args.local_cluster is not None and args.local_cluster < 1:
        print("error: --jobs and --local-cluster take a number >= 1", file=sys.stderr)
        return 2
    from ._sweep import sweep
    from ._distributed import connect
    client = cluster = None
    try:
        if args.scheduler:
            client = connect(args.scheduler)
        elif args.local_cluster:
            from distributed import Client, LocalCluster
            cluster = LocalCluster(n_workers=args.local_cluster, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
        result = sweep(args.file, jobs=args.jobs, client=client, out=args.out, resume=args.resume,
                       force=args.force, chunk_size=args.chunk_size,
                       progress=_progress(args.quiet),
                       command="python3 -m cotrans " + shlex.join(argv))
    except ScenarioError as e:
        print(e, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted: `--resume` flies the missing members", file=sys.stderr)
        return 1
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    s = result.summary
    if not args.quiet:
        c = s["counts"]
        print(f"cotrans sweep: {s['sweep']['name']}, {c['done']} of {c['members']} members: held "
              f"{c['held']}, crossed {c['crossed']}, failed {c['failed']}, refused {c['refused']}, "
              f"infeasible {c['infeasible']}; output: {result.dir}")
    return 0 if result.complete else 1


if __name__ == "__main__":
    sys.exit(main())
