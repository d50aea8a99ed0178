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


ROOT = Path(__file__).resolve().parents[1]


def _normalised(info: dict, root: str) -> dict:
    """``info`` with the checkout's path (``root``) as ``<checkout>`` (another checkout of the
    same code runs the same scenarios) and without ``created`` or the narrowing's
    ``update_seconds`` (wall-clock times of the run's making, not of the run)."""
    text = json.dumps(info, default=repr).replace(f'"{Path(root).parent}"', '"<parent>"')  # a search path
    out = json.loads(text.replace(root, "<checkout>"))
    out.pop("created", None)
    out.get("extra", {}).get("narrowing", {}).pop("update_seconds", None)
    return out


def _info(run) -> dict:
    """The run info as parsed JSON, normalised (:func:`_normalised`)."""
    return _normalised(run.info.to_dict(), str(ROOT))


def _reference_root(folder: Path, info: dict) -> str:
    """The checkout a reference was recorded in (``_root.txt``, or the scenario file's path)."""
    saved = folder / "_root.txt"
    if saved.exists():
        return saved.read_text().strip()
    origin = str((info.get("scenario") or {}).get("origin", ""))
    return origin.split("/src/robust_impedance/")[0] if "/src/robust_impedance/" in origin else "<unknown>"


def record(folder: Path, only: str | None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "_root.txt").write_text(str(ROOT))
    for name in _scenarios(only):
        run = ri.run_scenario(name, progress=False)
        np.savez(folder / f"{name}.npz", **run.series)
        (folder / f"{name}.json").write_text(json.dumps(run.info.to_dict(), sort_keys=True, default=repr))
        print(f"{name:<22} recorded ({len(run)} ticks, {run.status})", flush=True)


def compare(folder: Path, only: str | None) -> int:
    bad = 0
    for name in _scenarios(only):
        if not (folder / f"{name}.npz").exists():  # a scenario the recorded code did not ship
            print(f"{name:<22} new (no record to compare)", flush=True)
            continue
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
        raw = json.loads((folder / f"{name}.json").read_text())
        ref_info, info = _normalised(raw, _reference_root(folder, raw)), _info(run)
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
