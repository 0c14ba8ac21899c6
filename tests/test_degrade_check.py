"""benchmarks/degrade_check.py and benchmarks/botsort_screen.py: their tables from the committed runs, and the
screen's choice rule on analytic cells."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _same_body(args, committed_path):
    out = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, check=True)
    committed = (ROOT / committed_path).read_text().splitlines()
    printed = out.stdout.splitlines()
    body = [k for k, line in enumerate(committed) if not line.startswith(("- command:", "- commit "))]
    assert [printed[k] for k in body] == [committed[k] for k in body]
    return committed


def test_committed_check_is_what_the_committed_runs_give():
    committed = _same_body(["benchmarks/degrade_check.py", "--runs", "benchmarks/results/degrade_check/runs"],
                           "benchmarks/results/degrade_check/check.md")
    assert any("correlated 4 of 5" in line for line in committed)


def test_check_refuses_a_missing_run(tmp_path):
    out = subprocess.run([sys.executable, "benchmarks/degrade_check.py", "--runs", str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode != 0 and "missing run table" in out.stderr


def test_screen_choice_rule(load_benchmark):
    screen = load_benchmark("botsort_screen")

    def res(gains):  # variant -> (clean, correlated) HOTA changes over a preset at 70
        out = {"preset": {c: {"HOTA": 70.0} for c in screen.CELLS}}
        for v in screen.VARIANTS:
            g = gains.get(v, (0.0, 0.0))
            out[v] = {c: {"HOTA": 70.0 + x} for c, x in zip(screen.CELLS, g)}
        return out

    assert screen.choose(res({})) == "preset"  # nothing better
    assert screen.choose(res({"accel": (0.5, -0.01)})) == "preset"  # loses in one cell
    assert screen.choose(res({"accel": (0.1, 0.05)})) == "preset"  # never more than 0.1 better
    assert screen.choose(res({"accel": (0.2, 0.0), "maha10": (0.15, 0.1), "sv80": (0.4, -0.2)})) == "maha10"


def test_committed_screen_is_what_the_committed_runs_give():
    committed = _same_body(["benchmarks/botsort_screen.py", "--runs", "benchmarks/results/tune_plus10/runs",
                            "--preset-runs", "benchmarks/results/degrade_check/runs", "--host-runs",
                            "benchmarks/results/tune_plus10/host_runs"],
                           "benchmarks/results/tune_plus10/screen.md")
    assert "Choice rule (module docstring): **std_weight_velocity_with_cmc 1/320**." in committed
