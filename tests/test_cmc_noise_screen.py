"""benchmarks/cmc_noise_screen.py: its choice rule on analytic cells, and its table from the committed runs."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def screen(load_benchmark):
    return load_benchmark("cmc_noise_screen")


def _cells(screen, gains):
    """Two cells whose HOTA is 70 + the given change per weight (``preset`` 70)."""
    return {c: {"preset": {"HOTA": 70.0}, **{f"sv{n}": {"HOTA": 70.0 + g[i]} for i, n in enumerate(screen.WEIGHTS)}}
            for c, g in zip(("a", "b"), gains)}


def test_choice_rule(screen):
    n = len(screen.WEIGHTS)
    # no weight at least the preset everywhere: the preset
    res = _cells(screen, ([0.5] * n, [-0.01] * n))
    assert screen.choose(res, ["a", "b"]) == ("preset", 0.0)
    # passing, but never more than 0.1 better: the preset
    res = _cells(screen, ([0.1] * n, [0.0] * n))
    assert screen.choose(res, ["a", "b"]) == ("preset", 0.0)
    # the largest mean change among the weights that pass
    gains_a = [0.2, 0.3, 0.6, 0.4, 0.9][:n]
    gains_b = [0.0, 0.1, 0.2, 0.5, -0.1][:n]
    kind, mean = screen.choose(_cells(screen, (gains_a, gains_b)), ["a", "b"])
    best = max((k for k in range(n) if gains_b[k] >= 0), key=lambda k: gains_a[k] + gains_b[k])
    assert kind == f"sv{screen.WEIGHTS[best]}" and mean == pytest.approx((gains_a[best] + gains_b[best]) / 2)
    # a tie goes to the weight nearer the hosts' 1/160
    kind, _ = screen.choose(_cells(screen, ([0.3] * n, [0.3] * n)), ["a", "b"])
    assert kind == f"sv{min(screen.WEIGHTS)}"


def test_committed_table_is_what_the_committed_runs_give():
    out = subprocess.run([sys.executable, "benchmarks/cmc_noise_screen.py", "--runs",
                          "benchmarks/results/tune_plus8/runs"], cwd=ROOT, capture_output=True, text=True, check=True)
    committed = (ROOT / "benchmarks" / "results" / "tune_plus8" / "screen_cmc.md").read_text().splitlines()
    printed = out.stdout.splitlines()
    body = [k for k, line in enumerate(committed) if not line.startswith(("- command:", "- commit "))]
    assert [printed[k] for k in body] == [committed[k] for k in body]
    assert "Choice rule for this family (module docstring): **1/640**." in committed
