"""Whether a change leaves the shipped scenarios' runs as they were: every series bit-identical
and the run info equal as parsed JSON, but for ``created`` (docs/architecture.md, "Changing
the code under the runs").

    python benchmarks/identical_runs.py record DIR     # the runs of the code as it is, into DIR
    python benchmarks/identical_runs.py compare DIR    # this code's runs against DIR's

``compare`` prints one line per scenario and exits 1 when any differs (the first series that
does, and by how much). ``--only a,b`` limits the scenarios.
"""

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

import robust_impedance as ri
from robust_impedance.studies.scenarios import list_scenarios


def _scenarios(only: str | None) -> list[str]:
    return [n for n in list_scenarios() if not only or n in only.split(",")]


def _info(run) -> dict:
    """The run info as parsed JSON, without ``created`` and with the scenario file's path from
    the package on (a checkout elsewhere is the same scenario)."""
    info = json.loads(json.dumps(run.info.to_dict(), default=repr))
    info.pop("created", None)
    scenario = info.get("scenario")
    if isinstance(scenario, dict) and isinstance(scenario.get("origin"), str):
        origin = scenario["origin"]
        scenario["origin"] = origin[origin.rfind("robust_impedance/") :] if "robust_impedance/" in origin else origin
    return info


def record(folder: Path, only: str | None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name in _scenarios(only):
        run = ri.run_scenario(name, progress=False)
        np.savez(folder / f"{name}.npz", **run.series)
        (folder / f"{name}.json").write_text(json.dumps(_info(run), sort_keys=True))
        print(f"{name:<22} recorded ({len(run)} ticks, {run.status})", flush=True)


def compare(folder: Path, only: str | None) -> int:
    bad = 0
    for name in _scenarios(only):
        run = ri.run_scenario(name, progress=False)
        with np.load(folder / f"{name}.npz") as ref:
            names = sorted(set(ref.files) | set(run.series))
            diff = []
            for key in names:
                if key not in ref.files or key not in run.series:
                    diff.append(f"{key}: only in {'the reference' if key in ref.files else 'this run'}")
                    continue
                a, b = ref[key], np.asarray(run.series[key])
                if a.shape != b.shape:
                    diff.append(f"{key}: shape {a.shape} against {b.shape}")
                elif not np.array_equal(a, b, equal_nan=True):
                    both = np.isfinite(a) & np.isfinite(b)
                    worst = float(np.max(np.abs(a[both] - b[both]))) if both.any() else float("nan")
                    diff.append(f"{key}: differs (largest {worst:.3g})")
        ref_info, info = json.loads((folder / f"{name}.json").read_text()), _info(run)
        origin = ref_info.get("scenario", {}).get("origin") if isinstance(ref_info.get("scenario"), dict) else None
        if isinstance(origin, str) and "robust_impedance/" in origin:
            ref_info["scenario"]["origin"] = origin[origin.rfind("robust_impedance/") :]
        if ref_info != info:
            keys = sorted(k for k in set(ref_info) | set(info) if ref_info.get(k) != info.get(k))
            diff.append(f"info differs in {keys}")
        bad += bool(diff)
        print(f"{name:<22} {'identical' if not diff else 'DIFFERS: ' + '; '.join(diff[:3])}", flush=True)
    return 1 if bad else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("record", "compare"))
    parser.add_argument("folder", type=Path, help="where the reference runs are (or go)")
    parser.add_argument("--only", help="comma-separated scenario names")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.action == "record":
        record(args.folder, args.only)
        return 0
    return compare(args.folder, args.only)


if __name__ == "__main__":
    sys.exit(main())
