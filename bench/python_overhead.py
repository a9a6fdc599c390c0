"""Python overhead: cotrans.run(summary_only=True) against `cotrans run --summary-only`, the
built-in paper scenario, CPU time (user + sys), 9 runs each, alternating (docs/benchmarks.md).

    PYTHONPATH=build/python /usr/bin/python3 bench/python_overhead.py build/cotrans
"""
import os, resource, subprocess, sys, time
import cotrans
sc = cotrans.Scenario.builtin("paper")
def cpu_self():
    r = resource.getrusage(resource.RUSAGE_SELF); return r.ru_utime + r.ru_stime
def cpu_child():
    r = resource.getrusage(resource.RUSAGE_CHILDREN); return r.ru_utime + r.ru_stime
cli, py = [], []
for i in range(9):
    c0 = cpu_child(); subprocess.run([sys.argv[1], "run", "--summary-only", "--quiet", "--out", "/tmp/po", "--force"], check=True); cli.append(cpu_child() - c0)
    p0 = cpu_self(); cotrans.run(sc, summary_only=True); py.append(cpu_self() - p0)
cli.sort(); py.sort()
print(f"CLI best {cli[0]:.3f} median {cli[4]:.3f}; cotrans.run best {py[0]:.3f} median {py[4]:.3f}; ratio best {py[0]/cli[0]:.3f} median {py[4]/cli[4]:.3f}; load {os.getloadavg()[0]:.2f}")
