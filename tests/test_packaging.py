"""The distribution: the wheel holds every package, the adapters mapping and the package data; the README's
commands are the ones CI runs."""
from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _source_packages() -> set[str]:
    found = {"socialtrack_plugins.adapters"} if (ROOT / "adapters" / "__init__.py").is_file() else set()
    for init in (ROOT / "socialtrack_plugins").rglob("__init__.py"):
        rel = init.parent.relative_to(ROOT)
        found.add(".".join(rel.parts))
    return found


def test_every_source_package_is_listed_in_pyproject():
    listed = set(_pyproject()["tool"]["setuptools"]["packages"])
    missing = _source_packages() - listed
    assert not missing, f"add these packages to [tool.setuptools] packages in pyproject.toml: {sorted(missing)}"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(out), str(ROOT)],
        check=True,
        capture_output=True,
        cwd=out,
    )
    (path,) = out.glob("socialtrack_plugins-*.whl")
    return zipfile.ZipFile(path)


def test_wheel_holds_packages_adapters_and_data(wheel):
    names = set(wheel.namelist())
    for package in _source_packages():
        init = package.replace(".", "/") + "/__init__.py"
        assert init in names, f"{init} missing from the wheel"
    # package data that exists in the source tree must be in the wheel
    data_files = [p for p in (ROOT / "socialtrack_plugins" / "weights").glob("*") if p.suffix in {".pt", ".json"}]
    data_files += list((ROOT / "adapters").rglob("*.yaml"))
    for path in data_files:
        rel = path.relative_to(ROOT).as_posix()
        member = rel.replace("adapters/", "socialtrack_plugins/adapters/", 1) if rel.startswith("adapters/") else rel
        assert member in names, f"package data {rel} missing from the wheel"
    assert any(n.endswith("entry_points.txt") and b"socialtrack" in wheel.read(n) for n in names)


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```(?:bash|sh)?\n(.*?)```", text, re.S)
    assert block, "README.md must start with a code block holding the two commands"
    return [line.strip() for line in block.group(1).splitlines() if line.strip() and not line.startswith("#")]


def test_readme_starts_with_main_job_and_test_commands():
    commands = _readme_commands()
    assert len(commands) == 2, commands
    main_job, tests = commands
    assert "socialtrack ablation" in main_job and "pip install" in main_job
    assert "pytest" in tests and "pip install" in tests


def test_ci_runs_exactly_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert _readme_commands()[1] in ci.splitlines(), ".ci/run must run the README's test command verbatim"


# ---- the wheel installed on its own --------------------------------------------------------------------------------
def _site_dirs() -> list[str]:
    """The site-packages folders this interpreter imports the dependencies from (its own and any added by .pth)."""
    return [p for p in sys.path if p.rstrip("/").endswith(("site-packages", "dist-packages")) and Path(p).is_dir()]


@pytest.fixture(scope="module")
def installed_wheel(wheel, tmp_path_factory) -> Path:
    """A fresh virtual environment with the wheel installed non-editable (``pip install --no-deps``); the
    dependencies (torch, boxmot, TrackEval, ...) come from this environment through a ``.pth`` file. Returns the
    environment's ``bin`` folder."""
    env = tmp_path_factory.mktemp("wheelenv") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env)], check=True, capture_output=True)
    py = env / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip()
    Path(purelib, "_deps_from_test_env.pth").write_text("\n".join(_site_dirs()) + "\n")
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--ignore-installed",
                        "--disable-pip-version-check", wheel.filename], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return env / "bin"


def test_installed_wheel_runs_the_quick_ablations_from_an_empty_folder(installed_wheel, tmp_path):
    """From the installed wheel, in an empty folder: the package, its bundled data and STMP weights come from the
    environment (not from this checkout), and quick MOT17 and UAVDT ablations write their tables under ./runs."""
    env = installed_wheel.parent
    work = tmp_path / "empty"
    work.mkdir()
    where = subprocess.run(
        [str(installed_wheel / "python"), "-c", "import socialtrack_plugins as s; from socialtrack_plugins.data."
         "bundled import bundled_root; print(s.__file__); print(bundled_root())"],
        cwd=work, check=True, capture_output=True, text=True).stdout.split()
    assert all(Path(p).resolve().is_relative_to(env.resolve()) for p in where), where
    quick = ["--rows", "baseline,full", "--trackers", "bytetrack", "--workers", "1", "--no-progress",
             "--no-idsw-analysis"]
    for argv, folder, stem in (
        (["--sequences", "MOT17-09-FRCNN", "--frames", "20"], "exp", "mot17_ablation"),
        (["--dataset", "uavdt", "--sequences", "M0203", "--uavdt-frames", "30"], "exp2", "uavdt_ablation"),
    ):
        r = subprocess.run([str(installed_wheel / "socialtrack"), "ablation", *argv, *quick], cwd=work,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        out = work / "runs" / "ablation" / folder
        assert {p.name for p in out.iterdir()} == {f"{stem}.md", f"{stem}.json", f"{stem}.png"}, r.stdout
        assert "| ByteTrack+VACKF+GMCS+STMP |" in r.stdout and f"{Path('runs/ablation') / folder / stem}.md" in r.stdout
    assert sorted(p.name for p in work.iterdir()) == ["runs"]
    assert not list(env.rglob("benchmarks/results"))  # nothing written into the environment
