"""docs/results.md and the README's headline table are the rendering of docs/results.json."""

import json
import subprocess
import sys
from pathlib import Path

from irf_gait_ros.tools.results import SECTIONS, blocks, fill, render_block

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent / "irf-gait"


def test_the_readme_headline_and_results_md_are_rendered_from_results_json() -> None:
    data = json.loads((ROOT / "docs" / "results.json").read_text())
    assert set(SECTIONS) <= set(data), "every section is measured"
    results = blocks((ROOT / "docs" / "results.md").read_text())
    assert set(results) == set(SECTIONS)
    for name, body in results.items():
        assert body == render_block(name, data), f"docs/results.md, {name}: run irf-gait report --out docs"
    readme = blocks((ROOT / "README.md").read_text())
    assert list(readme) == ["headline"]
    assert readme["headline"] == render_block("headline", data)
    # each headline figure is one of the tables' (the headline reads the same JSON, not other numbers)
    case_d = next(r for r in data["paper"]["figures"]["cases"] if r["case"] == "d")
    assert f"{case_d['com_shift_max_m'] * 100:.2f} cm" in readme["headline"]
    assert f"{case_d['com_shift_max_m'] * 100:.2f} |" in results["paper"]


def test_filling_replaces_only_what_is_between_the_markers() -> None:
    data = json.loads((ROOT / "docs" / "results.json").read_text())
    text = "before\n<!-- generated: envelope -->\nstale\n<!-- /generated -->\nafter\n"
    filled = fill(text, data)
    assert filled.startswith("before\n<!-- generated: envelope -->\n| model | cells walked")
    assert filled.endswith("<!-- /generated -->\nafter\n")
    assert "stale" not in filled
    assert fill(filled, data) == filled


def test_report_measures_a_section_into_a_new_folder(tmp_path) -> None:
    proc = subprocess.run(
        [
            str(BIN),
            "report",
            "--sections",
            "paper",
            "--readme",
            str(tmp_path / "none.md"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "results.json").read_text())
    assert list(data) == ["paper"]
    cases = data["paper"]["figures"]["cases"]
    assert [c["case"] for c in cases] == ["a", "b", "c", "d"]
    # the paper's offsets, within the 35 % band (case d: 4.5 cm)
    case_d = cases[3]
    assert abs(case_d["com_shift_max_m"] * 100 - 4.5) <= 0.35 * 4.5
    body = blocks((tmp_path / "results.md").read_text())["paper"]
    assert body == render_block("paper", data)
    assert [line[:5] for line in body.splitlines() if line[:5] in ("| a |", "| b |", "| c |", "| d |")] == [
        "| a |",
        "| b |",
        "| c |",
        "| d |",
    ]


def test_report_refuses_an_unknown_section(tmp_path) -> None:
    proc = subprocess.run(
        [str(BIN), "report", "--sections", "paper,pushes", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "--sections takes" in proc.stderr
    assert not (tmp_path / "results.json").exists()
