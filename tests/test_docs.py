"""The docs: every Python and TOML block runs or loads; shell blocks are examples; the site
builds strict in .ci/run (mkdocs.yml)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

import robust_impedance as ri

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").glob("*.md"))
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)

#: Block languages: run (python), loaded (toml), shown (bash: examples to type; text: pictures).
LANGUAGES = {"python", "toml", "bash", "text", ""}


def _blocks(path: Path) -> list[tuple[str, str]]:
    return FENCE.findall(path.read_text())


def _readme_python() -> list[str]:
    return [code for lang, code in _blocks(ROOT / "README.md") if lang == "python"]


def test_every_block_is_of_a_known_kind():
    for path in [ROOT / "README.md", *PAGES]:
        for lang, _ in _blocks(path):
            assert lang in LANGUAGES, f"{path.name}: a ```{lang} block (run: python, toml; shown: bash, text)"


def test_every_python_block_is_run_by_a_test():
    """The getting-started page's blocks are the README's (tests/test_seams.py runs them); the
    sweeps page's is run small by tests/test_sweep.py; any other is run here, as written."""
    readme = _readme_python()
    for path in PAGES:
        for lang, code in _blocks(path):
            if lang != "python":
                continue
            if code in readme:
                continue  # test_seams.test_readme_python_blocks_run
            if "ri.sweep(" in code and path.name == "sweeps.md":
                continue  # test_sweep.test_the_readme_s_python_sweep_runs
            if path.name == "franka.md":
                continue  # test_hardware.test_the_franka_page_s_python_block_runs
            pytest.fail(f"{path.name}: a Python block no test runs:\n{code[:200]}")


def _merged(base: dict, fragment: dict) -> dict:
    out = dict(base)
    for key, value in fragment.items():
        out[key] = (
            _merged(base.get(key, {}), value) if isinstance(value, dict) and isinstance(base.get(key), dict) else value
        )
    return out


@pytest.mark.parametrize("page", [p.name for p in PAGES])
def test_every_toml_block_is_a_scenario_or_a_valid_part_of_one(page):
    """A whole scenario loads; a part (a [task] table, say) loads merged into the shipped
    scenario of its kind: its keys and values pass the schema's checks."""
    for lang, code in _blocks(ROOT / "docs" / page):
        if lang != "toml":
            continue
        data = tomllib.loads(code)
        if "robot" in data and "duration" in data:
            ri.load_scenario(data)
            continue
        base = ri.load_scenario("panda_touch" if "task" in data else "panda_wall").data
        ri.load_scenario(_merged(base, data))


def test_the_site_has_every_page_and_the_readme_stays_short():
    nav = (ROOT / "mkdocs.yml").read_text()
    for path in PAGES:
        assert f": {path.name}" in nav, f"mkdocs.yml's nav does not list {path.name}"
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250
