"""A sweep's report: ``summary.json`` (per controller and metric: the worst sample with its
parameters, quantiles, outcome counts, the loop-rate check's prediction against the outcome),
figures, a self-contained ``report.html`` and the worst samples as scenario files.
"""

from __future__ import annotations

import base64
import hashlib
import html
import json
import math
import os
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robust_impedance._files import write_atomically, write_bytes
from robust_impedance._version import __version__
from robust_impedance.loop.record import jsonable
from robust_impedance.studies.scenario_check import check_scenario
from robust_impedance.studies.scenarios.schema import Scenario, dump_toml, load_scenario
from robust_impedance.studies.sweeps import METRICS, Sample, read_results, sample_scenario

STATEMENT = (
    "The worst case here is the worst sample found: the runs are samples of the box (its "
    "physical vertices and a Sobol design of its interior), not a bound over it."
)


def sample_of(row: dict[str, Any]) -> Sample:
    """The sample a results row describes."""
    plant = {k[2:]: float(v) for k, v in row.items() if k.startswith("p:")}
    values = {k[2:]: float(v) for k, v in row.items() if k.startswith("v:")}
    return Sample(int(row["id"]), str(row["kind"]), str(row["controller"]), plant, values, int(row["seed"]))


class _Check(NamedTuple):
    """What a sweep's summary needs of the loop-rate check: its verdict and the certified box."""

    ok: bool
    certified: dict[str, tuple[float, float]]


#: The file in a sweep's folder that keeps the check of its scenario (a resume reuses it).
CHECK_FILE = "check.json"


def _scenario_check(scenario: Scenario, folder: Path | None = None) -> _Check | str:
    """The loop-rate check of the scenario's VSMRC controller (one for both VSMRC variants: the
    robust term does not enter the conditions' gains), or the reason it did not run. Its
    verdict and certified box only (the accuracy prediction is not asked for); kept in
    ``folder``'s :data:`CHECK_FILE` under a key of the scenario and the library's version, so
    that the report of a resumed sweep does not make it again.
    """
    import warnings

    data = {**scenario.data, "controller": {**scenario.data.get("controller", {}), "type": "vsmrc"}}
    text = json.dumps([__version__, str(scenario.origin), data], sort_keys=True, default=str)
    key = hashlib.sha256(text.encode()).hexdigest()
    path = None if folder is None else folder / CHECK_FILE
    if path is not None and path.is_file():
        try:
            kept = json.loads(path.read_text())
            if kept.get("key") == key:
                if "why" in kept:
                    return str(kept["why"])
                box = {str(k): (float(lo), float(hi)) for k, (lo, hi) in kept["certified"].items()}
                return _Check(bool(kept["ok"]), box)
        except (OSError, ValueError, KeyError, TypeError):
            pass  # an unreadable or older file: the check is made again and the file rewritten
    out: _Check | str
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the check's own report is the point here
            report = check_scenario(Scenario(data, scenario.origin), accuracy=False)
        out = _Check(report.ok, dict(report.certified))
    except Exception as exc:  # noqa: BLE001 - the check is advice: its failure is reported, not fatal
        out = f"the check did not run: {exc}"
    if path is not None:
        kept = (
            {"key": key, "why": out} if isinstance(out, str) else {"key": key, "ok": out.ok, "certified": out.certified}
        )
        body = json.dumps(kept, indent=1, default=jsonable)
        write_atomically(path, lambda fh: fh.write(body.encode()))
    return out


