"""Check an installed snakelab wheel: every module of the source tree imports from it, the CLI runs.

Run by ``make wheel-check`` with the python of a fresh venv that holds the built wheel (and
sees the pinned dependencies), from a folder outside the repository and with ``-I`` so that
the checkout itself cannot be imported by accident::

    <fresh venv>/bin/python -I .ci/check_wheel.py <repository>/snakelab

Fails (exit 1, one line per problem) when a module of the source tree is missing from the
installed package, a module does not import, a module is imported from anywhere but the
installed package, the wheel installs anything beside the library (its package, metadata and
script: the workbook's own tools in ``notebooks/workbook`` stay out of it), the default cache
folder lies inside the installation, or ``python -m snakelab --help`` /
``snakelab <command> --help`` fails.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import os
import pkgutil
import subprocess
import sys
import sysconfig
from pathlib import Path, PurePosixPath

WORKBOOK_TOOLS = ("workbook", "snakelab.solutions", "snakelab.workbook", "snakelab.prose_check",
                  "snakelab.notebook_hygiene")
"""Modules of the workbook's tooling, which a user of the library never imports: none may install."""


def source_modules(package_dir: Path) -> set[str]:
    """Dotted names of every module and package under ``package_dir`` (the source tree)."""
    names = set()
    for file in package_dir.rglob("*.py"):
        parts = file.relative_to(package_dir.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names.add(".".join(parts))
    return names


def outside_library(files) -> list[str]:
    """Installed files of the distribution that are neither the package, its metadata nor its script."""
    out = []
    for file in files:
        parts = PurePosixPath(str(file)).parts
        if parts[0] == "snakelab" or parts[0].endswith(".dist-info") or parts[-1] == "snakelab":
            continue
        out.append(str(file))
    return out


def _importable(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:  # its parent package is missing
        return False


def main(argv: list[str]) -> int:
    """Run the checks; return the exit code."""
    if len(argv) != 1:
        print("usage: check_wheel.py <source package folder>", file=sys.stderr)
        return 2
    source = Path(argv[0]).resolve()
    problems = []
    import snakelab

    installed_dir = Path(snakelab.__file__).resolve().parent
    site = Path(sysconfig.get_paths()["purelib"]).resolve()
    if installed_dir.parent != site:
        problems.append(f"snakelab imported from {installed_dir}, not from this venv's {site}")
    found = {"snakelab"} | {m.name for m in pkgutil.walk_packages(snakelab.__path__, "snakelab.")}
    expected = source_modules(source)
    for name in sorted(expected - found):
        problems.append(f"module {name} is in the source tree but not in the installed package")
    for path in outside_library(importlib.metadata.files("snakelab") or ()):
        problems.append(f"the wheel installs {path}, which is not part of the library")
    for name in WORKBOOK_TOOLS:
        if _importable(name):
            problems.append(f"{name} (the workbook's tooling) is importable from the installation")
    for name in sorted(found):
        try:
            module = importlib.import_module(name)
        except Exception as exc:  # report every module, not only the first failure
            problems.append(f"import {name} failed: {type(exc).__name__}: {exc}")
            continue
        if not Path(module.__file__).resolve().is_relative_to(installed_dir):
            problems.append(f"{name} imported from {module.__file__}, outside {installed_dir}")

    from snakelab.cache import ENV_VAR, default_cache_dir

    os.environ.pop(ENV_VAR, None)
    if default_cache_dir().resolve().is_relative_to(Path(sys.prefix).resolve()):
        problems.append(f"the default cache folder {default_cache_dir()} lies inside the installation")

    from snakelab.__main__ import COMMANDS

    script = Path(sys.executable).parent / "snakelab"
    calls = [[sys.executable, "-I", "-m", "snakelab", "--help"], [str(script), "--help"]]
    calls += [[sys.executable, "-I", "-m", "snakelab", command, "--help"] for command in COMMANDS]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for cmd in calls:
        run = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
        if run.returncode != 0 or "usage:" not in run.stdout:
            tail = (run.stderr.strip().splitlines() or ["(no output)"])[-1]
            problems.append(f"{' '.join(cmd[-2:])} exited {run.returncode}: {tail}")

    for line in problems:
        print(f"wheel check: {line}", file=sys.stderr)
    if not problems:
        print(f"wheel check: {len(found)} modules import from {installed_dir}; --help of the CLI and "
              f"of {', '.join(COMMANDS)} runs ({len(calls)} calls)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
