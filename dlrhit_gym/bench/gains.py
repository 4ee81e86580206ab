"""Controller-gain benchmark: step response, push-and-release, wall impact and the stability map.

One finger (the index) in the wall scene is the unit.  Each run takes one setting of the factors

    K_x (stiffness), ξ (damping_ratio), B_θ/B (inertia_scale), friction compensation on/off,
    observer ekf/fd, sensor noise (0 = perfect, 1 = nominal, 3 = 3× nominal), control rate

and measures, at the TRUE fingertip (see :func:`measure` for the protocol):

    settling_time_s, rise_time_s, overshoot,      a 3 mm step of x_d in free space, away from the wall
    step_error_mm
    static_error_mm                               push-and-release (the protocol of Fig. 4)
    peak_force_n, steady_force_error_n            x_d driven into the wall at constant speed (Fig. 3)
    peak_motor_torque_nm, torque_saturated        over the whole run
    hold_velocity_rms, hold_tip_p2p_mm            motion left at the end of the holds (worst phase)
    unstable, unstable_reason                     diverged (SimulationUnstable) or a sustained oscillation

The sweep: the full K × ξ grid at nominal settings (several seeds), one factor at a time around it at
every K, and a stability grid K × ξ × B_θ/B × control rate.  Runs are independent and seeded, so the
local process pool (``--workers``) and a Ray cluster (``--ray ADDRESS``) give the numbers of a serial
run.  Writes ``gains.csv`` (one row per run), ``stability.csv``, heat maps, step responses, a one-factor
figure, ``report.md`` and ``meta.json`` (the exact command and its wall time) into ``--out``.

    python benchmarks/gains.py [--quick] [--out DIR] [--workers N] [--ray ADDRESS]
    dlrhit-gym bench gains [--quick] [--out DIR] [--workers N] [--ray ADDRESS]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

from .design import COLUMNS, design
from .report import read_csv, report, write_csv
from .runners import run_local, run_ray


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="dlrhit-gym bench gains",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--quick", action="store_true", help="a coarse subset of the sweep (a few minutes on 2 cores)")
    ap.add_argument("--out", type=Path, default=Path("out/gains"), help="output directory (default: out/gains)")
    ap.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: all CPUs); 1 = serial in-process"
    )
    ap.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run on a Ray cluster (e.g. auto, ray://head:10001); 'local' starts Ray on this machine "
        "(needs the optional extra: pip install 'dlrhit-gym[ray]')",
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=None, help="seeds of the grid and one-factor runs")
    ap.add_argument("--limit", type=int, default=None, help=argparse.SUPPRESS)  # first N runs only (tests)
    ap.add_argument("--no-plots", action="store_true", help="CSV and report only")
    ap.add_argument(
        "--replot",
        action="store_true",
        help="no runs: rewrite report and figures from the gains.csv (and meta.json) a sweep wrote into --out",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``dlrhit-gym bench gains``: run the sweep, write CSV, figures and report into ``--out``; returns 0."""
    ap = _parser()
    args = ap.parse_args(argv)
    if args.replot:
        csv_path = args.out / "gains.csv"
        if not csv_path.is_file():
            ap.error(
                f"--replot: no gains.csv in {args.out}: pass --out DIR of a finished sweep, or run the sweep into it "
                f"first (dlrhit-gym bench gains --quick --out {args.out})"
            )
        try:
            rows = read_csv(csv_path)
        except (ValueError, KeyError) as e:
            ap.error(f"--replot: {csv_path} is not a gains.csv of this benchmark ({type(e).__name__}: {e})")
        if not rows or not set(COLUMNS) <= set(rows[0]):
            ap.error(f"--replot: {csv_path} has no runs, or not the columns of this benchmark")
        meta_path = args.out / "meta.json"
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        print(report(args.out, rows, meta, plots=not args.no_plots).split("## One factor")[0])
        return 0
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    workers = max(1, args.workers if args.workers is not None else cpus)
    configs, groups = design(args.quick, args.seeds)
    if args.limit is not None:
        configs = configs[: args.limit]
    args.out.mkdir(parents=True, exist_ok=True)
    print(
        f"gains: {len(configs)} runs on {'Ray at ' + args.ray if args.ray else f'{workers} local worker(s)'}"
        f" → {args.out}",
        flush=True,
    )
    t0 = time.perf_counter()
    if args.ray:
        try:
            rows = run_ray(configs, args.ray, workers if args.ray == "local" else None, progress=not args.no_progress)
        except RuntimeError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    else:
        rows = run_local(configs, workers, progress=not args.no_progress)
    sweep_s = time.perf_counter() - t0
    for r, c in zip(rows, configs, strict=True):
        r["groups"] = groups[c]
    write_csv(rows, args.out / "gains.csv")
    cmd = " ".join(["python"] + sys.argv) if argv is None else " ".join(["dlrhit-gym", "bench", "gains", *argv])
    meta = {
        "command": cmd,
        "argv": list(sys.argv[1:] if argv is None else argv),
        "runs": len(rows),
        "workers": workers if not args.ray or args.ray == "local" else "cluster",
        "ray": args.ray,
        "machine": f"{platform.machine()} {os.cpu_count()} CPUs, Python {platform.python_version()}",
        "sweep_time_s": sweep_s,
    }
    text = report(args.out, rows, meta, plots=not args.no_plots)
    meta["wall_time_s"] = time.perf_counter() - t0
    (args.out / "meta.json").write_text(json.dumps(meta, indent=2))
    n_bad = sum(r["unstable"] for r in rows)
    print(text.split("## One factor")[0])
    print(f"{len(rows)} runs ({n_bad} unstable) in {meta['wall_time_s']:.0f} s; results in {args.out.resolve()}")
    return 0