def _prediction(report: _Check | str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The loop-rate check's prediction for one controller's samples."""
    if isinstance(report, str):
        return {"available": False, "why": report}
    box = report.certified

    def inside(row: dict[str, Any]) -> bool:
        return all(lo - 1e-12 <= row.get(f"p:{k}", math.nan) <= hi + 1e-12 for k, (lo, hi) in box.items())

    predicted = {int(r["id"]): bool(report.ok and inside(r)) for r in rows}
    worst: dict[str, Any] = {}
    for metric in METRICS:
        vals = [
            (r[metric], int(r["id"]))
            for r in rows
            if predicted[int(r["id"])] and r["status"] == "completed" and math.isfinite(r.get(metric, math.nan))
        ]
        if vals:
            v, sid = max(vals)
            worst[metric] = {"worst": float(v), "id": sid}
    held_but_failed = [int(r["id"]) for r in rows if predicted[int(r["id"])] and r["status"] != "completed"]
    uncertified_completed = [int(r["id"]) for r in rows if not predicted[int(r["id"])] and r["status"] == "completed"]
    return {
        "available": True,
        "ok": report.ok,
        "certified": {k: list(v) for k, v in box.items()},
        "predicted_to_hold": sum(predicted.values()),
        "worst_over_certified": worst,
        "disagree_held_but_did_not_complete": held_but_failed,
        "not_certified_but_completed": len(uncertified_completed),
        "note": "the conditions are sufficient, not necessary: an uncertified sample may well complete",
    }


def summary(folder: str | os.PathLike, scenario: Scenario | None = None) -> dict[str, Any]:
    """The summary of a sweep's results (``scenario``: for the check's prediction, whose check
    is kept in the folder's :data:`CHECK_FILE`).
    """
    rows = [r for r in read_results(folder) if r["status"] != "skipped"]
    skipped = [r for r in read_results(folder) if r["status"] == "skipped"]
    varied = any(k.startswith("v:") for r in rows[:1] for k in r)
    out: dict[str, Any] = {"statement": STATEMENT, "samples": len(rows) + len(skipped), "controllers": {}}
    out["skipped"] = [{"id": r["id"], "reason": r["reason"]} for r in skipped]
    check_report: _Check | str | None = None
    for ctl in sorted({r["controller"] for r in rows}):
        mine = [r for r in rows if r["controller"] == ctl]
        counts = Counter(r["status"] for r in mine)
        entry: dict[str, Any] = {"counts": dict(counts), "metrics": {}}
        for metric, (what, unit) in METRICS.items():
            done = [r for r in mine if r["status"] == "completed" and math.isfinite(r.get(metric, math.nan))]
            if not done:
                continue
            vals = np.array([r[metric] for r in done])
            worst = done[int(np.argmax(vals))]
            entry["metrics"][metric] = {
                "what": what,
                "unit": unit,
                "worst": float(vals.max()),
                "worst_sample": {
                    "id": worst["id"],
                    "plant": {k[2:]: v for k, v in worst.items() if k.startswith("p:")},
                    "values": {k[2:]: v for k, v in worst.items() if k.startswith("v:")},
                },
                "quantiles": {q: float(np.quantile(vals, float(q))) for q in ("0.5", "0.9", "0.99")},
                "over": len(done),
            }
        entry["not_completed"] = [
            {
                "id": r["id"],
                "status": r["status"],
                "reason": r["reason"][:200],
                **{k[2:]: v for k, v in r.items() if k.startswith("p:")},
            }
            for r in mine
            if r["status"] != "completed"
        ]
        if scenario is not None:
            if ctl not in ("vsmrc", "vsmrc_no_robust") or varied:
                entry["check"] = {"available": False, "why": "a VSMRC controller and no varied keys besides the plant"}
            else:
                if check_report is None:
                    check_report = _scenario_check(scenario, Path(folder))
                entry["check"] = _prediction(check_report, mine)
        out["controllers"][ctl] = entry
    return out


def write_worst(folder: Path, scenario: Scenario, summary_: dict[str, Any], duration: float | None) -> list[Path]:
    """Each controller's worst completed sample (peak error) and first failing one, as scenario
    files that ``robust-impedance run`` reproduces.
    """
    rows = {r["id"]: r for r in read_results(folder)}
    written = []
    for ctl, entry in summary_["controllers"].items():
        picks = []
        e = entry["metrics"].get("e_peak") or next(iter(entry["metrics"].values()), None)
        if e:
            picks.append((f"worst_{ctl}.toml", e["worst_sample"]["id"]))
        if entry["not_completed"]:
            picks.append((f"failing_{ctl}.toml", entry["not_completed"][0]["id"]))
        for name, sid in picks:
            scn = sample_scenario(scenario, sample_of(rows[sid]), duration)
            data = _absolute_paths(scn)
            path = folder / name
            write_bytes(path, dump_toml(data).encode())
            written.append(path)
    return written


def _absolute_paths(scn: Scenario) -> dict[str, Any]:
    """The scenario's data with a relative URDF path made absolute (the file moves to DIR)."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in scn.data.items()}
    robot = data.get("robot", {})
    src = robot.get("source", "")
    if isinstance(src, str) and src.endswith(".urdf") and not Path(src).is_absolute():
        robot["source"] = str((scn.folder / src).resolve())
    dirs = robot.get("package_dirs")
    if isinstance(dirs, list):
        robot["package_dirs"] = [str((scn.folder / d).resolve()) if not Path(d).is_absolute() else d for d in dirs]
    return data


def figures(folder: Path, map_columns: tuple[str, str] | None = None) -> list[Path]:
    """Each metric against each parameter, a pass/fail map over two of them (``map_columns``,
    results' columns such as ``p:link2.mass``; default the first two), distributions.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_results(folder) if r["status"] != "skipped"]
    if not rows:
        return []
    params = [k for k in rows[0] if k.startswith(("p:", "v:"))]
    ctls = sorted({r["controller"] for r in rows})
    fig_dir = folder / "figures"
    fig_dir.mkdir(exist_ok=True)
    paths = []
    for metric, (what, unit) in METRICS.items():
        if not any(math.isfinite(r.get(metric, math.nan)) for r in rows):
            continue
        if params:
            fig, axes = plt.subplots(1, len(params), figsize=(4.2 * len(params), 3.4), squeeze=False)
            for ax, p in zip(axes[0], params, strict=True):
                for ctl in ctls:
                    xs = [r[p] for r in rows if r["controller"] == ctl and r["status"] == "completed"]
                    ys = [r[metric] for r in rows if r["controller"] == ctl and r["status"] == "completed"]
                    ax.scatter(xs, ys, s=14, label=ctl)
                ax.set_xlabel(p[2:])
                ax.set_ylabel(f"{metric} [{unit}]")
                ax.set_yscale("log")
            axes[0][0].legend(fontsize=7)
            fig.suptitle(what)
            fig.tight_layout()
            paths.append(_save(fig, fig_dir / f"{metric}_vs_parameters.png"))
        fig, ax = plt.subplots(figsize=(5, 3.4))
        for ctl in ctls:
            vals = [r[metric] for r in rows if r["controller"] == ctl and math.isfinite(r.get(metric, math.nan))]
            if vals:
                ax.hist(np.log10(np.maximum(vals, 1e-12)), bins=20, alpha=0.5, label=ctl)
        ax.set_xlabel(f"log10 {metric} [{unit}]")
        ax.set_ylabel("samples")
        ax.legend(fontsize=7)
        ax.set_title(f"distribution: {what}", fontsize=9)
        fig.tight_layout()
        paths.append(_save(fig, fig_dir / f"{metric}_distribution.png"))
    if map_columns is not None:
        params = [*map_columns, *(p for p in params if p not in map_columns)]
    if len(params) >= 2:
        fig, axes = plt.subplots(1, len(ctls), figsize=(4.2 * len(ctls), 3.6), squeeze=False)
        for ax, ctl in zip(axes[0], ctls, strict=True):
            mine = [r for r in rows if r["controller"] == ctl]
            ok = [r for r in mine if r["status"] == "completed"]
            bad = [r for r in mine if r["status"] != "completed"]
            ax.scatter([r[params[0]] for r in ok], [r[params[1]] for r in ok], c="tab:green", s=16, label="completed")
            ax.scatter(
                [r[params[0]] for r in bad], [r[params[1]] for r in bad], c="tab:red", marker="x", s=24, label="not"
            )
            ax.set_xlabel(params[0][2:])
            ax.set_ylabel(params[1][2:])
            ax.set_title(ctl)
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        paths.append(_save(fig, fig_dir / "pass_fail_map.png"))
    return paths


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _short(value: Any) -> str:
    """A value for a reader: numbers to 4 significant digits, in lists and mappings too."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_short(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return str(value)


def report_html(folder: Path, summary_: dict[str, Any], figs: list[Path], title: str) -> Path:
    """A self-contained HTML page: the table, the statement and the figures (embedded)."""
    rows_html = []
    for ctl, entry in summary_["controllers"].items():
        counts = ", ".join(f"{k} {v}" for k, v in sorted(entry["counts"].items()))
        for metric, m in entry["metrics"].items():
            q = m["quantiles"]
            plant = ", ".join(
                f"{k} = {v:.4g}" for k, v in {**m["worst_sample"]["plant"], **m["worst_sample"]["values"]}.items()
            )
            rows_html.append(
                f"<tr><td>{html.escape(ctl)}</td><td>{html.escape(metric)} [{m['unit']}]</td>"
                f"<td>{m['worst']:.4g}</td><td>{q['0.5']:.4g}</td><td>{q['0.9']:.4g}</td><td>{q['0.99']:.4g}</td>"
                f"<td>{m['worst_sample']['id']}: {html.escape(plant)}</td><td>{html.escape(counts)}</td></tr>"
            )
    imgs = []
    for p in figs:
        data = base64.b64encode(p.read_bytes()).decode()
        name = html.escape(p.stem)
        imgs.append(
            f'<figure><img alt="{name}" src="data:image/png;base64,{data}"><figcaption>{name}</figcaption></figure>'
        )
    checks = []
    for ctl, entry in summary_["controllers"].items():
        c = entry.get("check")
        if c and c.get("available"):
            checks.append(
                f"<li>{html.escape(ctl)}: check {'holds' if c['ok'] else 'fails'}; certified "
                f"{html.escape(_short(c['certified']))}; {c['predicted_to_hold']} samples predicted to hold; "
                f"held but did not complete: {c['disagree_held_but_did_not_complete'] or 'none'}</li>"
            )
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse}}
td,th{{border:1px solid #bbb;padding:3px 6px;font-size:13px}}
figure{{display:inline-block;margin:8px}}img{{max-width:100%}}</style></head>
<body><h1>{html.escape(title)}</h1>
<p>{summary_["samples"]} samples, {len(summary_["skipped"])} skipped (corners that are not physical plants).</p>
<p><b>{html.escape(STATEMENT)}</b></p>
<table><tr><th>controller</th><th>metric</th><th>worst</th><th>median</th><th>90 %</th><th>99 %</th>
<th>worst sample</th><th>outcomes</th></tr>
{"".join(rows_html)}</table>
<ul>{"".join(checks)}</ul>
{"".join(imgs)}
</body></html>
"""
    path = folder / "report.html"
    write_atomically(path, lambda fh: fh.write(page.encode()))
    return path


def write_report(
    folder: str | os.PathLike,
    scenario: Any,
    duration: float | None = None,
    map_columns: tuple[str, str] | None = None,
) -> dict[str, Any]:
    """``summary.json``, the figures, ``report.html`` and the worst samples' scenario files
    (``map_columns``: the pass/fail map's two columns, from :func:`~robust_impedance.studies.sweeps.map_columns`).
    """
    folder = Path(folder)
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    s = summary(folder, scn)
    if map_columns is not None:
        s["pass_fail_map"] = [c[2:] for c in map_columns]
    text = json.dumps(s, indent=1, default=jsonable)
    write_atomically(folder / "summary.json", lambda fh: fh.write(text.encode()))
    figs = figures(folder, map_columns)
    report_html(folder, s, figs, f"sweep of {scn.name}")
    s["files"] = [str(p) for p in write_worst(folder, scn, s, duration)]
    return s


__all__ = ["STATEMENT", "figures", "report_html", "sample_of", "summary", "write_report", "write_worst"]
