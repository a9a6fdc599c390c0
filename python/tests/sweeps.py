"""Small sweep files for the tests: members of scenarios/test-short.yaml (0.2 s flights)."""
import shutil


def write_sweep(folder, source, count=24, duration=0.2, seed=11):
    """folder/sweeps/s.yaml with its base at folder/scenarios/test-short.yaml (a relative path
    with '..', as a user's project would have it). Returns the sweep file's path."""
    (folder / "scenarios").mkdir(parents=True, exist_ok=True)
    (folder / "sweeps").mkdir(exist_ok=True)
    shutil.copy(source / "scenarios" / "test-short.yaml", folder / "scenarios" / "test-short.yaml")
    path = folder / "sweeps" / "s.yaml"
    path.write_text(
        f"base: ../scenarios/test-short.yaml\ncount: {count}\nseed: {seed}\n"
        f"set: {{duration: {duration}}}\nfactors:\n"
        "  payload.mass: {uniform: [1.6, 2.4]}\n"
        "  quadrotors[*].inertia: {scale: {loguniform: [0.1, 10]}}\n")
    return path


def sorted_rows(csv_path):
    """members.csv's header and rows sorted by member, the wall_time column dropped."""
    lines = csv_path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[-1] == "wall_time"
    rows = sorted(lines[1:], key=lambda r: int(r.split(",", 1)[0]))
    return [lines[0].rsplit(",", 1)[0]] + [r.rsplit(",", 1)[0] for r in rows]


def comparable_summary(summary):
    """summary.json without what depends on the session (wall times, command, jobs)."""
    drop = {"wall_time", "members_per_second", "jobs", "command", "worst_members"}
    out = {k: v for k, v in summary.items() if k not in drop}
    out["worst_members"] = [{k: v for k, v in m.items() if k != "command"}
                            for m in summary.get("worst_members", [])]
    return out
