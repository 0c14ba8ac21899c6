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
