"""`tether-rl reproduce` writes its figures and tables (a small run)."""

from __future__ import annotations

import json

from agents.cli import main


def test_reproduce_cli_writes_its_files(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--phases", "8", "--orbits", "1.5", "--no-fine"]) == 0
    for name in ("fig4.png", "fig5.png", "phase_sweep.png", "results.md", "results.json"):
        path = out / name
        assert path.is_file() and path.stat().st_size > 0, name
    result = json.loads((out / "results.json").read_text())
    ids = {row["id"] for row in result["table"]}
    assert {"roll_time", "zeta", "pitch_length_duration", "deploy_100m", "min_tension", "ten_percent"} <= ids
    for row in result["table"]:
        assert row["note"] and row["measured"] and row["reason"]
    assert result["cases"]["phase_sweep"]["runs"] == 8
    md = (out / "results.md").read_text()
    assert "| quantity | note | measured |" in md
    assert "results.md" in capsys.readouterr().out


def test_reproduce_cli_rejects_bad_numbers(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--phases", "0"]) == 2
    assert "--phases" in capsys.readouterr().err
