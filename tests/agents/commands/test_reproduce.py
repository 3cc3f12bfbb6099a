"""`tether-rl reproduce` writes its figures and tables (a small run)."""

from __future__ import annotations

import json

from agents.app.cli import main


def test_reproduce_cli_writes_its_files(tmp_path, capsys):  # type: ignore[no-untyped-def]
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


def test_reproduce_reports_progress_and_defaults(tmp_path, capsys):  # type: ignore[no-untyped-def]
    import pytest

    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    assert "(default: 16)" in " ".join(capsys.readouterr().out.split())
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--phases", "2", "--orbits", "0.3", "--no-fine"]) == 0
    err = capsys.readouterr().err
    assert "main batch" in err and "figures and report" in err
