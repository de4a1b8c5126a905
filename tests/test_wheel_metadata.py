"""What a user sees of the package itself: ``ttbi --version``, the version the core reports,
the licence. (The wheel itself is built and tested by .ci/wheel.sh.)"""
import os
import subprocess
import sys

import ttbi

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_version_flag_prints_the_package_version():
    p = subprocess.run([sys.executable, "-m", "ttbi.cli", "--version"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == f"ttbi {ttbi.__version__}"


def test_core_version_is_the_project_version():
    # __version__ comes from the compiled core (Cargo.toml); pip shows pyproject.toml's.
    if sys.version_info >= (3, 11):
        import tomllib
    else:
        import tomli as tomllib
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as fh:
        assert tomllib.load(fh)["project"]["version"] == ttbi.__version__


def test_licence_is_mit():
    text = open(os.path.join(ROOT, "LICENSE"), encoding="utf-8").read()
    assert text.startswith("MIT License") and "Copyright (c) 2026 the ttbi developers" in text
