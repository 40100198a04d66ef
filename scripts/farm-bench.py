#!/usr/bin/env python3
"""The farm measurement of docs/farm.md, rerunnable: one frame of a real scene rendered
(1) by one process, (2) tile by tile, one process a tile in turn (what each tile costs on
its own: the scene load, the Embree scene and the shadow buffers of its own receivers), and
(3) by penumbra.farm.render on a Dask LocalCluster of two worker processes. Prints the
machine line and one markdown table (wall-clock medians, and the CPU time of the penumbra
processes, which other work on the machine does not inflate), and checks that the farm's
frame has the bytes of the single render.

Usage (from the repository root, after cargo build --release, with dask and distributed
installed: pip install -r python/requirements-test.txt):

    python3 scripts/farm-bench.py [--scene scenes/real/dragon.toml] [--tiles 4x4]
                                  [--workers 2] [--repeat 3] [-- RENDER ARGS...]

The real scenes read their meshes from ../shared/meshes beside the repository (a benchmark,
not a test: no test reads them). Times are medians of --repeat runs.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from penumbra import farm  # noqa: E402

PHASES = re.compile(
    r"scene load ([\d.]+) s \| embree build ([\d.]+) s \| primary ([\d.]+) s \| "
    r"shadow build ([\d.]+) s \| shadows ([\d.]+) s"
)


def machine() -> str:
    model = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} hardware threads, {platform.system()} {platform.release()}"


def children_cpu() -> float:
    """CPU seconds (user + system) of this process's finished children."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def render(binary: str, scene: str, out: Path, args: list[str]) -> tuple[float, float, dict]:
    """Wall time and CPU time of one `penumbra render`, and the phases of its summary."""
    t, c = time.perf_counter(), children_cpu()
    r = subprocess.run([binary, "render", scene, "-o", str(out), "--quiet", *args],
                       capture_output=True, text=True, check=True)
    wall, cpu = time.perf_counter() - t, children_cpu() - c
    m = PHASES.search(r.stderr)
    keys = ("load", "embree", "primary", "build", "shadows")
    return wall, cpu, dict(zip(keys, map(float, m.groups()))) if m else {}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="scenes/real/dragon.toml")
    ap.add_argument("--tiles", default="4x4")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--penumbra", default=str(ROOT / "target" / "release" / "penumbra"))
    ap.add_argument("args", nargs="*", help="more penumbra render flags, after --")
    a = ap.parse_args()
    cols, rows = (int(v) for v in a.tiles.lower().split("x"))
    n = cols * rows
    threads = os.cpu_count() or 1
    per_worker = max(1, threads // a.workers)
    med = statistics.median
    from distributed import Client, LocalCluster

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        one = [render(a.penumbra, a.scene, tmp / "one.png", [*a.args, "--threads", str(threads)])
               for _ in range(a.repeat)]
        one_1 = [render(a.penumbra, a.scene, tmp / "one1.png", [*a.args, "--threads", "1"])
                 for _ in range(a.repeat)]
        crops = farm.tiles(a.scene, (cols, rows), args=a.args, penumbra=a.penumbra)
        seq, phases = [], []
        for _ in range(a.repeat):
            total = [0.0, 0.0]
            for k, c in enumerate(crops):
                w, cpu, ph = render(a.penumbra, a.scene, tmp / f"t{k}.exr",
                                    [*a.args, "--crop", c, "--threads", str(threads)])
                total[0] += w
                total[1] += cpu
                phases.append(ph)
            seq.append(tuple(total))
        farm_runs = []
        with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            for _ in range(a.repeat):
                # The CPU time of the workers' children: every penumbra the tasks ran.
                c0 = sum(client.run(children_cpu).values())
                t = time.perf_counter()
                img = farm.render([a.scene], client, tiles=(cols, rows), out=tmp / "frames",
                                  args=a.args, threads=per_worker, penumbra=a.penumbra,
                                  progress=False)[0]
                wall = time.perf_counter() - t
                farm_runs.append((wall, sum(client.run(children_cpu).values()) - c0))
        same = img.read_bytes() == (tmp / "one.png").read_bytes()

    full_ph = one[0][2]
    mean = lambda key: statistics.fmean(p[key] for p in phases)  # noqa: E731
    print(f"machine: {machine()}")
    print(f"command: python3 scripts/farm-bench.py --scene {a.scene} --tiles {a.tiles} "
          f"--workers {a.workers} --repeat {a.repeat}" + (" -- " + " ".join(a.args) if a.args else ""))
    print(f"frame from the farm byte-identical to the single render: {same}")
    print()
    print("| run | wall s | CPU s (penumbra processes) | wall vs one process |")
    print("|---|---|---|---|")
    base = med(r[0] for r in one)
    rows_out = [
        (f"one process, {threads} threads", one),
        ("one process, 1 thread", one_1),
        (f"{n} tiles in turn, one process each, {threads} threads", seq),
        (f"Dask LocalCluster, {a.workers} workers x {per_worker} thread(s), {n} tiles + merge",
         farm_runs),
    ]
    for name, runs in rows_out:
        w, c = med(r[0] for r in runs), med(r[1] for r in runs)
        print(f"| {name} | {w:.2f} | {c:.2f} | {w / base:.2f}x |")
    print()
    print(f"Per tile (mean of {len(phases)} tile renders; the whole frame's in brackets): "
          f"scene load {mean('load'):.3f} s [{full_ph.get('load', 0):.3f}], Embree build "
          f"{mean('embree'):.3f} s [{full_ph.get('embree', 0):.3f}], shadow-buffer build "
          f"{mean('build'):.3f} s [{full_ph.get('build', 0):.3f}], primary {mean('primary'):.3f} s "
          f"[{full_ph.get('primary', 0):.3f}], shadow queries {mean('shadows'):.3f} s "
          f"[{full_ph.get('shadows', 0):.3f}]; CPU overhead per tile against 1/{n} of the frame: "
          f"{(med(r[1] for r in seq) - med(r[1] for r in one)) / n:.3f} s")
    print(f"load average at the end: {os.getloadavg()[0]:.2f} (other work on the machine "
          "inflates the wall times; the CPU times are the processes' own)")


if __name__ == "__main__":
    main()
