"""The gain benchmark's outputs: CSV in and out, aggregation over seeds, the stability map, figures,
gain recommendations and ``report.md``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from ..figures import pyplot, save
from .design import COLUMNS, FACTORS, METRICS, NOISE_LEVELS, NOMINAL
from .protocol import PROTOCOL, Protocol, step_trace


def _fmt(v) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return "" if math.isnan(v) else ("inf" if math.isinf(v) else f"{v:.6g}")
    return str(v)


def write_csv(rows: Iterable[dict], path: Path, columns: Sequence[str] = COLUMNS) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([_fmt(r.get(c, "")) for c in columns])


def read_csv(path: Path) -> list[dict]:
    """Rows of a ``gains.csv`` with numbers, booleans and NaN restored."""
    ints = {"friction_compensation", "unstable", "torque_saturated", "seed", "latency_ticks"}
    text = {"observer", "unstable_reason", "groups"}
    out = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            row: dict = {}
            for k, v in r.items():
                if k in text:
                    row[k] = v
                elif k in ints:
                    row[k] = int(v) if k in ("seed", "latency_ticks") else bool(int(v))
                else:
                    row[k] = float(v) if v != "" else math.nan
            out.append(row)
    return out


def _key(r: dict, drop=("seed",)) -> tuple:
    return tuple(r[f] for f in FACTORS if f not in drop)


def aggregate(rows: Sequence[dict]) -> dict[tuple, dict]:
    """Mean of every numeric metric over seeds (NaN-aware), ``unstable`` if any seed was, per setting."""
    by: dict[tuple, list[dict]] = {}
    for r in rows:
        by.setdefault(_key(r), []).append(r)
    out = {}
    for k, rs in by.items():
        a = {f: rs[0][f] for f in FACTORS if f != "seed"}
        for m in METRICS:
            if m in ("unstable", "torque_saturated"):
                a[m] = any(r[m] for r in rs)
            elif m == "unstable_reason":
                a[m] = next((r[m] for r in rs if r[m]), "")
            else:
                vals = [r[m] for r in rs if not math.isnan(r[m])]
                a[m] = float(np.mean(vals)) if vals else math.nan
        a["n_seeds"] = len(rs)
        out[k] = a
    return out


def stability_map(rows: Sequence[dict], latency: int = 0) -> dict[tuple[float, float], tuple[str, ...]]:
    """The measured stability map: for each (B_θ/B, control rate) one string per ξ (ascending) with one
    character per K_x (ascending), ``x`` unstable (any seed) and ``.`` stable — over the K_x and ξ of the
    ``stability`` group (``latency`` > 0: of the ``latency`` group), at nominal compensation, observer and
    sensor noise and ``latency`` ticks of sensing-to-actuation latency.  The format of
    :data:`dlrhit_gym.sim.stability.UNSTABLE`."""
    rows = [r for r in rows if r.get("latency_ticks", 0) == latency]
    group = "latency" if latency else "stability"
    sel = [r for r in rows if group in r.get("groups", "")]
    ks = sorted({r["stiffness"] for r in sel})
    xis = sorted({r["damping_ratio"] for r in sel})
    bad: dict[tuple, bool] = {}
    for r in rows:
        if r["friction_compensation"] != NOMINAL.friction_compensation or r["observer"] != NOMINAL.observer:
            continue
        if r["sensor_noise"] != NOMINAL.sensor_noise:
            continue
        key = (r["inertia_scale"], r["control_hz"], r["damping_ratio"], r["stiffness"])
        bad[key] = bad.get(key, False) or bool(r["unstable"])
    out = {}
    for rr, hz in sorted({(r["inertia_scale"], r["control_hz"]) for r in sel}, key=lambda p: (-p[0], -p[1])):
        out[(rr, hz)] = tuple("".join("x" if bad.get((rr, hz, xi, k), False) else "." for k in ks) for xi in xis)
    return out


def unstable_literal(stab: dict[tuple[float, float], tuple[str, ...]]) -> str:
    """:func:`stability_map` as the Python literal :data:`dlrhit_gym.sim.stability.UNSTABLE`."""
    lines = ["UNSTABLE = {"]
    for (r, hz), grid in stab.items():
        lines.append(f"    ({r!r}, {hz!r}): (")
        lines += [f'        "{row}",' for row in grid]
        lines.append("    ),")
    lines.append("}")
    return "\n".join(lines)


def _nominal_like(a: dict, **changes) -> bool:
    want = dataclasses.replace(NOMINAL, **changes) if changes else NOMINAL
    return all(a[f] == getattr(want, f) for f in FACTORS if f not in ("seed", "stiffness", "damping_ratio"))


def _md_table(headers: Sequence[str], rows: Sequence[Sequence]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _num(v: float, fmt: str = ".3g") -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def _plots(out: Path, rows: Sequence[dict], agg: dict[tuple, dict], protocol: Protocol) -> list[str]:
    plt = pyplot()

    files: list[str] = []
    rs_all = sorted({a["inertia_scale"] for a in agg.values()})
    hz_min = min(a["control_hz"] for a in agg.values())
    nominal = [a for a in agg.values() if _nominal_like(a)]
    ks = sorted({a["stiffness"] for a in nominal})
    xis = sorted({a["damping_ratio"] for a in nominal})
    cell = {(a["stiffness"], a["damping_ratio"]): a for a in nominal}

    if nominal:
        # --- heat maps over K × ξ at nominal settings
        panels = [
            ("settling_time_s", "2 % settling time [s]", ".3f"),
            ("rise_time_s", "10–90 % rise time [s]", ".3f"),
            ("overshoot", "overshoot [%]", ".1f"),
            ("step_error_mm", "step: final error [mm]", ".3f"),
            ("static_error_mm", "static error after release [mm]", ".3f"),
            ("peak_force_n", "peak impact force [N]", ".2f"),
            ("steady_force_error_n", "steady force error [N]", "+.2f"),
            ("peak_motor_torque_nm", "peak motor torque [N·m]", ".2f"),
        ]
        fig, axes = plt.subplots(2, 4, figsize=(19, 7.5))
        for ax, (m, title, fmt) in zip(axes.ravel(), panels, strict=True):
            z = np.array([[cell[(k, x)][m] if (k, x) in cell else math.nan for k in ks] for x in xis])
            if m == "overshoot":
                z = z * 100
            im = ax.imshow(
                z, origin="lower", aspect="auto", cmap="RdBu_r" if m == "steady_force_error_n" else "viridis"
            )
            if m == "steady_force_error_n" and np.isfinite(z).any():
                v = np.nanmax(np.abs(z))
                im.set_clim(-v, v)
            for i, x in enumerate(xis):
                for j, k in enumerate(ks):
                    a = cell.get((k, x))
                    label = "U" if a and a["unstable"] else _num(z[i, j], fmt)
                    ax.text(j, i, label, ha="center", va="center", fontsize=7, color="w")
            ax.set_xticks(range(len(ks)), [f"{k:g}" for k in ks], fontsize=8)
            ax.set_yticks(range(len(xis)), [f"{x:g}" for x in xis])
            ax.set_xlabel("K_x [N/m]")
            ax.set_ylabel("ξ")
            ax.set_title(title, fontsize=10)
            fig.colorbar(im, ax=ax, shrink=0.85)
        fig.suptitle(
            f"Index finger, nominal settings (B_θ/B = {NOMINAL.inertia_scale:g}, {NOMINAL.control_hz:g} Hz, EKF, "
            "friction compensation, nominal sensor noise); mean over seeds; U = unstable",
            fontsize=10,
        )
        save(fig, out, "heatmaps.png", files)

    stab = stability_map(rows)
    if stab:
        # --- stability map: K × control rate per B_θ/B, colour = number of ξ values unstable
        rs = sorted({r for r, _ in stab}, reverse=True)
        hzs = sorted({h for _, h in stab}, reverse=True)
        sks = sorted({r["stiffness"] for r in rows if "stability" in r["groups"]})
        sxis = sorted({r["damping_ratio"] for r in rows if "stability" in r["groups"]})
        fig, axes = plt.subplots(1, len(rs), figsize=(4.2 * len(rs), 3.8), squeeze=False)
        for ax, r in zip(axes[0], rs, strict=True):
            z = np.array(
                [[sum(stab[(r, h)][i][j] == "x" for i in range(len(sxis))) for j in range(len(sks))] for h in hzs]
            )
            ax.imshow(z, origin="upper", aspect="auto", cmap="Reds", vmin=0, vmax=len(sxis))
            for i in range(len(hzs)):
                for j in range(len(sks)):
                    ax.text(j, i, str(z[i, j]) if z[i, j] else "·", ha="center", va="center", fontsize=8)
            ax.set_xticks(range(len(sks)), [f"{k:g}" for k in sks], fontsize=7, rotation=45)
            ax.set_yticks(range(len(hzs)), [f"{h:g}" for h in hzs])
            ax.set_xlabel("K_x [N/m]")
            ax.set_ylabel("control rate [Hz]")
            ax.set_title(f"B_θ/B = {r:g}", fontsize=10)
        fig.suptitle(
            f"Stability map: number of the {len(sxis)} damping ratios ξ ∈ {sxis} that go unstable", fontsize=10
        )
        save(fig, out, "stability_map.png", files)

    if nominal:
        # --- step responses
        kmid = min(ks, key=lambda k: abs(k - NOMINAL.stiffness))
        sets = [
            (
                f"damping ratio (K = {kmid:g} N/m)",
                [dataclasses.replace(NOMINAL, stiffness=kmid, damping_ratio=x) for x in xis],
            ),
            ("stiffness (ξ = 0.7)", [dataclasses.replace(NOMINAL, stiffness=k) for k in (ks[0], kmid, ks[-1])]),
            (
                f"B_θ/B and rate (K = {kmid:g}, ξ = 0.7)",
                [dataclasses.replace(NOMINAL, stiffness=kmid, inertia_scale=r) for r in rs_all]
                + [dataclasses.replace(NOMINAL, stiffness=kmid, inertia_scale=rs_all[0], control_hz=hz_min)],
            ),
        ]
        fig, axes = plt.subplots(1, 3, figsize=(15, 4))
        for ax, (title, cfgs) in zip(axes, sets, strict=True):
            for c in cfgs:
                res = step_trace(c, protocol)
                label = f"K={c.stiffness:g}, ξ={c.damping_ratio:g}, B_θ/B={c.inertia_scale:g}, {c.control_hz:g} Hz"
                if res is None:
                    ax.plot([], [], label=label + " (diverged)")
                    continue
                t, p = res
                ax.plot(t, p, lw=1, label=label)
            ax.axhline(protocol.step * 1e3, color="k", ls=":", lw=0.8)
            for s in (1 - protocol.settle_band, 1 + protocol.settle_band):
                ax.axhline(protocol.step * 1e3 * s, color="0.6", ls="--", lw=0.6)
            ax.set_xlim(0, 0.6)
            ax.set_ylim(-0.5, protocol.step * 1e3 * 1.8)
            ax.set_xlabel("time after the x_d step [s]")
            ax.set_ylabel("true fingertip along the step [mm]")
            ax.set_title("step response: " + title, fontsize=10)
            ax.legend(fontsize=6)
        save(fig, out, "step_responses.png", files)

    variants = [v for v in _variants(agg) if v[1]]
    if variants:
        colors = [plt.get_cmap("tab10")(i) for i in range(10)] + ["k", "0.5"]
        unstable_rows = [label for label, sel in variants if any(a["unstable"] for a in sel)]
        # --- one factor at a time, against K
        fig, axes = plt.subplots(2, 2, figsize=(12, 8))
        for ax, (m, title) in zip(
            axes.ravel(),
            [
                ("settling_time_s", "2 % settling time [s]"),
                ("static_error_mm", "static error after release [mm]"),
                ("peak_force_n", "peak impact force [N]"),
                ("steady_force_error_n", "steady force error [N]"),
            ],
            strict=True,
        ):
            for n_var, (label, sel) in enumerate(variants):
                pts = sorted((a["stiffness"], a[m], a["unstable"]) for a in sel)
                kk = [p[0] for p in pts]
                vv = [math.nan if p[2] else p[1] for p in pts]
                style = "--" if label.endswith("Hz") else ("-." if "sensor" in label else "-")
                ax.plot(kk, vv, style, marker="o", ms=3, lw=1, color=colors[n_var % len(colors)], label=label)
                bad = [p[0] for p in pts if p[2]]
                if bad:  # unstable settings: a row of crosses per variant along the bottom edge
                    y = [0.03 + 0.04 * unstable_rows.index(label)] * len(bad)
                    ax.plot(bad, y, "x", color=colors[n_var % len(colors)], ms=6, transform=ax.get_xaxis_transform())
            ax.set_xscale("log")
            ax.set_xlabel("K_x [N/m]")
            ax.set_title(title, fontsize=10)
            if m in ("settling_time_s", "static_error_mm"):
                ax.set_yscale("log")
        axes[0, 0].legend(fontsize=7, ncol=2)
        fig.suptitle(
            "One factor at a time around the nominal settings (ξ = 0.7, mean over seeds); × at the bottom = unstable",
            fontsize=10,
        )
        save(fig, out, "one_factor.png", files)
    return files


def _variants(agg: dict[tuple, dict]) -> list[tuple[str, list[dict]]]:
    """(label, settings at every K) of the nominal line and of each one-factor variation (ξ nominal)."""
    vals = list(agg.values())
    xi = NOMINAL.damping_ratio
    out = [("nominal", [a for a in vals if a["damping_ratio"] == xi and _nominal_like(a)])]
    changes: list[tuple[str, dict]] = []
    for r in sorted({a["inertia_scale"] for a in vals}, reverse=True):
        if r != NOMINAL.inertia_scale:
            changes.append((f"B_θ/B = {r:g}", {"inertia_scale": r}))
    changes += [("friction comp. off", {"friction_compensation": False}), ("FD observer", {"observer": "fd"})]
    for s in NOISE_LEVELS:
        if s != NOMINAL.sensor_noise:
            changes.append(("perfect sensors" if s == 0 else f"sensor noise ×{s:g}", {"sensor_noise": s}))
    for h in sorted({a["control_hz"] for a in vals}, reverse=True):
        if h != NOMINAL.control_hz:
            changes.append((f"{h:g} Hz", {"control_hz": h}))
    for t in sorted({a["latency_ticks"] for a in vals} - {NOMINAL.latency_ticks}):
        changes.append((f"{t} tick(s) latency", {"latency_ticks": t}))
    for label, ch in changes:
        sel = [a for a in vals if a["damping_ratio"] == xi and _nominal_like(a, **ch)]
        if sel:
            out.append((label, sel))
    return out


def _recommendations(agg: dict[tuple, dict], stab: dict, protocol: Protocol) -> list[str]:
    """Automatic picks among the stable nominal settings (the hand-written advice is in results/gains/README.md)."""
    nominal = [a for a in agg.values() if _nominal_like(a) and not a["unstable"]]

    def desc(a: dict) -> str:
        return (
            f"K = {a['stiffness']:g} N/m, ξ = {a['damping_ratio']:g} (settling {_num(a['settling_time_s'], '.3f')} s, "
            f"overshoot {_num(a['overshoot'] * 100, '.1f')} %, step error {a['step_error_mm']:.3f} mm, static error "
            f"{a['static_error_mm']:.3f} mm, peak impact {a['peak_force_n']:.2f} N)"
        )

    lines = []
    band_mm = protocol.settle_band * protocol.step * 1e3
    ok = [
        a
        for a in nominal
        if not math.isnan(a["settling_time_s"]) and a["overshoot"] <= 0.02 and a["step_error_mm"] <= band_mm
    ]
    if ok:
        lines.append(
            f"- fastest into the 2 % band around the target (overshoot ≤ 2 %, final error ≤ {band_mm:.2g} mm): "
            + desc(min(ok, key=lambda a: a["settling_time_s"]))
        )
    if nominal:
        lines.append("- smallest static error after release: " + desc(min(nominal, key=lambda a: a["static_error_mm"])))
    small = [a for a in nominal if a["static_error_mm"] < 0.2]
    if small:
        lines.append(
            "- gentlest impact with a static error below the paper's 0.2 mm: "
            + desc(min(small, key=lambda a: a["peak_force_n"]))
        )
    for (r, hz), grid in sorted(stab.items(), key=lambda kv: (-kv[0][0], -kv[0][1])):
        n_bad = sum(row.count("x") for row in grid)
        if n_bad:
            lines.append(f"- B_θ/B = {r:g} at {hz:g} Hz: {n_bad} of {sum(len(row) for row in grid)} (K, ξ) unstable")
    return lines


def _latency_section(rows: Sequence[dict], stab: dict, sks: list, sxis: list) -> list[str]:
    """Markdown: the stability map of the ``latency`` group beside the one without latency."""
    lat = sorted({r.get("latency_ticks", 0) for r in rows if "latency" in r.get("groups", "").split()})
    if not lat:
        return []
    ticks = lat[0]
    with_lat = stability_map(rows, latency=ticks)
    md = ["", f"## {ticks} tick(s) of sensing-to-actuation latency", ""]
    md.append(
        f"The stability map again with `params.sensors.latency_ticks = {ticks}` (the torque computed from the "
        "readings of tick k acts from tick k + latency on); `X` unstable only with the latency, `x` unstable "
        "with and without it, `o` unstable only without it."
    )
    md += ["", "```", "K_x [N/m]:        " + " ".join(f"{k:g}" for k in sks)]
    summary = []
    for (r, hz), grid in sorted(with_lat.items(), key=lambda kv: (-kv[0][0], -kv[0][1])):
        base = stab.get((r, hz))
        md.append(f"B_θ/B = {r:g}, {hz:g} Hz")
        new = lost = 0
        for i, (xi, row) in enumerate(zip(sxis, grid, strict=True)):
            cells = []
            for j, c in enumerate(row):
                b = base[i][j] if base else "."
                cells.append({("x", "x"): "x", ("x", "."): "X", (".", "x"): "o"}.get((c, b), "."))
                new += (c, b) == ("x", ".")
                lost += (c, b) == (".", "x")
            md.append(f"  ξ = {xi:<4g}  {''.join(cells)}")
        n_bad = sum(row.count("x") for row in grid)
        summary.append(
            f"- B_θ/B = {r:g} at {hz:g} Hz: {n_bad} of {sum(len(row) for row in grid)} (K, ξ) unstable with the "
            f"latency, {new} of them stable without it ({lost} the other way)"
        )
    md.append("```")
    return md + [""] + summary


def report(out: Path, rows: Sequence[dict], meta: dict, protocol: Protocol = PROTOCOL, plots: bool = True) -> str:
    """Write ``stability.csv``, the figures and ``report.md`` for the rows of a sweep; returns the markdown."""
    agg = aggregate(rows)
    stab = stability_map(rows)
    with open(out / "stability.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["inertia_scale", "control_hz", "damping_ratio", "stiffness", "unstable"])
        sks = sorted({r["stiffness"] for r in rows if "stability" in r["groups"]})
        sxis = sorted({r["damping_ratio"] for r in rows if "stability" in r["groups"]})
        for (r, hz), grid in sorted(stab.items(), key=lambda kv: (-kv[0][0], -kv[0][1])):
            for i, xi in enumerate(sxis):
                for j, k in enumerate(sks):
                    w.writerow([f"{r:g}", f"{hz:g}", f"{xi:g}", f"{k:g}", int(grid[i][j] == "x")])
    files = _plots(out, rows, agg, protocol) if plots else []
    nominal = sorted((a for a in agg.values() if _nominal_like(a)), key=lambda a: (a["stiffness"], a["damping_ratio"]))
    head = [
        "K_x [N/m]", "ξ", "settling [s]", "rise [s]", "overshoot", "step error [mm]", "static error [mm]",
        "peak force [N]", "steady force error [N]", "peak τ_m [N·m]", "unstable",
    ]  # fmt: skip

    def cells(a: dict) -> list[str]:
        return [
            f"{a['stiffness']:g}",
            f"{a['damping_ratio']:g}",
            _num(a["settling_time_s"], ".3f"),
            _num(a["rise_time_s"], ".3f"),
            _num(a["overshoot"] * 100, ".1f") + ("" if math.isnan(a["overshoot"]) else " %"),
            _num(a["step_error_mm"], ".3f"),
            _num(a["static_error_mm"], ".3f"),
            _num(a["peak_force_n"], ".2f"),
            _num(a["steady_force_error_n"], "+.2f"),
            _num(a["peak_motor_torque_nm"], ".2f") + (" (sat.)" if a["torque_saturated"] else ""),
            "**yes**" if a["unstable"] else "no",
        ]

    md = [
        "# Controller-gain benchmark (generated)",
        "",
        f"`{meta.get('command', '?')}` — {len(rows)} runs in {meta.get('sweep_time_s', math.nan):.0f} s with "
        f"{meta.get('workers', '?')} {'Ray' if meta.get('ray') else 'local'} worker(s) on {meta.get('machine', '?')}.",
        "",
        f"Protocol: {json.dumps(dataclasses.asdict(protocol))}",
        "",
        "## Nominal settings, K × ξ grid (mean over seeds)",
        "",
        f"B_θ/B = {NOMINAL.inertia_scale:g}, {NOMINAL.control_hz:g} Hz, EKF, friction compensation on, nominal sensor "
        "noise.",
        "",
        _md_table(head, [cells(a) for a in nominal]),
        "",
        "## One factor at a time (ξ = 0.7, mean over seeds)",
        "",
    ]
    oat_rows = []
    for label, sel in _variants(agg):
        for a in sorted(sel, key=lambda a: a["stiffness"]):
            oat_rows.append([label] + cells(a)[:1] + cells(a)[2:])
    md += [_md_table(["variant"] + head[:1] + head[2:], oat_rows), ""]
    md += ["## Stability map", "", "Rows ξ, columns K_x; `x` unstable, `.` stable (seed 0).", ""]
    sks = sorted({r["stiffness"] for r in rows if "stability" in r["groups"]})
    sxis = sorted({r["damping_ratio"] for r in rows if "stability" in r["groups"]})
    md.append("```")
    md.append("K_x [N/m]:        " + " ".join(f"{k:g}" for k in sks))
    for (r, hz), grid in sorted(stab.items(), key=lambda kv: (-kv[0][0], -kv[0][1])):
        md.append(f"B_θ/B = {r:g}, {hz:g} Hz")
        md += [f"  ξ = {xi:<4g}  {row}" for xi, row in zip(sxis, grid, strict=True)]
    md.append("```")
    md += ["", "The same map as `dlrhit_gym/sim/stability.py` holds it:", ""]
    md += ["```python", unstable_literal(stab), "```"]
    md += _latency_section(rows, stab, sks, sxis)
    reasons = sorted({a["unstable_reason"].split(":")[0] for a in agg.values() if a["unstable"]})
    if reasons:
        md += ["", "Kinds of instability seen: " + "; ".join(reasons) + "."]
    stable = [r for r in rows if not r["unstable"]]
    unstable = [r for r in rows if r["unstable"] and not math.isnan(r.get("hold_velocity_rms", math.nan))]
    if stable and "hold_velocity_rms" in rows[0]:
        v = max(r["hold_velocity_rms"] for r in stable)
        p = max(r["hold_tip_p2p_mm"] for r in stable)
        line = (
            f"Margin of the oscillation criterion (thresholds {protocol.oscillation_velocity:g} rad/s motor velocity "
            f"RMS, {protocol.oscillation_tip * 1e3:g} mm fingertip peak-to-peak over the last "
            f"{protocol.oscillation_window:g} s of each hold): the stable runs reach at most {v:.3g} rad/s and "
            f"{p:.3g} mm"
        )
        if unstable:
            vu = min(r["hold_velocity_rms"] for r in unstable)
            pu = min(r["hold_tip_p2p_mm"] for r in unstable)
            line += f", the unstable ones at least {vu:.3g} rad/s and {pu:.3g} mm"
        md += ["", line + "."]
    md += ["", "## Picks from this sweep", ""] + _recommendations(agg, stab, protocol)
    md += ["", "Figures: " + ", ".join(f"[{f}]({f})" for f in files), ""]
    text = "\n".join(md)
    (out / "report.md").write_text(text)
    return text
