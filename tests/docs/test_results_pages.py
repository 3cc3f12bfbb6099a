"""Every generated results table in the README and docs/ equals what its data file renders."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[2]
HOOK = ROOT / "docs" / "hooks" / "results_tables.py"


def _load_hook() -> ModuleType:
    spec = importlib.util.spec_from_file_location("results_tables", HOOK)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tables = _load_hook()
PAGES = tables.pages()
BLOCKS = [(page, name) for page in PAGES for name in tables.block_names(page.read_text())]


def _block_text(markdown: str, name: str) -> str:
    for match in tables.BLOCK.finditer(markdown):
        if match.group(2) == name:
            return str(match.group(3))
    raise AssertionError(f"no block {name}")


@pytest.mark.parametrize(("page", "name"), BLOCKS, ids=[f"{p.name}:{n}" for p, n in BLOCKS])
def test_published_table_equals_its_data_file(page: Path, name: str) -> None:
    published = _block_text(page.read_text(), name)
    assert published == tables.RENDERERS[name](), (
        f"{page.relative_to(ROOT)}: the table {name} differs from its data file; "
        "run `python docs/hooks/results_tables.py --write`"
    )


def test_every_renderer_is_published_and_the_results_page_has_tables() -> None:
    used = {name for _, name in BLOCKS}
    assert used == set(tables.RENDERERS)
    assert {"benchmark_rigid", "seeds_rigid", "seeds_rigid_aggregates"} <= set(
        tables.block_names((ROOT / "docs" / "results.md").read_text())
    )


def test_a_changed_number_is_caught() -> None:
    page = ROOT / "docs" / "results.md"
    text = page.read_text()
    published = _block_text(text, "benchmark_rigid")
    edited = published.replace("| 6.45 |", "| 6.46 |", 1)
    assert edited != published
    assert tables.render_blocks(text.replace(published, edited)) == text


def _markdown_table(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("| policy |") or re.match(r"^\|[ -:|]*\|$", line)
            or (line.startswith("| ") and "%" in line)]


@pytest.mark.parametrize("run", ["rigid", "elastic", "measured"])
def test_benchmark_table_renders_as_the_benchmark_command_wrote_it(run: str) -> None:
    """The renderer against the summary.md that `tether-rl benchmark` wrote in the same run."""
    summary = (ROOT / "docs" / "data" / "benchmark" / run / "summary.md").read_text()
    assert _markdown_table(tables.benchmark_full(run)) == _markdown_table(summary)


@pytest.mark.parametrize(
    "relative",
    sorted(str(p.relative_to(ROOT / "docs" / "data")) for p in (ROOT / "docs" / "data" / "models").rglob("*.json")),
)
def test_stored_model_records_equal_the_shipped_ones(relative: str) -> None:
    stored = json.loads((ROOT / "docs" / "data" / relative).read_text())
    shipped = json.loads((ROOT / "agents" / relative).read_text())
    assert stored == shipped, f"docs/data/{relative} is not agents/{relative}: copy it and rewrite the tables"


def test_seed_zero_of_each_sweep_is_the_benchmarked_model() -> None:
    """The seeds table's seed 0 is the shipped model the benchmark table ran."""
    bench = json.loads((ROOT / "docs" / "data" / "benchmark" / "rigid" / "results.json").read_text())
    for policy, model in [("ppo", "ppo_default"), ("ppo_e2e", "ppo_e2e")]:
        seeds = json.loads((ROOT / "docs" / "data" / "models" / model / "seeds.json").read_text())
        seed0 = seeds["seeds"][0]["benchmark"]
        ran = bench["policies"][policy]
        assert seed0["success_rate"] == ran["success_rate"]
        assert seed0["capture_time_orbits"]["median"] == pytest.approx(ran["capture_time_orbits"]["median"], abs=1e-9)


def test_benchmark_table_with_the_decision_column_renders_as_the_command_wrote_it(tmp_path: Path) -> None:
    """A run that timed decisions: the renderer's table (with the "decision (us)" column) is summary.md's;
    a policy without a cost shows "-", and data made before the column existed have none."""
    from agents.app.benchmark.run import run_benchmark
    from tether_env import TetherParams

    out = tmp_path / "bench"
    run_benchmark(["yoyo", "zero"], out_dir=out, episodes=2, params=TetherParams(horizon_orbits=0.1),
                  progress=False, plots=False)  # fmt: skip
    data = json.loads((out / "results.json").read_text())
    rendered = tables.benchmark_table(data)
    assert "| decision (us) |" in rendered.splitlines()[0]
    assert _markdown_table(rendered) == _markdown_table((out / "summary.md").read_text())
    del data["policies"]["zero"]["decision_cost"]
    zero = next(line for line in tables.benchmark_table(data).splitlines() if line.startswith("| zero |"))
    assert zero.endswith("| - |")
    for entry in data["policies"].values():
        entry.pop("decision_cost", None)
    assert "decision" not in tables.benchmark_table(data)


def test_benchmark_table_with_the_optimal_column_renders_as_the_command_wrote_it(tmp_path: Path) -> None:
    """A run compared with the limit: the renderer's table carries "x optimal" as summary.md does."""
    from dataclasses import asdict

    from agents.app.benchmark.run import run_benchmark
    from agents.app.optimal.run import benchmark_states
    from tether_env import TetherParams
    from tether_env.physics.rigid import STATE_FIELDS

    params = TetherParams(horizon_orbits=8.0)
    states = benchmark_states(2, 10_000, params)
    reference = {
        "seed": 10_000, "scenario": "paper", "params": asdict(params),
        "episodes": [{"index": i, "success": True, "optimal_capture_time_orbits": 0.5,
                      "initial_state": dict(zip(STATE_FIELDS, map(float, s), strict=True))}
                     for i, s in enumerate(states)],
    }  # fmt: skip
    out = tmp_path / "bench"
    run_benchmark(["yoyo"], out_dir=out, episodes=2, params=params, progress=False, plots=False, optimal=reference)
    data = json.loads((out / "results.json").read_text())
    rendered = tables.benchmark_table(data)
    assert "| x optimal |" in rendered.splitlines()[0]
    assert _markdown_table(rendered) == _markdown_table((out / "summary.md").read_text())
    ratio = data["comparison_vs_optimal"]["policies"]["yoyo"]["ratio_median"]
    assert f"| {ratio:.2f}x |" in rendered
