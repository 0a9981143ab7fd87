"""The lock files pin every dependency pyproject.toml names, each to one version, with hashes."""

import re
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - the lock is resolved for 3.11
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+) \\$")


def _name(requirement):
    """The normalised project name of a requirement string (PEP 503)."""
    name = re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", requirement).group(0)
    return re.sub(r"[-_.]+", "-", name).lower()


def _pins(path):
    """{name: version} of a pip-compile file; every pin must carry at least one hash."""
    lines = path.read_text().splitlines()
    pins = {}
    for i, line in enumerate(lines):
        m = PIN.match(line)
        if m:
            assert lines[i + 1].strip().startswith("--hash=sha256:"), f"{path.name}: {line}"
            pins[_name(m.group(1))] = m.group(2)
    return pins


def _applies(requirement):
    """Whether a requirement's environment marker holds on the lock's Python (3.11)."""
    return "python_version < '3.11'" not in requirement


@pytest.fixture(scope="module")
def project():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_every_dependency_is_pinned_with_hashes(project):
    run, test = _pins(ROOT / "requirements/run.txt"), _pins(ROOT / "requirements/test.txt")
    needed = [r for r in project["dependencies"] if _applies(r)]
    assert {_name(r) for r in needed} <= set(run)
    extras = [r for group in project["optional-dependencies"].values() for r in group]
    assert {_name(r) for r in needed + extras} <= set(test)
    # one version of each package in both files: the tests pass on what the main job runs
    assert {k: v for k, v in test.items() if k in run} == run


def test_the_readme_and_ci_install_from_the_lock():
    readme = (ROOT / "README.md").read_text()
    setup = readme[readme.index("## Set up") :].split("\n## ", 1)[0]
    assert "pip install --require-hashes -r requirements/run.txt" in setup
    assert "pip install --require-hashes -r requirements/test.txt" in setup
    assert "--require-hashes -r requirements/test.txt" in (ROOT / ".ci/run").read_text()
